"""The indices table of a whole run, from a run folder, a ``.pvd`` series or LIGGGHTS
dump files, through the same :class:`IndexTracker` the engine uses during a run.

Each source yields ``(t, snapshot)`` pairs, a snapshot being a dict of numpy arrays
``x``, ``radius``, ``mass``, ``species`` (0-based index into the species names).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np

from ..errors import UserError
from ..io.atomic import write_file
from ..io.run_folder import META_NAME, RunFolder, table_text
from .cells import Box
from .tracker import IndexTracker

DEFAULT_DENSITY = 1600.0


@dataclass
class Table:
    """A computed table: its columns, rows and the tracker's settings."""

    columns: list[str]
    rows: list[dict]
    tracker: IndexTracker

    def column(self, name: str) -> np.ndarray:
        return np.array([np.nan if r[name] is None else r[name] for r in self.rows], dtype=np.float64)

    def write_csv(self, path: str | Path) -> Path:
        path = Path(path)
        if path.parent and not path.parent.exists():
            raise UserError(f"cannot write {path}: the folder {path.parent} does not exist")
        write_file(path, table_text(self.columns, self.rows))  # whole: it may replace a run's indices.csv
        return path


def parse_species_map(text: str, option: str = "--species") -> dict[int, str]:
    """``"1=fine,2=coarse"`` to ``{1: "fine", 2: "coarse"}`` (atom type to species name;
    several types may share a name)."""
    out: dict[int, str] = {}
    for part in filter(None, (p.strip() for p in str(text).split(","))):
        key, sep, name = part.partition("=")
        try:
            type_ = int(key)
        except ValueError:
            type_ = None
        if not sep or type_ is None or not name.strip():
            raise UserError(f"{option} {text!r}: each entry must be TYPE=NAME with an integer atom "
                            "type, e.g. --species 1=fine,2=coarse")
        if type_ in out:
            raise UserError(f"{option} {text!r}: type {type_} is mapped twice")
        out[type_] = name.strip()
    if not out:
        raise UserError(f"{option} is empty; give e.g. --species 1=fine,2=coarse")
    return out


def species_of_types(types: np.ndarray, species_map: dict[int, str], names: list[str],
                     where: str, option: str = "--species") -> np.ndarray:
    """Species indices (into ``names``) of atom ``types``; an unmapped type is a UserError."""
    types = np.asarray(types, dtype=np.int64)
    unknown = sorted(set(np.unique(types).tolist()) - set(species_map))
    if unknown:
        raise UserError(f"{where}: atom type {', '.join(map(str, unknown))} appears but {option} maps "
                        f"only type {', '.join(map(str, sorted(species_map)))}; add e.g. "
                        f"{unknown[0]}=NAME to {option}")
    lookup = {t: names.index(n) for t, n in species_map.items()}
    return np.vectorize(lookup.__getitem__, otypes=[np.int64])(types) if len(types) else types


def compute_table(frames: Iterable[tuple[float, dict]], tracker: IndexTracker) -> Table:
    """Feed ``frames`` (time-sorted) through ``tracker``; frames with t < 0 are skipped."""
    rows = []
    for t, snap in frames:
        row = tracker.add(t, snap["x"], snap["radius"], snap["mass"], snap["species"], snap.get("contacts"))
        if row is not None:
            rows.append(row)
    return Table(list(tracker.columns), rows, tracker)


# ---------------------------------------------------------------- taichi_dem frames

def _frame_snapshot(path: Path, species_map: dict[int, str] | None, names: list[str] | None) -> dict:
    from ..io.vtk_series import read_frame

    try:
        frame = read_frame(path)
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: cannot read the frame ({exc}); the series is damaged") from None
    missing = [k for k in ("radius", "mass") if k not in frame]
    if species_map is None and "species" not in frame and "type" not in frame:
        missing.append("species")
    if species_map is not None and "type" not in frame:
        missing.append("type")
    if missing:
        raise UserError(f"{path} has no point array {', '.join(missing)}; it is not a taichi_dem "
                        "particle frame (see docs/run-folder.md)")
    if species_map is not None:
        species = species_of_types(frame["type"], species_map, names, str(path))
    elif "species" in frame:
        species = frame["species"].astype(np.int64)
    else:
        species = frame["type"].astype(np.int64) - 1
    return {"x": frame["x"], "radius": frame["radius"].astype(np.float64),
            "mass": frame["mass"].astype(np.float64), "species": species}


def _iter_frames(frames: list[tuple[float, Path]], species_map=None, names=None) -> Iterator[tuple[float, dict]]:
    for t, path in frames:
        if t < 0:
            continue
        yield t, _frame_snapshot(path, species_map, names)


def _list_pvd(pvd: Path) -> list[tuple[float, Path]]:
    from ..io.vtk_series import read_pvd

    try:
        frames = read_pvd(pvd)
    except (OSError, ValueError) as exc:
        raise UserError(f"{pvd}: {exc}") from None
    if not [f for f in frames if f[0] >= 0]:
        raise UserError(f"{pvd} lists no frame at t >= 0: nothing to analyse (the run has not "
                        "started soaking yet)")
    return frames


def _final_largest_radius(frames: list[tuple[float, Path]], where: str) -> float:
    snap = _frame_snapshot(frames[-1][1], None, None) if frames else None
    if snap is None or len(snap["radius"]) == 0:
        raise UserError(f"{where}: no sphere in the final frame to set the cell size; give --cell-size")
    return float(snap["radius"].max())


def table_from_run_folder(path: str | Path, **options) -> Table:
    """The table of a run folder (frames at t >= 0).  ``options``: IndexTracker keywords
    (``cell_size``, ``cell_shape``, ``min_spheres``, ``fine``, ``coarse``...); the cell
    size defaults to run.json's ``analysis.cell_size``, else the largest radius of the
    final frame."""
    folder = RunFolder(path)
    frames = _list_pvd(folder.pvd) if folder.pvd.is_file() else folder.frames()
    options = {k: v for k, v in options.items() if v is not None}
    meta = folder.meta
    source = str(folder.path / META_NAME)
    if "cell_size" not in options and not (meta.get("analysis") or {}).get("cell_size"):
        options["cell_size"] = _final_largest_radius(frames, str(folder.path))
    tracker = IndexTracker.from_meta(meta, source=source, **options)
    return compute_table(_iter_frames(frames), tracker)


def table_from_pvd(pvd: str | Path, species_map: dict[int, str] | None = None,
                   box: Box | None = None, **options) -> Table:
    """The table of a ``.pvd`` series.  With a run.json beside it and no ``species_map``,
    as a run folder.  Otherwise ``species_map``
    maps the frames' ``type`` array (species + 1) to names; the box defaults to the
    spheres' bounding box in the final frame and the cell size to its largest radius."""
    pvd = Path(pvd)
    if not pvd.is_file():
        raise UserError(f"{pvd} does not exist; give a run folder or a .pvd file")
    options = {k: v for k, v in options.items() if v is not None}
    if (pvd.parent / META_NAME).is_file() and species_map is None:
        folder = RunFolder(pvd.parent)
        frames = _list_pvd(pvd)
        if "cell_size" not in options and not (folder.meta.get("analysis") or {}).get("cell_size"):
            options["cell_size"] = _final_largest_radius(frames, str(pvd))
        tracker = IndexTracker.from_meta(folder.meta, source=str(pvd.parent / META_NAME),
                                         box=box, **options)
        return compute_table(_iter_frames(frames), tracker)
    if species_map is None:
        raise UserError(f"{pvd} has no {META_NAME} beside it, so its species are unnamed; give "
                        "--species TYPE=NAME,... (type = species index + 1), e.g. --species 1=fine,2=coarse")
    frames = _list_pvd(pvd)
    names = list(dict.fromkeys(species_map[t] for t in sorted(species_map)))
    final = _frame_snapshot(frames[-1][1], species_map, names)
    if box is None:
        box = Box.around(final["x"], final["radius"])
    cell_size = options.pop("cell_size", None) or float(final["radius"].max())
    fine = options.pop("fine", None) or "fine"
    coarse = options.pop("coarse", None) or "coarse"
    tracker = IndexTracker(names, fine, coarse, cell_size, box=box, source=f"{pvd} with --species",
                           **options)
    return compute_table(_iter_frames(frames, species_map, names), tracker)


# ---------------------------------------------------------------- LIGGGHTS dumps

def table_from_liggghts(patterns, species_map: dict[int, str], dt: float, t0_step: int | None = None,
                        density: float = DEFAULT_DENSITY, box: Box | None = None, **options) -> Table:
    """The table of LIGGGHTS ``dump custom`` files (glob ``patterns``).

    Time t = (timestep - ``t0_step``) * ``dt``; ``t0_step`` defaults to the first
    snapshot's timestep (time measured from the first dump); snapshots before it
    (t < 0) are skipped.  Masses: the ``mass`` column, else ``density`` * 4/3 pi r^3.
    Box: the BOX BOUNDS of the reference snapshot (first at t >= 0) unless ``box``.  Cell
    size: ``cell_size`` option, else the largest radius of the final snapshot."""
    from ..io.liggghts import read_dumps

    if not (dt and dt > 0 and math.isfinite(dt)):
        raise UserError(f"--dt must be the LIGGGHTS time step in s (positive), not {dt!r}")
    if not (density > 0):
        raise UserError(f"--density must be positive (kg/m^3), not {density!r}")
    snapshots = read_dumps(patterns)
    if t0_step is None:
        t0_step = snapshots[0].timestep
    names = list(dict.fromkeys(species_map[t] for t in sorted(species_map)))
    kept = [s for s in snapshots if s.timestep >= t0_step]
    if not kept:
        raise UserError(f"no dump snapshot at or after --t0-step {t0_step} (the last is timestep "
                        f"{snapshots[-1].timestep} in {snapshots[-1].path})")
    empty = next((s for s in kept if s.count == 0), None)
    if empty is not None:
        raise UserError(f"{empty.path}, timestep {empty.timestep}: the snapshot holds no atom, so it has no "
                        "indices; start after it (--t0-step) or leave its file out of the pattern")
    options = {k: v for k, v in options.items() if v is not None}
    cell_size = options.pop("cell_size", None) or float(kept[-1].radius.max())
    if box is None:
        box = Box(kept[0].box_lower, kept[0].box_upper)
    fine = options.pop("fine", None) or "fine"
    coarse = options.pop("coarse", None) or "coarse"
    tracker = IndexTracker(names, fine, coarse, cell_size, box=box,
                           source=f"--species {','.join(f'{t}={n}' for t, n in species_map.items())}",
                           **options)

    def frames():
        for s in kept:
            where = f"{s.path}, timestep {s.timestep}"
            species = species_of_types(s.type, species_map, names, where)
            radius = s.radius
            mass = s.mass if s.mass is not None else density * 4.0 / 3.0 * math.pi * radius ** 3
            yield (s.timestep - t0_step) * dt, {"x": s.x, "radius": radius, "mass": mass, "species": species}

    return compute_table(frames(), tracker)

