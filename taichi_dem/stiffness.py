"""The bed's stiffest sphere: a bound on the highest frequency of its contact springs.

A swelling bed does not soften as fast as its spheres grow: as they swell the bed
grows deeper and heavier, overlaps grow (on the study's SR 2 bed the mean overlap rises
from 8 % to 48 % of the effective radius in 20 s) and so does the number of contacts
per sphere (6 to 9), so the highest contact frequency falls by 1.4x where the Rayleigh
time grows by 2.4x.  ``frequency_bound`` measures it from a sample of the bed, and a
step that follows the swelling bed (time.follow_rayleigh with time.follow_limit =
"stiffness", simulation.Simulation.current_time_step) never grows faster than it falls.

The bound is Gershgorin's on the normal Hertz springs alone: each sphere i with mass
m_i and contacts j of tangent stiffness S_ij = dF_n/d(overlap) (walls w included)
bounds the squared frequency by (2 sum_j S_ij + sum_w S_iw) / m_i, and the bed's bound
is the largest over its spheres.  Tangential springs and rotation raise the true
frequency by a factor that depends on the materials only, so the ratio of two bounds
of one bed is what a step can follow.
"""
from __future__ import annotations

import numpy as np

from .contact.model import parameter_tables
from .guard import pair_overlaps, wall_gaps
from .physics import hertz_tangent_stiffness


class StiffnessProbe:
    """Frequency bounds of one case's bed (the case's species-pair moduli, its walls)."""

    def __init__(self, case):
        tables = parameter_tables(case)
        self.box = case.box
        self.pair_youngs = tables["pair_youngs"]
        self.wall_youngs = tables["wall_youngs"] if case.box.wall_material in case.materials else None

    def frequency_bound(self, snapshot: dict, contacts: np.ndarray) -> float:
        """Upper bound (rad/s) on the bed's highest normal contact frequency now, from a
        snapshot (x, radius, mass, species) and its overlapping pairs (M, 2)."""
        r, m, species = snapshot["radius"], snapshot["mass"], snapshot["species"]
        if len(r) == 0:
            return 0.0
        load = np.zeros(len(r))
        if len(contacts):
            i, j = contacts[:, 0], contacts[:, 1]
            overlap = np.maximum(pair_overlaps(snapshot, contacts), 0.0)
            s = hertz_tangent_stiffness(self.pair_youngs[species[i], species[j]], r[i] * r[j] / (r[i] + r[j]), overlap)
            load += 2.0 * (np.bincount(i, s, len(r)) + np.bincount(j, s, len(r)))
        if self.wall_youngs is not None:
            for gap in wall_gaps(snapshot, self.box):
                load += hertz_tangent_stiffness(self.wall_youngs[species], r, np.maximum(r - gap, 0.0))
        return float(np.sqrt(np.max(load / m)))
