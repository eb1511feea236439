"""Particle CSV files: a bed as rows of x, y, z, species (velocities and spins
optional), read by ``preparation.file`` and written by ``Simulation.save_bed``."""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ..errors import CaseError
from .text import read_text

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
    """Explicit particles from CSV with header x,y,z[,vx,vy,vz][,wx,wy,wz],species.

    Every cell of a column the header names must hold a finite number (an empty x is
    an error, not 0); a column the header leaves out is 0.  Unreadable or non-UTF-8
    files, ragged rows and unknown columns are CaseErrors naming the file and line."""
    if not path.is_file():
        raise CaseError(f"preparation.file: {path} does not exist")
    text = read_text(path, "preparation.file:", "save the CSV as UTF-8", encoding="utf-8-sig")
    try:
        reader = csv.reader(io.StringIO(text, newline=""))
        rows = [(reader.line_num, row) for row in reader if any(cell.strip() for cell in row)]
    except csv.Error as exc:
        raise CaseError(f"preparation.file: {path} is not a readable CSV ({exc})") from None
    if not rows:
        raise CaseError(f"preparation.file: {path} holds no particles")
    header = [h.strip() for h in rows[0][1]]
    unknown = [h for h in header if h not in PARTICLE_CSV_COLUMNS]
    missing = {"x", "y", "z", "species"} - set(header)
    if missing:
        raise CaseError(f"preparation.file: {path} lacks column(s) {', '.join(sorted(missing))}; "
                        "header must be x,y,z,species (vx,vy,vz,wx,wy,wz optional)")
    if unknown or len(set(header)) != len(header):
        what = f"unknown column {unknown[0]!r}" if unknown else "a column named twice"
        raise CaseError(f"preparation.file: {path} line {rows[0][0]}: the header has {what}; columns are "
                        f"{','.join(PARTICLE_CSV_COLUMNS)} (x,y,z,species required)")
    if len(rows) == 1:
        raise CaseError(f"preparation.file: {path} holds no particles (only the header)")
    out = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise CaseError(f"preparation.file: {path} line {line}: {len(row)} values, the header names "
                            f"{len(header)}; every row gives one value per column")
        cells = dict(zip(header, (c.strip() for c in row)))

        def number(key):
            if key not in cells:
                return 0.0
            text = cells[key]
            try:
                value = float(text)
            except ValueError:
                value = None
            if value is None or not math.isfinite(value):
                shown = "empty" if not text else f"{text!r}, not a finite number"
                raise CaseError(f"preparation.file: {path} line {line}: {key} is {shown}; give every "
                                f"{key} a number (m, m/s or rad/s)")
            return value

        if not cells["species"]:
            raise CaseError(f"preparation.file: {path} line {line}: species is empty; name the sphere's species")
        out.append({"species": cells["species"], "x": [number("x"), number("y"), number("z")],
                    "v": [number("vx"), number("vy"), number("vz")],
                    "omega": [number("wx"), number("wy"), number("wz")]})
    return out
