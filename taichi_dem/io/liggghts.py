"""Reader of LIGGGHTS (and LAMMPS) ``dump custom`` text files.

A dump file holds one or more snapshots, each::

    ITEM: TIMESTEP
    120000
    ITEM: NUMBER OF ATOMS
    2589
    ITEM: BOX BOUNDS ff ff ff
    0 0.1
    0 0.1
    0 1
    ITEM: ATOMS id type x y z radius mass ...
    1 1 0.0123 0.0456 0.0031 0.002 5.36e-05 ...

Columns are found by the names in the ``ITEM: ATOMS`` header, in any order.  Needed:
``id``, ``type``, a position (``x y z``; else unwrapped ``xu yu zu``; else scaled
``xs ys zs`` or ``xsu ysu zsu``, converted with the box) and ``radius`` (or
``diameter``); ``mass`` is optional.  Other items (``ITEM: TIME``, ``ITEM: UNITS``...) are
skipped.  A triclinic box (``BOX BOUNDS xy xz yz``) is read as its bounding box.
Atoms are returned sorted by id.  Every problem is a UserError naming the file, the
line and the fix.
"""
from __future__ import annotations

import glob
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UserError

POSITION_COLUMNS = (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs"), ("xsu", "ysu", "zsu"))
DUMP_HINT = ("write the dump with e.g. 'dump d all custom 2500 post/dump*.liggghts "
             "id type x y z radius mass'")


@dataclass
class DumpSnapshot:
    """One snapshot of a dump: where it came from, its timestep, box and columns."""

    path: Path
    timestep: int
    box_lower: tuple[float, float, float]
    box_upper: tuple[float, float, float]
    columns: dict[str, np.ndarray] = field(repr=False)

    @property
    def count(self) -> int:
        return len(self.columns["id"])

    @property
    def x(self) -> np.ndarray:
        """Sphere centres (N, 3), m."""
        for names in POSITION_COLUMNS:
            if all(n in self.columns for n in names):
                x = np.stack([self.columns[n] for n in names], axis=1)
                if names[0].startswith("xs"):
                    lower = np.asarray(self.box_lower)
                    x = lower + x * (np.asarray(self.box_upper) - lower)
                return x
        raise KeyError("position")  # excluded by the reader

    @property
    def radius(self) -> np.ndarray:
        if "radius" in self.columns:
            return self.columns["radius"]
        return 0.5 * self.columns["diameter"]

    @property
    def mass(self) -> np.ndarray | None:
        return self.columns.get("mass")

    @property
    def type(self) -> np.ndarray:
        return self.columns["type"].astype(np.int64)


def _missing_columns(names: list[str]) -> list[str]:
    missing = [n for n in ("id", "type") if n not in names]
    if not any(all(n in names for n in group) for group in POSITION_COLUMNS):
        missing.append("x y z")
    if "radius" not in names and "diameter" not in names:
        missing.append("radius")
    return missing


# How far a position may lie outside its box before the dump is called damaged: wrapped
# (x y z) and scaled coordinates stray a little past a periodic bound between
# re-neighbourings, unwrapped ones (xu yu zu) by whole box lengths.
WRAPPED_MARGIN = 1.0      # box extents
UNWRAPPED_MARGIN = 1e6    # box extents


def _check_atoms(table: np.ndarray, names: list[str], lower, upper, where: str, first_line: int) -> None:
    """Atom values a real dump holds: finite, integral positive ids and types with no
    id twice, positive radii (and masses), positions within reach of the box."""
    def fail(row: int, message: str):
        raise UserError(f"{where}, line {first_line + row + 1}: {message}; the dump is damaged")

    extent = np.asarray(upper) - np.asarray(lower)
    bad = ~np.isfinite(table)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        fail(row, f"{names[col]} is {float(table[row, col])!r}, not a finite number")
    for name in ("id", "type"):
        values = table[:, names.index(name)]
        wrong = (values != np.round(values)) | (values < 1) | (values > 2 ** 53)
        if wrong.any():
            row = int(np.argmax(wrong))
            fail(row, f"{name} {float(values[row])!r} is not a positive integer")
    ids = table[:, names.index("id")]
    unique, first, counts = np.unique(ids, return_index=True, return_counts=True)
    if (counts > 1).any():
        twice = unique[counts > 1][0]
        rows = np.flatnonzero(ids == twice)
        fail(int(rows[1]), f"atom id {int(twice)} appears twice in one snapshot (also line {first_line + rows[0] + 1})")
    for name in ("radius", "diameter", "mass"):
        if name in names:
            values = table[:, names.index(name)]
            if (values <= 0).any():
                row = int(np.argmax(values <= 0))
                fail(row, f"{name} {float(values[row])!r} is not positive")
            if name != "mass":
                radius = values / 2 if name == "diameter" else values
                if (radius > extent.max()).any():
                    row = int(np.argmax(radius > extent.max()))
                    fail(row, f"{name} {float(values[row])!r} is larger than the box (largest side {extent.max():g})")
    for group in POSITION_COLUMNS:
        if not all(n in names for n in group):
            continue
        x = table[:, [names.index(n) for n in group]]
        if group[0].startswith("xs"):
            x = np.asarray(lower) + x * extent
        margin = (UNWRAPPED_MARGIN if group[0].endswith("u") else WRAPPED_MARGIN) * extent
        outside = ((x < np.asarray(lower) - margin) | (x > np.asarray(upper) + margin)).any(axis=1)
        if outside.any():
            row = int(np.argmax(outside))
            fail(row, f"position {' '.join(group)} = {x[row].tolist()} lies far outside the box "
                      f"{list(lower)} to {list(upper)}")
        break


def read_dump(path: str | Path) -> list[DumpSnapshot]:
    """Every snapshot of one dump file, in file order."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path} does not exist or is not a file; give LIGGGHTS dump files")
    try:
        text = path.read_text(errors="replace")
    except OSError as exc:
        raise UserError(f"cannot read {path}: {exc.strerror}") from None
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise UserError(f"{path} is empty: no snapshot to read; check that LIGGGHTS finished "
                        "writing it, or leave it out of the pattern")
    snapshots = []
    k = 0
    timestep = count = None
    lower = upper = None

    def number_line(what: str, convert):
        """The one number on the line after an ITEM line (TIMESTEP, NUMBER OF ATOMS)."""
        fields = need(1, f"ITEM: {what}")[0].split()
        if not fields:
            raise UserError(f"{path}, line {k + 1}: the line after ITEM: {what} is blank; it must hold "
                            "a number: the dump is damaged")
        return convert(fields[0])

    def need(n: int, what: str) -> list[str]:
        if k + n > len(lines):
            raise UserError(f"{path}: the file ends inside {what} (line {len(lines)}); the dump is "
                            "truncated: drop this file or let LIGGGHTS finish writing it")
        return lines[k:k + n]

    while k < len(lines):
        line = lines[k].strip()
        k += 1
        if not line:
            continue
        if not line.startswith("ITEM:"):
            raise UserError(f"{path}, line {k}: expected an 'ITEM:' line, found {line[:60]!r}; this "
                            "is not a LIGGGHTS dump custom text file")
        item = line[5:].strip()
        try:
            if item == "TIMESTEP":
                timestep = number_line("TIMESTEP", int)
                if timestep < 0:
                    raise UserError(f"{path}, line {k + 1}: TIMESTEP {timestep} is negative; the dump is damaged")
                k += 1
                count = lower = upper = None
            elif item == "NUMBER OF ATOMS":
                count = number_line("NUMBER OF ATOMS", int)
                if count < 0:
                    raise UserError(f"{path}, line {k + 1}: NUMBER OF ATOMS is {count}, below 0; the dump is damaged")
                k += 1
            elif item.startswith("BOX BOUNDS"):
                rows = [r.split() for r in need(3, "ITEM: BOX BOUNDS")]
                for j, r in enumerate(rows):
                    if len(r) < 2:
                        raise UserError(f"{path}, line {k + j + 1}: a BOX BOUNDS line needs a low and a high "
                                        f"bound, found {len(r)} value(s); the dump is damaged")
                lower = tuple(float(r[0]) for r in rows)
                upper = tuple(float(r[1]) for r in rows)
                for j, (lo, hi) in enumerate(zip(lower, upper)):
                    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                        raise UserError(f"{path}, line {k + j + 1}: BOX BOUNDS {'xyz'[j]} runs from {lo!r} to {hi!r}; "
                                        "the low bound must be a finite number below the high one: the dump is damaged")
                k += 3
            elif item.startswith("ATOMS"):
                names = item.split()[1:]
                if timestep is None or count is None:
                    raise UserError(f"{path}, line {k}: ITEM: ATOMS comes before ITEM: TIMESTEP and "
                                    "ITEM: NUMBER OF ATOMS; the file is not a complete dump")
                repeated = sorted({n for n in names if names.count(n) > 1})
                if repeated:
                    raise UserError(f"{path}, line {k}: the ATOMS header names column {repeated[0]} twice; "
                                    "the dump is damaged")
                missing = _missing_columns(names)
                if missing:
                    raise UserError(f"{path}, timestep {timestep}: the dump has no column "
                                    f"{', '.join(missing)} (it has: {' '.join(names) or 'none'}); "
                                    + DUMP_HINT)
                if lower is None:
                    raise UserError(f"{path}, timestep {timestep}: no ITEM: BOX BOUNDS before the atoms")
                block = need(count, f"the {count} atoms of timestep {timestep}")
                start = k
                k += count
                values = np.array(" ".join(block).split(), dtype=np.float64) if count else np.zeros(0)
                if values.size != count * len(names):
                    bad = next((i for i, r in enumerate(block) if len(r.split()) != len(names)), 0)
                    raise UserError(f"{path}, line {start + bad + 1}: an atom line has "
                                    f"{len(block[bad].split())} values, the ATOMS header names "
                                    f"{len(names)}; the dump is damaged")
                table = values.reshape(count, len(names))
                _check_atoms(table, names, lower, upper, f"{path}, timestep {timestep}", start)
                order = np.argsort(table[:, names.index("id")], kind="stable")
                columns = {n: table[order, j] for j, n in enumerate(names)}
                columns["id"] = columns["id"].astype(np.int64)
                snapshots.append(DumpSnapshot(path, timestep, lower, upper, columns))
                timestep = count = None
            else:
                # An item this reader does not use: skip its lines.
                while k < len(lines) and not lines[k].lstrip().startswith("ITEM:"):
                    k += 1
        except ValueError as exc:
            raise UserError(f"{path}, near line {k}: a value is not a number ({exc}); "
                            "the dump is damaged") from None
    if not snapshots:
        raise UserError(f"{path} holds no complete snapshot (no ITEM: ATOMS block); "
                        "it is not a LIGGGHTS dump custom file")
    return snapshots


def expand_dump_paths(patterns: str | Path | list) -> list[Path]:
    """Files matching the glob ``patterns`` (one or a list; plain paths match
    themselves), without repeats.  No match is a UserError."""
    if isinstance(patterns, (str, Path)):
        patterns = [patterns]
    paths: list[Path] = []
    for pattern in patterns:
        matched = sorted(glob.glob(str(pattern)))
        if not matched:
            raise UserError(f"no file matches {str(pattern)!r}; quote the pattern "
                            "(e.g. 'post/dump*.liggghts') and check the folder")
        for m in matched:
            p = Path(m)
            if p not in paths:
                paths.append(p)
    return paths


def read_dumps(patterns: str | Path | list) -> list[DumpSnapshot]:
    """Every snapshot of every matching file, sorted by timestep.  Two snapshots with
    the same timestep (overlapping restarts) are a UserError naming both files."""
    snapshots = [s for path in expand_dump_paths(patterns) for s in read_dump(path)]
    snapshots.sort(key=lambda s: s.timestep)
    for a, b in zip(snapshots, snapshots[1:]):
        if a.timestep == b.timestep:
            raise UserError(f"timestep {a.timestep} appears twice ({a.path} and {b.path}); "
                            "narrow the pattern so each output time is read once")
    return snapshots


def write_dump(path: str | Path, snapshots: list[dict]) -> None:
    """Write ``dump custom`` text (used by tests and converters): each snapshot a dict
    with ``timestep``, ``box`` ((lower), (upper)) and ``columns`` (name -> array, in
    header order)."""
    with open(path, "w") as fh:
        for snap in snapshots:
            cols = snap["columns"]
            names = list(cols)
            n = len(next(iter(cols.values())))
            lower, upper = snap["box"]
            fh.write(f"ITEM: TIMESTEP\n{int(snap['timestep'])}\nITEM: NUMBER OF ATOMS\n{n}\n")
            fh.write("ITEM: BOX BOUNDS ff ff ff\n")
            for lo, hi in zip(lower, upper):
                fh.write(f"{lo!r} {hi!r}\n")
            fh.write("ITEM: ATOMS " + " ".join(names) + "\n")
            for i in range(n):
                fh.write(" ".join(_fmt(cols[c][i]) for c in names) + "\n")


def _fmt(v) -> str:
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))
