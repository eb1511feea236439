"""Loads a team's worker adds to spheres in another worker's slots (step.py, "team").

On a team each worker owns a range of slots, and the pair loop of worker w visits
the pairs (i, j > i) of its own spheres i: j may lie beyond its range.  Worker w keeps
such a partner's share of the contact in row w here, with plain stores (no atomics:
no other worker writes row w); after the pass's barrier, the partner's owner adds
every row into the sphere's force and torque and clears them (``collect``).  On one
worker nothing is held and both functions vanish.
"""
import taichi as ti


@ti.data_oriented
class PartnerLoads:
    def __init__(self, state, workers: int, alloc):
        self.state = state
        self.workers = int(workers)
        if self.workers > 1:
            self.force = ti.Vector.field(3, float)
            self.torque = ti.Vector.field(3, float)
            alloc.place((self.workers, state.slots), self.force, self.torque)

    def clear(self) -> None:
        if self.workers > 1:
            self.force.fill(0.0)
            self.torque.fill(0.0)

    @ti.func
    def add(self, w, j, force, torque):
        """Worker w's share of a contact for sphere j, owned by another worker."""
        if ti.static(self.workers > 1):
            self.force[w, j] = self.force[w, j] + force
            self.torque[w, j] = self.torque[w, j] + torque

    @ti.func
    def collect(self, i):
        """Sphere i takes what the other workers held for it (called by i's owner)."""
        if ti.static(self.workers > 1):
            for w in ti.static(range(self.workers)):
                self.state.force[i] = self.state.force[i] + self.force[w, i]
                self.state.torque[i] = self.state.torque[i] + self.torque[w, i]
                self.force[w, i] = ti.Vector([0.0, 0.0, 0.0])
                self.torque[w, i] = ti.Vector([0.0, 0.0, 0.0])
