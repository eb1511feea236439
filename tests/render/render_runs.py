"""Synthetic run folders for the render tests, written as docs/run-folder.md says.

A module with its own name (not conftest) so that test files can import it beside
the top-level tests/conftest.py."""
from __future__ import annotations

import numpy as np

from taichi_dem.io.run_folder import CsvLog, write_json_atomic
from taichi_dem.io.vtk_series import PvdSeries

TWO_SPECIES = [
    {"name": "fine", "radius": 0.002, "count": 1, "material": "sap", "final_radius": 0.004},
    {"name": "coarse", "radius": 0.004, "count": 1, "material": "sap", "final_radius": 0.006},
]


def snapshot(x, radius, species) -> dict:
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    n = len(x)
    return {
        "x": x,
        "radius": np.asarray(radius, dtype=np.float64),
        "species": np.asarray(species, dtype=np.int32),
        "id": np.arange(n, dtype=np.int64),
        "mass": np.ones(n),
        "v": np.zeros((n, 3)),
        "omega": np.zeros((n, 3)),
    }


def write_run_folder(path, frames, box=((0, 0, 0), (0.1, 0.1, 0.1)), species=TWO_SPECIES,
                     case_name="two_spheres", indices=True):
    """A run folder holding ``frames`` = [(t, snapshot), ...]."""
    path.mkdir(parents=True, exist_ok=True)
    series = PvdSeries(path / "particles.pvd")
    for t, snap in frames:
        series.append(t, snap)
    write_json_atomic(path / "run.json", {
        "format": "taichi_dem-run", "version": 1, "case_name": case_name,
        "status": "complete", "message": "",
        "box": {"lower": list(box[0]), "upper": list(box[1])},
        "species": species,
        "analysis": {"fine": "fine", "coarse": "coarse", "cell_size": 0.01},
        "time": {"dt": 1e-4, "end": frames[-1][0] if frames else 0.0, "output_interval": 1.0},
        "frames": len(frames),
    })
    if indices:
        log = CsvLog(path / "indices.csv")
        diag = CsvLog(path / "diagnostics.csv")
        for k, (t, snap) in enumerate(frames):
            if t < 0:
                continue
            log.append({"t": t, "S": 0.2 + 0.05 * k, "M1": 0.9 - 0.1 * k, "M2": 0.8 - 0.05 * k,
                        "bed_height": 0.05 + 0.01 * k, "vbar_p": 1e-3 * k})
            diag.append({"t": t, "step": 100 * k, "dt": 1e-4, "kinetic_energy": 1e-6 / (k + 1),
                         "contact_count": 10 + k, "max_overlap_ratio": 0.01, "mean_overlap_ratio": 0.005,
                         "bed_height": 0.05 + 0.01 * k, "max_speed": 0.1})
        log.close()
        diag.close()
    return path


def random_bed(n, box=((0, 0, 0), (0.1, 0.1, 0.1)), seed=0, radius=(0.003, 0.005), height=0.5):
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(box[0], float), np.asarray(box[1], float)
    r = rng.uniform(*radius, n)
    x = rng.uniform(lo + radius[1], hi - radius[1], (n, 3))
    x[:, 2] = lo[2] + radius[1] + (x[:, 2] - lo[2] - radius[1]) * height
    return snapshot(x, r, rng.integers(0, 2, n))
