"""The gallery in ``renders/`` at the top of the repo: small pictures of the study's
beds, initial and swollen, named after the case.  Regenerate with::

    taichi-dem gallery runs/mixed_sr2 runs/layered_sr2 --out renders/

Each run gives ``<case>_initial.png`` and ``<case>_swollen.png``, each framed on its
own bed, and ``<case>_initial_swollen.png``, the two side by side at one scale; front
view (snapshots.initial_and_final).
"""
from __future__ import annotations

import re
from pathlib import Path

from ..errors import UserError
from .snapshots import initial_and_final, open_run, save_png

GALLERY_SIZE = (800, 600)


def safe_name(name: str) -> str:
    """A case name as a file-name stem: letters, digits, '-', '_' only."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name).strip("_") or "run"


def render_gallery(run_folders: list, out_dir, size: tuple[int, int] = GALLERY_SIZE,
                   view: str = "front") -> list[Path]:
    """Render the initial and the swollen (last) bed of each run into ``out_dir``."""
    runs = [open_run(r) for r in run_folders]  # every folder is checked before any work
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for run in runs:
        if not run.frames():
            raise UserError(f"{run.path} lists no frames: nothing to put in the gallery")
        (initial, swollen), pair = initial_and_final(run, size, view, ("initial", "swollen"))
        stem = safe_name(run.meta.get("case_name") or run.path.name)
        written += [save_png(initial, out_dir / f"{stem}_initial.png"),
                    save_png(swollen, out_dir / f"{stem}_swollen.png"),
                    save_png(pair, out_dir / f"{stem}_initial_swollen.png")]
    return written
