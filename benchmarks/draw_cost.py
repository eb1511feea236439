"""What a run's default renders and plots cost when drawn in a process that has drawn
before (as a batch worker draws them, batch/task.py), with the PNGs at Pillow's
default zlib level 6 against the package's ``figure_files.PNG_OPTIONS``; the levels
alternate within one process, so a change of load hits both.

    python benchmarks/draw_cost.py RUN_FOLDER [--repeats 4]

RUN_FOLDER: a finished run (``taichi-dem run cases/mixed_sr2.toml`` makes the one of
docs/visualisation.md, "What the pictures cost"); it is copied, never written.
Prints the wall time of each drawing, the median per level, the PNGs' total size, the
time of the process's imports and of its first drawing, and the load average.
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_LEVEL = 6  # Pillow's own


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path)
    p.add_argument("--repeats", type=int, default=4)
    args = p.parse_args()

    started = time.perf_counter()
    from taichi_dem.render import drawing, figure_files, snapshots

    snapshots._vtk()
    figure_files.pyplot()
    imports = time.perf_counter() - started
    chosen = figure_files.PNG_OPTIONS["compress_level"]

    def draw(level: int, work: Path) -> tuple[float, int]:
        figure_files.PNG_OPTIONS["compress_level"] = level
        out = work / "run"
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(args.run, out)
        for old in [*out.rglob("*.png"), *out.rglob("*.pdf")]:
            old.unlink()
        t = time.perf_counter()
        with drawing.Drawer(True, True, second_process=False) as drawer:
            drawer.draw(out)
        return time.perf_counter() - t, sum(f.stat().st_size for f in out.rglob("*.png"))

    with tempfile.TemporaryDirectory() as tmp:
        first = draw(DEFAULT_LEVEL, Path(tmp))[0]
        results = {DEFAULT_LEVEL: [], chosen: []}
        for repeat in range(args.repeats):
            order = (DEFAULT_LEVEL, chosen) if repeat % 2 == 0 else (chosen, DEFAULT_LEVEL)
            for level in order:
                results[level].append(draw(level, Path(tmp)))
    figure_files.PNG_OPTIONS["compress_level"] = chosen
    print(f"imports (VTK, matplotlib) {imports:.2f} s; the process's first drawing {first:.2f} s")
    for level, rows in results.items():
        times = [t for t, _ in rows]
        print(f"PNG level {level}: " + " ".join(f"{t:.2f}" for t in times) + f" s (median {np.median(times):.2f} s); "
              f"PNGs {rows[0][1] / 1e6:.2f} MB")
    print("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
