"""Mixing indices on sampling cells: Lacey's M1 and Govender's M2 (generalised).

Both are 1 for a fully mixed bed and 0 for a fully segregated one.  Concentrations are
mass fractions.  Only cells holding more than ``min_spheres`` (default 10) spheres
qualify; the number of qualifying cells is returned with each value.

Lacey (study's adaptation to a growing bed)::

    M1 = (s0^2 - s^2) / (s0^2 - sr^2)
    s^2  = sum_i (phi_i - phi_m)^2 / N1        over the N1 qualifying cells
    s0^2 = phi_m (1 - phi_m)                   fully segregated variance
    sr^2 = phi_m (1 - phi_m) / n_p             random-mixture variance
    n_p  = V_cell / v_fine                     most spheres a cell could hold

phi_i: fines' mass fraction in cell i (fines over all spheres in the cell, whatever
their species); phi_m: the same over the whole bed; v_fine: the mean volume of a fine
sphere now (fines swell, so n_p falls with time); V_cell: the cell volume (cubes cut by
a wall are smaller: n_p is then the mean over qualifying cells).  Undefined (NaN): no
qualifying cell, no fines or only fines (s0^2 = 0), or n_p <= 1.

Govender, generalised to unequal overall fractions and K >= 2 species::

    q_i,s = phi_i,s / Phi_s                    cell fraction over overall fraction
    M2_i  = (sum_s q_i,s / max_s q_i,s - 1) / (K - 1)
    M2    = mean of M2_i over qualifying cells

Phi_s: species s's mass fraction in the whole bed; K: the number of species present in
the bed (Phi_s > 0).  For two species of equal overall mass (Phi_f = Phi_c = 1/2) the
normalisation cancels and M2_i = phi_f / MaxD + phi_c / MaxD - 1, Govender's form.  M2_i
is 1 when every species is present in its overall proportion, 0 when the cell holds one
species only.  Undefined (NaN): fewer than two species in the bed, no qualifying cell.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .cells import CellAssignment

MIN_SPHERES = 10


@dataclass(frozen=True)
class IndexValue:
    """A mixing index and the number of cells it was averaged over."""

    value: float
    cell_count: int


def cell_species_mass(cells: CellAssignment, mass: np.ndarray, species: np.ndarray,
                      species_count: int) -> np.ndarray:
    """(K_cells, species_count) mass of each species in each cell (kg)."""
    out = np.zeros((len(cells.counts), species_count))
    np.add.at(out, (cells.labels, np.asarray(species, dtype=np.int64)), np.asarray(mass, dtype=np.float64))
    return out


def lacey_index(cells: CellAssignment, mass, species, radius, fine: int,
                min_spheres: int = MIN_SPHERES) -> IndexValue:
    """Lacey's M1 with the study's adaptation (module docstring).  ``fine``: species
    index of the fines."""
    mass = np.asarray(mass, dtype=np.float64)
    species = np.asarray(species, dtype=np.int64)
    radius = np.asarray(radius, dtype=np.float64)
    keep = cells.counts > min_spheres
    n1 = int(np.count_nonzero(keep))
    is_fine = species == fine
    total = mass.sum()
    if n1 == 0 or not is_fine.any() or total <= 0:
        return IndexValue(math.nan, n1)
    phi_m = mass[is_fine].sum() / total
    s0 = phi_m * (1.0 - phi_m)
    if s0 <= 0:
        return IndexValue(math.nan, n1)
    cell_mass = np.bincount(cells.labels, weights=mass, minlength=len(cells.counts))
    cell_fine = np.bincount(cells.labels, weights=np.where(is_fine, mass, 0.0), minlength=len(cells.counts))
    keep &= cell_mass > 0
    n1 = int(np.count_nonzero(keep))
    if n1 == 0:
        return IndexValue(math.nan, 0)
    phi = cell_fine[keep] / cell_mass[keep]
    s2 = float(np.mean((phi - phi_m) ** 2))
    fine_volume = float(np.mean(4.0 / 3.0 * math.pi * radius[is_fine] ** 3))
    n_p = float(np.mean(cells.volumes[keep])) / fine_volume
    if n_p <= 1.0:
        return IndexValue(math.nan, n1)
    sr = s0 / n_p
    return IndexValue((s0 - s2) / (s0 - sr), n1)


def govender_cell_indices(cells: CellAssignment, mass, species, species_count: int,
                          min_spheres: int = MIN_SPHERES) -> tuple[np.ndarray, np.ndarray]:
    """M2_i of every cell (NaN for cells that do not qualify) and the mask of
    qualifying cells.  All species present in the bed take part (module docstring)."""
    mass = np.asarray(mass, dtype=np.float64)
    per_cell = cell_species_mass(cells, mass, species, species_count)
    overall = per_cell.sum(axis=0)
    present = overall > 0
    k = int(np.count_nonzero(present))
    cell_mass = per_cell.sum(axis=1)
    keep = (cells.counts > min_spheres) & (cell_mass > 0)
    m2 = np.full(len(cells.counts), math.nan)
    if k < 2 or not keep.any():
        return m2, keep
    overall_fraction = overall[present] / overall.sum()
    fraction = per_cell[keep][:, present] / cell_mass[keep, None]
    q = fraction / overall_fraction
    m2[keep] = (q.sum(axis=1) / q.max(axis=1) - 1.0) / (k - 1)
    return m2, keep


def govender_index(cells: CellAssignment, mass, species, species_count: int,
                   min_spheres: int = MIN_SPHERES) -> IndexValue:
    """Govender's M2 generalised (module docstring): mean of M2_i over qualifying cells."""
    m2, keep = govender_cell_indices(cells, mass, species, species_count, min_spheres)
    n = int(np.count_nonzero(keep))
    if n == 0 or np.isnan(m2[keep]).all():
        return IndexValue(math.nan, n)
    return IndexValue(float(np.mean(m2[keep])), n)
