"""The normal force of given sphere pairs, through the run's own contact model.

For force-chain output (io/contact_series.py): a snapshot's touching pairs go through
the same ``ContactModel.sphere_pair`` and ``ContactModel.force`` (Hertz normal slot,
restitution damping, the case's ``clip_normal_force``) as the step, so the law is
written once, in contact/.  The normal force is the force's component along the
contact normal n (from j to i): F_n = k_n d - gamma_n v_n, positive repels.  The
tangential slot is handed a zero spring and dt = 0; its force lies in the tangent
plane and does not enter F_n.

Taichi must be initialised (the Simulation does it) before this module is imported.
"""

import numpy as np
import taichi as ti

from .contact import geometry
from .runtime import host_real


@ti.data_oriented
class ContactForces:
    """Evaluates overlap and normal force of pairs of a snapshot with ``contact`` (the
    engine's ContactModel)."""

    def __init__(self, contact):
        self.contact = contact

    @ti.kernel
    def _evaluate_normal_forces(self, pairs: ti.types.ndarray(), x: ti.types.ndarray(), v: ti.types.ndarray(),
                                omega: ti.types.ndarray(), radius: ti.types.ndarray(), mass: ti.types.ndarray(),
                                species: ti.types.ndarray(), overlap_out: ti.types.ndarray(),
                                force_out: ti.types.ndarray()):
        for k in range(pairs.shape[0]):
            i, j = pairs[k, 0], pairs[k, 1]
            x_i = ti.Vector([x[i, 0], x[i, 1], x[i, 2]])
            x_j = ti.Vector([x[j, 0], x[j, 1], x[j, 2]])
            relative_velocity = ti.Vector([v[i, 0] - v[j, 0], v[i, 1] - v[j, 1], v[i, 2] - v[j, 2]])
            omega_i = ti.Vector([omega[i, 0], omega[i, 1], omega[i, 2]])
            omega_j = ti.Vector([omega[j, 0], omega[j, 1], omega[j, 2]])
            touching, overlap, n = geometry.sphere_overlap(x_i - x_j, radius[i] + radius[j])
            normal_force = 0.0
            if touching:
                pair = self.contact.sphere_pair(species[i], species[j], radius[i], radius[j], mass[i], mass[j])
                force, f_t, arm_i, arm_j, spring = self.contact.force(
                    overlap, n, relative_velocity, omega_i, omega_j, pair, ti.Vector([0.0, 0.0, 0.0]), 0.0)
                normal_force = force.dot(n)
            else:
                overlap = 0.0
            overlap_out[k] = overlap
            force_out[k] = normal_force

    def evaluate(self, snapshot: dict, pairs) -> dict:
        """``overlap`` (m) and ``normal_force`` (N) of each pair (M, 2) of 0-based
        snapshot rows; a pair that does not touch gets 0 for both."""
        real = host_real()
        pairs = np.ascontiguousarray(pairs, dtype=np.int32).reshape(-1, 2)
        overlap = np.zeros(len(pairs), dtype=real)
        force = np.zeros(len(pairs), dtype=real)
        if len(pairs):
            arrays = [np.ascontiguousarray(snapshot[k], dtype=real) for k in ("x", "v", "omega", "radius", "mass")]
            self._evaluate_normal_forces(pairs, *arrays, np.ascontiguousarray(snapshot["species"], dtype=np.int32),
                                         overlap, force)
        return {"overlap": overlap.astype(np.float64), "normal_force": force.astype(np.float64)}
