"""Particle CSV files: a bed as rows of x, y, z, species (velocities and spins
optional), read by ``preparation.file`` and written by ``Simulation.save_bed``."""
from __future__ import annotations

import csv
from pathlib import Path

from ..errors import CaseError

PARTICLE_CSV_COLUMNS = ("x", "y", "z", "species", "vx", "vy", "vz", "wx", "wy", "wz")


def write_particle_csv(path, snapshot: dict, species_names) -> None:
    """Write spheres (a state snapshot) as a ``preparation.file`` CSV that
    read_particle_csv reads back exactly (floats at full precision)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(PARTICLE_CSV_COLUMNS)
        for x, s, v, omega in zip(snapshot["x"], snapshot["species"], snapshot["v"], snapshot["omega"]):
            w.writerow([*(repr(float(c)) for c in x), species_names[int(s)], *(repr(float(c)) for c in v),
                        *(repr(float(c)) for c in omega)])


def read_particle_csv(path: Path) -> list[dict]:
    """Explicit particles from CSV with header x,y,z[,vx,vy,vz][,wx,wy,wz],species."""
    if not path.is_file():
        raise CaseError(f"preparation.file: {path} does not exist")
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise CaseError(f"preparation.file: {path} holds no particles")
    need = {"x", "y", "z", "species"}
    missing = need - set(rows[0])
    if missing:
        raise CaseError(f"preparation.file: {path} lacks column(s) {', '.join(sorted(missing))}; "
                        "header must be x,y,z,species (vx,vy,vz,wx,wy,wz optional)")
    out = []
    for n, r in enumerate(rows, start=2):
        try:
            f = lambda k: float(r.get(k) or 0.0)
            out.append({"species": r["species"], "x": [f("x"), f("y"), f("z")],
                        "v": [f("vx"), f("vy"), f("vz")], "omega": [f("wx"), f("wy"), f("wz")]})
        except ValueError as exc:
            raise CaseError(f"preparation.file: {path} line {n}: {exc}") from None
    return out
