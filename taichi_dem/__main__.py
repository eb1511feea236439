"""``python -m taichi_dem ...``: the same as ``taichi-dem ...``."""
import sys

from .cli import main

sys.exit(main())
