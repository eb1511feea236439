"""The guard's cheap checks, on the device at every step: a sphere whose position or
velocity is not finite, or whose centre has gone through a wall of the box, halts the
launch at once (the step list's ``check_runaway`` phase), and the host reports it with
the stability guard's advice (guard.py), instead of finding it at the next output.
The guard's full checks (overlaps, energy) still run at every output."""
import numpy as np
import taichi as ti

from .errors import StabilityError


@ti.data_oriented
class RunawayCheck:
    def __init__(self, walls, state, alloc):
        self.walls = walls
        self.state = state
        # 1 + the slot of the first runaway sphere found (0: none)
        self.runaway_slot = alloc.field(ti.i32)

    def initialise(self) -> None:
        self.runaway_slot[None] = 0

    @ti.func
    def check_sphere(self, i, clock):
        """Flag sphere i (after its drift) if its position is not finite or beyond
        1e30 m, or its centre is beyond a wall the box has."""
        x = self.state.x[i]
        bad = 0
        for d in ti.static(range(3)):
            if not (ti.abs(x[d]) <= 1e30):  # also true for NaN (a velocity's NaN reaches x the same step)
                bad = 1
        if self.walls.beyond(x):
            bad = 1
        if bad:
            ti.atomic_max(self.runaway_slot[None], i + 1)

    @ti.func
    def found(self) -> ti.i32:
        return self.runaway_slot[None] != 0

    def found_any(self) -> bool:
        return int(self.runaway_slot[None]) != 0

    def raise_if_found(self, case, when: str, dt: float, rayleigh_time: float) -> None:
        """StabilityError naming the sphere, what is wrong with it and the likely
        cause, when a step flagged one; ``when`` names the step in the message."""
        slot = int(self.runaway_slot[None]) - 1
        if slot < 0:
            return
        from .guard import StabilityGuard

        ident = int(self.state.ident[slot]) + 1
        x, v = self.state.x[slot].to_numpy(), self.state.v[slot].to_numpy()
        if np.isfinite(x).all() and np.isfinite(v).all() and np.abs(np.concatenate([x, v])).max() <= 1e30:
            what = f"left the box (its centre is at {np.round(x, 6).tolist()} m, beyond a wall)"
        else:
            what = "has a non-finite or runaway position or velocity"
        advice = StabilityGuard(case, self.state.snapshot()).advice(dt, rayleigh_time) if dt > 0 else \
            "it was placed so from outside (a bed loaded, spheres set or added); check those positions and velocities"
        raise StabilityError(f"at {when}: sphere id {ident} {what}, found on the device the step it happened; "
                             f"{advice}")
