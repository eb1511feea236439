"""``python -m taichi_dem ...``: the same as ``taichi-dem ...``."""
import sys

from .cli import main

if __name__ == "__main__":  # not when a spawned process (render/drawing.py) imports it
    sys.exit(main())
