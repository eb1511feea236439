"""Sphere-wall contacts: the box's planar walls, through the same contact law.

A wall is a plane of the box (``x-`` is the plane x = lower.x, facing +x): which walls
the box has, each one's axis and facing are compile-time, the planes' coordinates a
field (``plane``), so that boxes of other sizes share the kernels.  A wall has
infinite mass and radius: R* = r, m* = m, and the wall's material gives Y*, G*,
restitution and friction.  The overlap is d = r - (distance from centre to plane);
the normal points from the wall into the box.

The walls own their tangential springs (one per sphere and wall slot) and their
neighbour list: bit s of ``near[i]`` is set when wall slot s was within r + 2 skin of
sphere i at the last build of the pair lists.  Walls act before the rebuild test in a
step, so the margin is twice the pairs': a sphere moves at most skin / 2 before the
test fires, plus one step's travel.  Until the first build every wall is listed.
"""

import taichi as ti

from .config import WALL_NAMES
from .contact import geometry, history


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
    def __init__(self, box, contact, state, alloc, listed: bool = True):
        # (slot, axis, inward sign) of each wall the box has; listed: check only the
        # walls listed at the build (contact.skip_far_walls), otherwise every wall every step
        self.faces, self.listed_only = self.shape_for(box, listed)
        self.configure(box)
        self.plane = alloc.field(float, len(WALL_NAMES))
        self.contact = contact
        self.state = state
        self.springs = alloc.vector(3, float, (state.slots, len(WALL_NAMES)))
        self.near = alloc.field(ti.i32, state.slots)
        # What a sphere keeps in its slot from build to build (a renumbering moves it),
        # and what a build records per slot.
        self.carried_fields = [self.springs]
        self.build_records = [self.near]

    @staticmethod
    def shape_for(box, listed: bool = True) -> tuple:
        """What the kernels hold of a box's walls (engine.Engine.take_case): each
        wall's slot, axis and facing, and whether only listed walls are checked."""
        return tuple((slot, axis, sign) for slot, axis, sign, _ in wall_planes(box)), bool(listed)

    def configure(self, box) -> None:
        """The planes' coordinates, written by initialise."""
        self.plane_coordinates = {slot: coordinate for slot, _, _, coordinate in wall_planes(box)}

    def initialise(self) -> None:
        for slot, coordinate in self.plane_coordinates.items():
            self.plane[slot] = coordinate
        self.forget()

    def checkpoint_fields(self) -> dict:
        """Every field a checkpoint must restore (checkpoint.py), by name."""
        return {"springs": self.springs, "near": self.near}

    def forget(self) -> None:
        """No wall history, and every wall listed until the next build."""
        self.springs.fill(0.0)
        self.near.fill(-1)

    @ti.func
    def add_wall_forces(self, i, dt):
        """Add the contact force and torque of every wall listed for sphere i (every
        wall when there is no list)."""
        listed = -1
        if ti.static(self.listed_only):
            listed = self.near[i]
        for face in ti.static(self.faces):
            slot, axis, sign = ti.static(face)
            if (listed >> slot) & 1:
                r = self.state.radius[i]
                overlap, n = geometry.wall_overlap(self.state.x[i], r, axis, sign, self.plane[slot])
                if overlap > 0:
                    pair = self.contact.sphere_wall(self.state.species[i], r, self.state.mass[i])
                    force, f_t, arm_i, _arm_wall, spring = self.contact.force(
                        overlap, n, self.state.v[i], self.state.omega[i], ti.Vector([0.0, 0.0, 0.0]), pair,
                        self.springs[i, slot], dt)
                    self.springs[i, slot] = spring
                    # plain stores: slot i is this thread's (integrator.half_kick)
                    self.state.force[i] = self.state.force[i] + force
                    self.state.torque[i] = self.state.torque[i] - arm_i * n.cross(f_t)
                else:
                    self.springs[i, slot] = history.separated_spring()

    @ti.func
    def beyond(self, x) -> ti.i32:
        """1 if position x lies beyond a wall of the box (outside it)."""
        out = 0
        for face in ti.static(self.faces):
            slot, axis, sign = ti.static(face)
            if sign * (x[axis] - self.plane[slot]) < 0:
                out = 1
        return out

    @ti.func
    def list_near_walls(self, i, skin):
        """List the walls within r + 2 skin of sphere i; a far wall's spring is zero
        (it is not touched)."""
        near = 0
        reach = self.state.radius[i] + 2.0 * skin
        for face in ti.static(self.faces):
            slot, axis, sign = ti.static(face)
            if sign * (self.state.x[i][axis] - self.plane[slot]) < reach:
                near |= 1 << slot
            else:
                self.springs[i, slot] = ti.Vector([0.0, 0.0, 0.0])
        self.near[i] = near
