"""The bed file of ``preparation.file``: a particle CSV, a LIGGGHTS data file or a
LIGGGHTS ``dump custom`` frame, read into the explicit particles of a case.

The format is chosen by content: a file whose first non-blank line begins with
``ITEM:`` is a dump (io/liggghts.py reads it); a file whose header declares ``N atoms``
is a data file (io/liggghts_data.py); a file whose first line holds a comma is a
particle CSV (io/particles.py).  A LIGGGHTS file names atom types, which
``preparation.types`` maps to species; its radii become the spheres' dry radii, and a
density (or a dump's mass) that differs from the species' material density is refused.
Every problem is a CaseError that starts with the key it concerns.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import CaseError, UserError
from .particles import read_particle_csv
from .text import read_text

# Relative slack on a file's density against the species' material density: a dump
# prints 6 significant digits of mass and radius (%g), so its density is known to about
# 2e-5; a real mismatch is far larger.
DENSITY_TOLERANCE = 1e-3
# A sphere of a file may be larger than its species' radius by up to this factor: the
# neighbour lists and the time step are sized from the species' radius, which must be
# the smallest of its spheres (to round-off, RADIUS_TOLERANCE).
LARGEST_RADIUS_FACTOR = 2.0
RADIUS_TOLERANCE = 1e-6
FORMATS = ("csv", "liggghts-data", "liggghts-dump")


@dataclass
class LiggghtsBed:
    """Spheres of a LIGGGHTS file before their types are mapped: per sphere an atom id,
    an atom type, a radius, a density (None where the file has neither density nor
    mass), centre, velocity and spin."""

    path: Path
    format: str
    where: str  # e.g. "timestep 12000" for a dump
    id: np.ndarray
    type: np.ndarray
    radius: np.ndarray
    density: np.ndarray | None
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray


def bed_format(path: Path) -> str:
    """csv, liggghts-data or liggghts-dump, from the file's content."""
    from .liggghts_data import looks_like_data_file

    text = read_text(path, "preparation.file:", "save the file as UTF-8 text", encoding="utf-8-sig")
    first = next((line.strip() for line in text.splitlines() if line.strip()), "")
    if first.startswith("ITEM:"):
        return "liggghts-dump"
    if looks_like_data_file(text):
        return "liggghts-data"
    if "," in first:
        return "csv"
    raise CaseError(f"preparation.file: {path} is none of the bed formats: a particle CSV (header x,y,z,species), "
                    "a LIGGGHTS data file (write_data: a title line, then 'N atoms') or a LIGGGHTS dump custom "
                    "file (ITEM: lines)")


def read_bed(path: Path, types: dict, dump_timestep: int | None, case) -> list[dict]:
    """The explicit particles of ``path`` for ``case`` (species, x, v, omega and, for
    LIGGGHTS files, radius): ``types`` maps atom types (TOML keys, strings) to species
    names; ``dump_timestep`` picks a dump's frame (default the last)."""
    if not path.is_file():
        raise CaseError(f"preparation.file: {path} does not exist")
    fmt = bed_format(path)
    if fmt == "csv":
        if types:
            raise CaseError(f"preparation.types is given but {path} is a particle CSV, whose rows name their "
                            "species; remove preparation.types")
        if dump_timestep is not None:
            raise CaseError(f"preparation.dump_timestep is given but {path} is a particle CSV, not a dump; "
                            "remove preparation.dump_timestep")
        return read_particle_csv(path)
    try:
        bed = _read_liggghts(path, fmt, dump_timestep)
    except CaseError:
        raise
    except UserError as exc:
        raise CaseError(f"preparation.file: {exc}") from None
    return _particles(bed, _type_map(bed, types, case), case)


def _read_liggghts(path: Path, fmt: str, dump_timestep: int | None) -> LiggghtsBed:
    from .liggghts import read_dump
    from .liggghts_data import read_data_file

    if fmt == "liggghts-data":
        if dump_timestep is not None:
            raise CaseError(f"preparation.dump_timestep is given but {path} is a LIGGGHTS data file, which holds "
                            "one bed; remove preparation.dump_timestep")
        data = read_data_file(path)
        return LiggghtsBed(path, fmt, "", data.id, data.type, data.radius, data.density, data.x, data.v,
                           data.omega)
    snapshots = read_dump(path)
    if dump_timestep is None:
        snap = snapshots[-1]
    else:
        chosen = [s for s in snapshots if s.timestep == dump_timestep]
        if not chosen:
            steps = [s.timestep for s in snapshots]
            shown = ", ".join(map(str, steps[:5])) + (f", ... {steps[-1]}" if len(steps) > 5 else "")
            raise CaseError(f"preparation.dump_timestep = {dump_timestep}: {path} has no frame of that timestep "
                            f"(its frames: {shown}); give one of them, or leave the key out for the last")
        snap = chosen[-1]
    cols = snap.columns
    n = snap.count

    def vectors(names):
        present = [c in cols for c in names]
        if any(present) and not all(present):
            missing = [c for c, p in zip(names, present) if not p]
            raise CaseError(f"preparation.file: {path}, timestep {snap.timestep}: the dump has "
                            f"{' '.join(c for c in names if c in cols)} but not {' '.join(missing)}; give all three")
        return np.stack([cols[c] for c in names], axis=1) if all(present) else np.zeros((n, 3))

    spin = next((g for g in (("omegax", "omegay", "omegaz"), ("wx", "wy", "wz")) if any(c in cols for c in g)),
                ("omegax", "omegay", "omegaz"))
    radius = snap.radius
    density = cols.get("density")
    if density is None and snap.mass is not None:
        density = snap.mass / (4.0 / 3.0 * math.pi * radius ** 3)
    return LiggghtsBed(path, fmt, f", timestep {snap.timestep}", snap.columns["id"], snap.type, radius, density,
                       snap.x, vectors(("vx", "vy", "vz")), vectors(spin))


def _type_map(bed: LiggghtsBed, types: dict, case) -> dict[int, int]:
    """Atom type -> species index, from ``preparation.types``."""
    present = sorted(set(bed.type.tolist()))
    names = [s.name for s in case.species]
    what = "data file" if bed.format == "liggghts-data" else "dump"
    if not types:
        example = ", ".join(f'{t} = "{names[min(k, len(names) - 1)]}"' for k, t in enumerate(present[:3]))
        raise CaseError(f"preparation.types is missing: {bed.path} is a LIGGGHTS {what} of atom type(s) "
                        f"{', '.join(map(str, present))}; map each to a species, e.g. preparation.types = "
                        f"{{{example}}}")
    mapping = {}
    for key, name in types.items():
        try:
            atom_type = int(key)
        except ValueError:
            atom_type = 0
        if atom_type < 1 or str(atom_type) != str(key).strip():
            raise CaseError(f"preparation.types: key {key!r} is not an atom type; keys are positive integers, "
                            f'e.g. preparation.types = {{1 = "{names[0]}"}}')
        if name not in names:
            raise CaseError(f"preparation.types.{key}: '{name}' is not a species; defined: {', '.join(names)}")
        mapping[atom_type] = names.index(name)
    unmapped = [t for t in present if t not in mapping]
    if unmapped:
        count = int(np.count_nonzero(bed.type == unmapped[0]))
        raise CaseError(f"preparation.types maps type(s) {', '.join(map(str, sorted(mapping)))} but {bed.path} "
                        f"has {count} atom(s) of type {unmapped[0]}; add {unmapped[0]} = \"NAME\" "
                        "(a species) to preparation.types")
    return mapping


def _particles(bed: LiggghtsBed, mapping: dict[int, int], case) -> list[dict]:
    """Particle dicts, after checking each sphere's radius and density against its
    species."""
    species = np.array([mapping[t] for t in bed.type.tolist()], dtype=np.int64)
    for s, sp in enumerate(case.species):
        mine = species == s
        if not mine.any():
            continue
        where = f"preparation.file: {bed.path}{bed.where}"
        types = ", ".join(str(t) for t, k in sorted(mapping.items()) if k == s)
        r = bed.radius[mine]
        smallest, largest = float(r.min()), float(r.max())
        if smallest < sp.radius * (1 - RADIUS_TOLERANCE):
            raise CaseError(f"{where}: type {types} (species {sp.name}) has spheres of radius {smallest:.6g} m, "
                            f"below species[{s}].radius = {sp.radius:.6g} m (the time step and the neighbour lists "
                            f"are sized from it, the smallest radius of its spheres); set species[{s}].radius = "
                            f"{smallest!r}")
        if largest > LARGEST_RADIUS_FACTOR * sp.radius * (1 + RADIUS_TOLERANCE):
            raise CaseError(f"{where}: type {types} (species {sp.name}) has spheres of radius {largest:.6g} m, more "
                            f"than {LARGEST_RADIUS_FACTOR:g} x species[{s}].radius = {sp.radius:.6g} m (the "
                            f"neighbour lists are sized from it); raise species[{s}].radius to {smallest!r} (the "
                            f"smallest of type {types}) or map the larger spheres to a species of their own")
        if bed.density is not None:
            material = case.materials.get(sp.material)
            expected = material.density if material is not None else 0.0
            off = np.abs(bed.density[mine] - expected) > DENSITY_TOLERANCE * max(expected, 1e-300)
            if expected > 0 and off.any():
                k = int(np.flatnonzero(mine)[np.argmax(off)])
                source = "density" if bed.format == "liggghts-data" else "mass / volume"
                raise CaseError(f"{where}: atom {int(bed.id[k])} (type {int(bed.type[k])}, species {sp.name}) has "
                                f"{source} {bed.density[k]:.6g} kg/m^3, material '{sp.material}' has "
                                f"{expected:.6g} (masses are the material's density x volume); set "
                                f"materials.{sp.material}.density = {bed.density[k]:.6g} or map the type to a "
                                "species of that density")
    names = [s.name for s in case.species]
    return [{"species": names[s], "x": x, "v": v, "omega": w, "radius": r}
            for s, x, v, w, r in zip(species.tolist(), bed.x.tolist(), bed.v.tolist(), bed.omega.tolist(),
                                     bed.radius.tolist())]
