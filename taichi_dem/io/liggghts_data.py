"""LIGGGHTS (and LAMMPS) data files of ``atom_style granular``: what ``write_data``
writes and ``read_data`` reads.

A data file is a title line, a header and sections::

    LAMMPS data file via write_data, ...       <- title (any text)

    2247 atoms
    3 atom types

    0.0 0.1 xlo xhi
    0.0 0.1 ylo yhi
    0.0 1.0 zlo zhi

    Atoms                                       <- id type diameter density x y z [ix iy iz]

    1 1 4.0e-03 1.6e+03 5.0e-02 5.0e-02 2.1e-03 0 0 0

    Velocities                                  <- id vx vy vz wx wy wz (optional)

    1 0.0 0.0 0.0 0.0 0.0 0.0

Image flags (ix iy iz), where given, unwrap the positions by whole box lengths.  Text
after ``#`` is a comment.  Other header lines and other sections (``Masses``...) are
skipped.  Every problem is a UserError naming the file, the line and the fix.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserError

ATOMS_COLUMNS = "id type diameter density x y z"
VELOCITIES_COLUMNS = "id vx vy vz wx wy wz"
_HEADER = re.compile(r"^\s*(\S+)\s+(\S+)\s+(xlo xhi|ylo yhi|zlo zhi)\s*$|^\s*(\d+)\s+(atoms|atom types)\s*$")


@dataclass
class DataFile:
    """The spheres of one data file, sorted by id: ids, types, radii (m), densities
    (kg/m^3), centres, velocities and spins (N, 3), and the box."""

    path: Path
    id: np.ndarray
    type: np.ndarray
    radius: np.ndarray
    density: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    box_lower: tuple[float, float, float]
    box_upper: tuple[float, float, float]

    @property
    def count(self) -> int:
        return len(self.id)


def looks_like_data_file(text: str) -> bool:
    """A title line followed by a header that declares ``N atoms``."""
    lines = text.splitlines()[1:60]
    return any(re.match(r"^\s*\d+\s+atoms\s*(#.*)?$", line) for line in lines)


def _strip(line: str) -> str:
    return line.split("#", 1)[0].strip()


def read_data_file(path: str | Path, text: str | None = None) -> DataFile:
    """The atoms of a LIGGGHTS ``write_data`` file (atom_style granular)."""
    path = Path(path)
    if text is None:
        try:
            text = path.read_text(errors="replace")
        except OSError as exc:
            raise UserError(f"cannot read {path}: {exc.strerror}") from None
    lines = text.splitlines()
    count = None
    box = {}
    sections: dict[str, tuple[int, list[tuple[int, list[str]]]]] = {}
    current = None
    for number, raw in enumerate(lines[1:], start=2):
        line = _strip(raw)
        if not line:
            continue
        if line[0].isalpha():  # a section keyword
            current = line
            if current in sections:
                raise UserError(f"{path}, line {number}: a second {current} section; the data file is damaged")
            sections[current] = (number, [])
            continue
        if current is None:  # the header
            match = _HEADER.match(line)
            if match and match.group(3):
                try:
                    lo, hi = float(match.group(1)), float(match.group(2))
                except ValueError:
                    raise UserError(f"{path}, line {number}: the box bounds {line!r} are not numbers; "
                                    "the data file is damaged") from None
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise UserError(f"{path}, line {number}: {match.group(3)} runs from {lo!r} to {hi!r}; the "
                                    "low bound must be a finite number below the high one: the data file is damaged")
                box[match.group(3)[0]] = (lo, hi)
            elif match and match.group(5) == "atoms":
                count = int(match.group(4))
            continue  # other header lines (atom types, xy xz yz, ...) are not needed
        sections[current][1].append((number, line.split()))
    if count is None:
        raise UserError(f"{path}: no 'N atoms' line in the header; this is not a LIGGGHTS data file "
                        "(write it with write_data)")
    missing_box = [a for a in "xyz" if a not in box]
    if missing_box:
        raise UserError(f"{path}: the header has no '{missing_box[0]}lo {missing_box[0]}hi' line; the data "
                        "file is damaged")
    if "Atoms" not in sections:
        raise UserError(f"{path}: no Atoms section; this is not a complete LIGGGHTS data file")
    atoms = _table(path, "Atoms", sections["Atoms"], count, (7, 10), ATOMS_COLUMNS + " [ix iy iz]",
                   "is the file of atom_style granular? write it with atom_style granular")
    order = np.argsort(atoms[:, 0], kind="stable")
    atoms, atom_lines = atoms[order], np.asarray([n for n, _ in sections["Atoms"][1]])[order]
    _check_ids(path, atoms[:, 0], atom_lines, "Atoms")
    for col, name in ((1, "type"), (2, "diameter"), (3, "density")):
        values = atoms[:, col]
        bad = values <= 0 if name != "type" else (values < 1) | (values != np.round(values))
        if bad.any():
            k = int(np.argmax(bad))
            raise UserError(f"{path}, line {atom_lines[k]}: {name} {values[k]!r} is not "
                            f"{'a positive integer' if name == 'type' else 'positive'}; the data file is damaged")
    lower = tuple(box[a][0] for a in "xyz")
    upper = tuple(box[a][1] for a in "xyz")
    x = atoms[:, 4:7].copy()
    if atoms.shape[1] == 10:
        x += atoms[:, 7:10] * (np.asarray(upper) - np.asarray(lower))
    v = np.zeros((count, 3))
    omega = np.zeros((count, 3))
    if "Velocities" in sections:
        vel = _table(path, "Velocities", sections["Velocities"], count, (7,), VELOCITIES_COLUMNS,
                     "write it with atom_style granular")
        vorder = np.argsort(vel[:, 0], kind="stable")
        vel = vel[vorder]
        vel_lines = np.asarray([n for n, _ in sections["Velocities"][1]])[vorder]
        _check_ids(path, vel[:, 0], vel_lines, "Velocities")
        if not np.array_equal(vel[:, 0], atoms[:, 0]):
            k = int(np.argmax(vel[:, 0] != atoms[:, 0]))
            raise UserError(f"{path}, line {vel_lines[k]}: Velocities lists atom id {int(vel[k, 0])}, which the "
                            "Atoms section does not hold in that place; each atom needs one Velocities line")
        v, omega = vel[:, 1:4], vel[:, 4:7]
    return DataFile(path, atoms[:, 0].astype(np.int64), atoms[:, 1].astype(np.int64), 0.5 * atoms[:, 2],
                    atoms[:, 3].copy(), x, v, omega, lower, upper)


def _table(path, name, section, count, widths, columns, hint) -> np.ndarray:
    start, rows = section
    if len(rows) != count:
        raise UserError(f"{path}, line {start}: the {name} section has {len(rows)} lines, the header declares "
                        f"{count} atoms; the data file is damaged or truncated")
    for number, fields in rows:
        if len(fields) not in widths:
            raise UserError(f"{path}, line {number}: an {name} line has {len(fields)} values, atom_style granular "
                            f"has {' or '.join(map(str, widths))} ({columns}); {hint}")
    try:
        table = np.array([[float(f) for f in fields] for _, fields in rows], dtype=np.float64).reshape(count, -1)
    except ValueError as exc:
        raise UserError(f"{path}, {name} section (from line {start}): a value is not a number ({exc}); "
                        "the data file is damaged") from None
    bad = ~np.isfinite(table)
    if bad.any():
        k = int(np.argwhere(bad)[0][0])
        raise UserError(f"{path}, line {rows[k][0]}: a value is not a finite number; the data file is damaged")
    return table


def _check_ids(path, ids: np.ndarray, lines: np.ndarray, section: str) -> None:
    bad = (ids < 1) | (ids != np.round(ids))
    if bad.any():
        k = int(np.argmax(bad))
        raise UserError(f"{path}, line {lines[k]}: atom id {ids[k]!r} is not a positive integer; "
                        "the data file is damaged")
    twice = np.flatnonzero(ids[1:] == ids[:-1])
    if twice.size:
        k = int(twice[0]) + 1
        raise UserError(f"{path}, line {lines[k]}: atom id {int(ids[k])} appears twice in the {section} section "
                        f"(also line {lines[k - 1]}); the data file is damaged")


def write_data_file(path: str | Path, snapshot: dict, types: np.ndarray, box_lower, box_upper,
                    atom_types: int | None = None, title: str = "taichi_dem bed") -> None:
    """Write spheres as a data file LIGGGHTS reads with ``read_data`` under
    ``atom_style granular``: ``snapshot`` holds ``x``, ``radius``, ``mass``, ``v`` and
    ``omega`` (a state snapshot or a frame), ``types`` each sphere's atom type (1 or
    more); atom ids are 1..N in snapshot order; the density is mass / volume.
    ``atom_types`` declares more types than the spheres use (a wall's material type in
    the LIGGGHTS input).  Numbers at full precision, so the file reads back exactly."""
    x = np.asarray(snapshot["x"], dtype=np.float64)
    radius = np.asarray(snapshot["radius"], dtype=np.float64)
    mass = np.asarray(snapshot["mass"], dtype=np.float64)
    v = np.asarray(snapshot.get("v", np.zeros_like(x)), dtype=np.float64).reshape(-1, 3)
    omega = np.asarray(snapshot.get("omega", np.zeros_like(x)), dtype=np.float64).reshape(-1, 3)
    types = np.asarray(types, dtype=np.int64)
    n = len(x)
    used = int(types.max()) if n else 1
    if atom_types is not None and atom_types < used:
        raise UserError(f"--atom-types {atom_types} is fewer than the {used} atom types the spheres use")
    density = mass / (4.0 / 3.0 * math.pi * radius ** 3)
    title = " ".join(title.split())  # the title is one line
    lines = [title, "", f"{n} atoms", f"{atom_types or used} atom types", ""]
    for axis, lo, hi in zip("xyz", box_lower, box_upper):
        lines.append(f"{float(lo)!r} {float(hi)!r} {axis}lo {axis}hi")
    lines += ["", "Atoms", ""]
    # Python floats (tolist) print as the shortest text that reads back exactly.
    for i, (t, d, rho, c) in enumerate(zip(types.tolist(), (2.0 * radius).tolist(), density.tolist(), x.tolist())):
        lines.append(f"{i + 1} {t} {d!r} {rho!r} {c[0]!r} {c[1]!r} {c[2]!r} 0 0 0")
    lines += ["", "Velocities", ""]
    for i, (a, w) in enumerate(zip(v.tolist(), omega.tolist())):
        lines.append(f"{i + 1} {a[0]!r} {a[1]!r} {a[2]!r} {w[0]!r} {w[1]!r} {w[2]!r}")
    Path(path).write_text("\n".join(lines) + "\n")
