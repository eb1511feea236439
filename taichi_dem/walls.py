"""Sphere-wall contacts: the box's planar walls, through the same contact law.

A wall is a plane of the box (``x-`` is the plane x = lower.x, facing +x).  It has
infinite mass and radius: R* = r, m* = m, and the wall's material gives Y*, G*,
restitution and friction.  The overlap is d = r - (distance from centre to plane);
the normal points from the wall into the box.
"""

import taichi as ti

from .config import WALL_NAMES
from .contact import history


def wall_planes(box) -> list[tuple[int, int, int, float]]:
    """(slot, axis, inward sign, plane coordinate) of each wall the box has."""
    planes = []
    for name in box.walls:
        slot = WALL_NAMES.index(name)
        axis = "xyz".index(name[0])
        if name[1] == "-":
            planes.append((slot, axis, 1, float(box.lower[axis])))
        else:
            planes.append((slot, axis, -1, float(box.upper[axis])))
    return planes


@ti.data_oriented
class Walls:
    def __init__(self, planes, contact, state, springs, near=None):
        self.planes = planes  # wall_planes(box)
        self.contact = contact
        self.state = state
        self.springs = springs  # (N, 6) vector field: one tangential spring per wall slot
        # near: the grid's wall list (bit per wall slot, set at each build); None
        # checks every wall every step.
        self.near = near
        self.listed_only = near is not None

    @ti.func
    def add_wall_forces(self, i, dt):
        """Add the contact force and torque of every wall listed for sphere i (every
        wall when there is no list)."""
        listed = -1
        if ti.static(self.listed_only):
            listed = self.near[i]
        for p in ti.static(self.planes):
            slot, axis, sign, plane = ti.static(p)
            if (listed >> slot) & 1:
                x = self.state.x[i]
                r = self.state.radius[i]
                distance = sign * (x[axis] - plane)
                overlap = r - distance
                if overlap > 0:
                    n = ti.Vector([0.0, 0.0, 0.0])
                    n[axis] = 1.0 * sign
                    s = self.state.species[i]
                    m = self.state.mass[i]
                    zero = ti.Vector([0.0, 0.0, 0.0])
                    force, f_t, arm_i, arm_j, spring = self.contact.force(
                        overlap, n, self.state.v[i], self.state.omega[i], zero, r, r,
                        r, m, self.contact.wall_youngs[s], self.contact.wall_shear[s],
                        self.contact.wall_damping_normal[s], self.contact.wall_damping_tangential[s],
                        self.contact.wall_friction[s],
                        self.springs[i, slot], dt)
                    self.springs[i, slot] = spring
                    self.state.force[i] += force
                    self.state.torque[i] += -arm_i * n.cross(f_t)
                else:
                    self.springs[i, slot] = history.separated_spring()
