"""The indices over time: one row per snapshot, as written to ``indices.csv``.

The engine's run loop calls, at every output time::

    tracker = IndexTracker.from_meta(meta)          # run.json as a dict
    row = tracker.add(t, x, radius, mass, species)  # dict of INDEX_COLUMNS (+ cm_<name>)

Snapshots with t < 0 (preparation) are skipped (``add`` returns None); the first with
t >= 0 is the reference of D_p, v_p, v_b and vbar_p.  ``taichi-dem analyze`` replays
the same tracker over a run's frames.
"""
from __future__ import annotations

import math
import re

import numpy as np

from ..errors import UserError
from .cells import Box, SamplingCells
from .contacts import clean_contacts, contact_counts, find_contacts
from .mixing import MIN_SPHERES, govender_index, lacey_index
from .percolation import BED_HEIGHT_PERCENTILE, bed_height, centre_of_mass_z, percolation
from .segregation import segregation_index_from_counts

INDEX_COLUMNS = [
    "t", "S", "M1", "M2", "M1_cells", "M2_cells", "cm_fine", "cm_coarse", "bed_height",
    "D_p", "v_p", "v_b", "vbar_p", "C_ff", "C_fc", "C_cc", "sphere_count", "fine_fraction",
]
"""Columns of every row, in order.  ``C_ff``, ``C_fc``, ``C_cc``: contact counts behind S;
``fine_fraction``: the fines' mass fraction in the bed (phi_m); ``sphere_count``: spheres
in the snapshot.  Beds of more than two species add ``cm_<name>`` for every species."""


def column_name(species_name: str) -> str:
    """``cm_<name>`` with anything but letters, digits and ``_`` replaced by ``_``."""
    return "cm_" + re.sub(r"[^A-Za-z0-9_]", "_", species_name)


def _plain(value):
    """A Python int or float (numpy scalars print as ``np.float64(...)`` in CSV)."""
    if isinstance(value, (int, np.integer)):
        return int(value)
    return float(value)


class IndexTracker:
    """Computes the mixing and percolation indices of successive snapshots.

    ``species_names[i]`` names species index ``i``; ``fine`` and ``coarse`` are the names
    of the two species the binary indices (S, M1, D_p) compare; ``cell_size`` (m) is the
    slab thickness (or cube edge with ``cell_shape="cube"``); ``box`` the container
    (sets the cells' origin and volume, and the floor of the bed height).
    """

    def __init__(self, species_names: list[str], fine: str, coarse: str, cell_size: float,
                 box: Box | None = None, cell_shape: str = "slab", min_spheres: int = MIN_SPHERES,
                 bed_height_percentile: float = BED_HEIGHT_PERCENTILE, source: str = "the tracker"):
        self.species_names = list(species_names)
        for role, name in (("fine", fine), ("coarse", coarse)):
            if name not in self.species_names:
                raise UserError(f"{source}: the {role} species {name!r} is not one of the species "
                                f"{self.species_names}; name one of them (analyze: --fine/--coarse; "
                                "run.json: analysis.fine/coarse)")
        if fine == coarse:
            raise UserError(f"{source}: fine and coarse are both {fine!r}; name two different species")
        self.fine = self.species_names.index(fine)
        self.coarse = self.species_names.index(coarse)
        try:
            self.cells = SamplingCells(float(cell_size), cell_shape, box)
        except (TypeError, ValueError) as exc:
            raise UserError(f"{source}: {exc}") from None
        self.box = box
        self.min_spheres = int(min_spheres)
        self.bed_height_percentile = float(bed_height_percentile)
        self.columns = list(INDEX_COLUMNS)
        self._species_columns: list[tuple[int, str]] = []
        if len(self.species_names) > 2:
            for k, name in enumerate(self.species_names):
                col = column_name(name)
                role_col = {self.fine: "cm_fine", self.coarse: "cm_coarse"}.get(k)
                if col == role_col:
                    continue
                if col in self.columns:
                    raise UserError(f"{source}: species {name!r} gives column {col!r}, which "
                                    "another column already uses; rename the species")
                self.columns.append(col)
                self._species_columns.append((k, col))
        self.reference: dict | None = None
        self.rows: list[dict] = []

    @classmethod
    def from_meta(cls, meta: dict, source: str = "run.json", **options) -> "IndexTracker":
        """From a run.json dict (docs/run-folder.md): species names, ``analysis.fine``,
        ``analysis.coarse``, ``analysis.cell_size`` and ``box``.  ``options`` override
        the keyword arguments of the constructor (``cell_size`` included)."""
        try:
            names = [s["name"] for s in meta["species"]]
            analysis = meta.get("analysis", {})
            fine = options.pop("fine", None) or analysis.get("fine", "fine")
            coarse = options.pop("coarse", None) or analysis.get("coarse", "coarse")
            cell_size = options.pop("cell_size", None) or analysis.get("cell_size")
            if cell_size is None:
                radii = [s.get("final_radius") for s in meta["species"]]
                if None in radii:
                    raise UserError(f"{source} gives no analysis.cell_size and not every species has a "
                                    "final_radius; give the cell size (--cell-size)")
                cell_size = max(radii)
            box = options.pop("box", None)
            if box is None and meta.get("box"):
                box = Box.from_meta(meta["box"])
        except (KeyError, TypeError) as exc:
            raise UserError(f"{source} lacks {exc} (see docs/run-folder.md); the run folder is "
                            "damaged or from another version") from None
        return cls(names, fine, coarse, cell_size, box=box, source=source, **options)

    def add(self, t: float, x, radius, mass, species, contacts=None) -> dict | None:
        """Indices of one snapshot (numpy arrays: ``x`` (N,3) m, ``radius`` (N,) m,
        ``mass`` (N,) kg, ``species`` (N,) int index; ``contacts`` (M,2) sphere-index pairs
        or None to find them).  Returns the row (a dict over ``self.columns``), or None
        for t < 0.  The first row with t >= 0 becomes the reference."""
        t = float(t)
        if t < 0:
            return None
        x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        radius = np.asarray(radius, dtype=np.float64).reshape(-1)
        mass = np.asarray(mass, dtype=np.float64).reshape(-1)
        species = np.asarray(species, dtype=np.int64).reshape(-1)
        n = len(x)
        if not (len(radius) == len(mass) == len(species) == n):
            raise ValueError(f"snapshot arrays differ in length: x {n}, radius {len(radius)}, "
                             f"mass {len(mass)}, species {len(species)}")
        if n and (species.min() < 0 or species.max() >= len(self.species_names)):
            raise ValueError(f"species indices must lie in [0, {len(self.species_names)}), got "
                             f"{species.min()} to {species.max()}")
        pairs = find_contacts(x, radius) if contacts is None else clean_contacts(contacts, n)
        c_ff, c_fc, c_cc = contact_counts(species, pairs, self.fine, self.coarse)
        cells = self.cells.assign(x, radius) if n else None
        if cells is not None:
            m1 = lacey_index(cells, mass, species, radius, self.fine, self.min_spheres)
            m2 = govender_index(cells, mass, species, len(self.species_names), self.min_spheres)
            m1_value, m1_cells, m2_value, m2_cells = m1.value, m1.cell_count, m2.value, m2.cell_count
        else:
            m1_value = m2_value = math.nan
            m1_cells = m2_cells = 0
        floor = self.box.lower[2] if self.box is not None else 0.0
        cm_f = centre_of_mass_z(x, mass, species, self.fine)
        cm_c = centre_of_mass_z(x, mass, species, self.coarse)
        height = bed_height(x, radius, floor, self.bed_height_percentile)
        total = mass.sum()
        if self.reference is None:
            self.reference = {"t": t, "cm_fine": cm_f, "cm_coarse": cm_c, "bed_height": height}
        ref = self.reference
        row = {
            "t": t,
            "S": segregation_index_from_counts(c_cc, c_fc, c_ff),
            "M1": m1_value, "M2": m2_value, "M1_cells": m1_cells, "M2_cells": m2_cells,
            "cm_fine": cm_f, "cm_coarse": cm_c, "bed_height": height,
            **percolation(cm_f, cm_c, height, t - ref["t"], ref["cm_fine"], ref["cm_coarse"], ref["bed_height"]),
            "C_ff": c_ff, "C_fc": c_fc, "C_cc": c_cc, "sphere_count": n,
            "fine_fraction": float(mass[species == self.fine].sum() / total) if total > 0 else math.nan,
        }
        for k, col in self._species_columns:
            row[col] = centre_of_mass_z(x, mass, species, k)
        row = {c: _plain(row[c]) for c in self.columns}
        self.rows.append(row)
        return row
