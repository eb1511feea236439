"""The DEM step on Taichi, launched two ways from the same physics functions.

One step, in order:
  1. per sphere: half kick with the old forces, drift, grow (swelling), note the skin
     used, reset its force to gravity and add its wall contacts;
  2. rebuild the neighbour lists if the skin is used up (or before the first step);
  3. per listed pair: Hertz-Mindlin force, torque and tangential spring;
  4. per sphere: half kick with the new forces.

``fused`` runs many steps in one kernel launch on one thread: at a few thousand
spheres a launch costs more than the physics (MEASUREMENTS.md: 395 us against 38 us
per step).  ``parallel`` launches one parallel kernel per phase each step, which pays
at large N.  ``auto`` picks by sphere count (``execution.parallel_above``).
"""

import numpy as np
import taichi as ti

from . import integrator
from .config import Case
from .contact import geometry, history
from .contact.model import ContactModel
from .errors import CapacityError
from .fields import FieldAllocator
from .grid import NeighbourGrid, choose_layout, estimate_capacity
from .state import ParticleState
from .swelling import SwellingLaw
from .walls import Walls


def choose_mode(case: Case, count: int, arch: str = "cpu", threads: int | None = None) -> str:
    """fused or parallel.  auto: parallel on a GPU (one thread there is hopeless); on
    one CPU thread always fused (BENCHMARKS.md, 100k spheres: 723 ns per particle-step
    fused against 1214 parallel); on more threads by sphere count
    (execution.parallel_above; at 100k on 2 threads parallel took 652 ns)."""
    mode = case.execution.mode
    if mode == "auto":
        if arch != "cpu":
            return "parallel"
        if threads == 1:
            return "fused"
        return "parallel" if count > case.execution.parallel_above else "fused"
    return mode


def capacity_for(case: Case) -> int:
    if case.contact.neighbour_capacity:
        return case.contact.neighbour_capacity
    radii_over_time = [tuple(s.radius_at(t) for s in case.species) for t in (0.0, case.time.soak)]
    return estimate_capacity(radii_over_time, case.contact.skin_fraction)


@ti.data_oriented
class Engine:
    """Owns the device state and the step kernels for one case."""

    def __init__(self, case: Case, count: int, capacity: int | None = None, arch: str = "cpu",
                 threads: int | None = None):
        self.case = case
        self.mode = choose_mode(case, count, arch, threads)
        self.capacity = capacity or capacity_for(case)
        self.fields = FieldAllocator()
        self.state = ParticleState(count, self.fields)
        self.contact = ContactModel(case, self.fields)
        smallest_cell = 2.0 * max(sp.radius for sp in case.species) + case.contact.skin_fraction * min(
            sp.radius for sp in case.species)
        self.grid_layout = choose_layout(case.contact.grid, count, case.box.lower, case.box.upper, smallest_cell)
        self.grid = NeighbourGrid(self.state, self.fields, self.capacity, case.contact.skin_fraction,
                                  case.box.lower, case.box.upper, self.grid_layout, smallest_cell)
        self.walls = Walls(case.box, self.contact, self.state, self.grid.wall_springs)
        self.swelling = SwellingLaw(case, self.fields)
        self.gravity = ti.Vector(list(case.gravity))
        self.steps_done = self.fields.field(ti.i32)
        self.fields.finalize()
        for part in (self.state, self.contact, self.grid, self.swelling):
            part.initialise()

    def close(self) -> None:
        """Free the engine's fields (its SNode tree); the engine is unusable after."""
        self.fields.destroy()

    # ------------------------------------------------------------ per-sphere phases
    @ti.func
    def begin_step(self, i, dt, swelling_on):
        """Phase 1 for sphere i: half kick, drift, grow (to the growth set by
        ``grow_species``), skin use, gravity and walls."""
        integrator.half_kick(self.state, i, dt)
        integrator.drift(self.state, i, dt)
        if ti.static(self.swelling.active):
            if swelling_on != 0:
                self.swelling.grow(self.state, i)
        self.grid.record_skin_use(i)
        self.reset_loads(i, dt)

    @ti.func
    def grow_species(self, soak_time, swelling_on):
        """Each species' growth at this step's soaking time (once per step)."""
        if ti.static(self.swelling.active):
            if swelling_on != 0:
                self.swelling.update(soak_time)

    @ti.func
    def reset_loads(self, i, dt):
        """Force = weight plus wall contacts; torque = wall contacts."""
        self.state.force[i] = self.state.mass[i] * self.gravity
        self.state.torque[i] = ti.Vector([0.0, 0.0, 0.0])
        self.walls.add_wall_forces(i, dt)

    @ti.func
    def accumulate_pair_forces(self, i, dt):
        """Phase 3 for the half list of sphere i: each listed pair (i, j > i)."""
        xi = self.state.x[i]
        ri = self.state.radius[i]
        si = self.state.species[i]
        for k in range(self.grid.neighbour_count[i]):
            j = self.grid.neighbours[i, k]
            offset = xi - self.state.x[j]
            rj = self.state.radius[j]
            reach = ri + rj
            distance_sqr = offset.norm_sqr()
            if distance_sqr < reach * reach and distance_sqr > 0:
                distance = ti.sqrt(distance_sqr)
                overlap = reach - distance
                n = offset * (1.0 / distance)
                sj = self.state.species[j]
                radius_eff = geometry.effective(ri, rj)
                mass_eff = geometry.effective(self.state.mass[i], self.state.mass[j])
                force, f_t, arm_i, arm_j, spring = self.contact.force(
                    overlap, n, self.state.v[i] - self.state.v[j], self.state.omega[i], self.state.omega[j],
                    ri, rj, radius_eff, mass_eff,
                    self.contact.pair_youngs[si, sj], self.contact.pair_shear[si, sj],
                    self.contact.pair_damping_normal[si, sj], self.contact.pair_damping_tangential[si, sj],
                    self.contact.pair_friction[si, sj],
                    self.grid.springs[i, k], dt)
                self.grid.springs[i, k] = spring
                torque_dir = -n.cross(f_t)
                self.state.force[i] += force
                self.state.torque[i] += arm_i * torque_dir
                self.state.force[j] -= force
                self.state.torque[j] += arm_j * torque_dir
            else:
                self.grid.springs[i, k] = history.separated_spring()

    # ------------------------------------------------------------ fused kernels
    @ti.kernel
    def advance_fused(self, steps: ti.i32, soak_start: ti.f64, dt: ti.f64, swelling_on: ti.i32):
        """Up to ``steps`` steps in one launch, on one thread.  Stops early (before
        touching state) if a neighbour list would overflow; counts steps done."""
        ti.loop_config(serialize=True)
        for s in range(steps):
            if self.grid.overflow_needed[None] == 0:
                t = soak_start + (self.steps_done[None] + 1) * dt
                n = self.state.active[None]
                self.grow_species(t, swelling_on)
                for i in range(n):
                    self.begin_step(i, dt, swelling_on)
                if self.grid.needs_rebuild():
                    self.grid.rebuild_serial()
                if self.grid.overflow_needed[None] == 0:
                    for i in range(n):
                        self.accumulate_pair_forces(i, dt)
                    for i in range(n):
                        integrator.half_kick(self.state, i, dt)
                    self.steps_done[None] += 1

    @ti.kernel
    def compute_loads_fused(self):
        """Forces and torques of the current state without advancing springs."""
        ti.loop_config(serialize=True)
        for _ in range(1):
            n = self.state.active[None]
            for i in range(n):
                self.reset_loads(i, 0.0)
            self.grid.rebuild_serial()
            if self.grid.overflow_needed[None] == 0:
                for i in range(n):
                    self.accumulate_pair_forces(i, 0.0)

    # ------------------------------------------------------------ parallel kernels
    @ti.kernel
    def begin_steps(self, soak_time: ti.f64, dt: ti.f64, swelling_on: ti.i32):
        self.grow_species(soak_time, swelling_on)
        for i in range(self.state.active[None]):
            self.begin_step(i, dt, swelling_on)

    @ti.kernel
    def reset_all_loads(self, dt: ti.f64):
        for i in range(self.state.active[None]):
            self.reset_loads(i, dt)

    @ti.kernel
    def accumulate_contact_forces(self, dt: ti.f64):
        for i in range(self.state.active[None]):
            self.accumulate_pair_forces(i, dt)

    @ti.kernel
    def finish_steps(self, dt: ti.f64):
        for i in range(self.state.active[None]):
            integrator.half_kick(self.state, i, dt)

    def _rebuild_if_needed(self, force: bool = False) -> None:
        if force or 2.0 * self.grid.skin_used[None] >= self.grid.skin[None]:
            self.grid.rebuild_parallel()
            self._raise_on_overflow()

    # ------------------------------------------------------------ host API
    def compute_loads(self) -> None:
        """Rebuild the lists and evaluate forces for the current positions (needed
        before the first step, and after state is loaded or spheres are added)."""
        if self.mode == "fused":
            self.compute_loads_fused()
            self._raise_on_overflow()
        else:
            self.reset_all_loads(0.0)
            self._rebuild_if_needed(force=True)
            self.accumulate_contact_forces(0.0)

    def advance(self, steps: int, soak_start: float, dt: float, swelling_on: bool,
                steps_done_before: int = 0) -> None:
        """Advance ``steps`` steps.  Soaking time of step s (1-based) is
        soak_start + (steps_done_before + s) dt."""
        if steps <= 0:
            return
        if self.mode == "fused":
            # Launches of at most execution.steps_per_launch steps: long enough that a
            # launch's cost vanishes, short enough that Ctrl-C and progress stay live.
            chunk = self.case.execution.steps_per_launch
            done = 0
            while done < steps:
                n = min(chunk, steps - done)
                self.steps_done[None] = steps_done_before + done
                self.advance_fused(n, soak_start, dt, int(swelling_on))
                self._raise_on_overflow()
                done += n
            return
        for s in range(1, steps + 1):
            self.begin_steps(soak_start + (steps_done_before + s) * dt, dt, int(swelling_on))
            self._rebuild_if_needed()
            self.accumulate_contact_forces(dt)
            self.finish_steps(dt)

    def _raise_on_overflow(self) -> None:
        needed = int(self.grid.overflow_needed[None])
        if needed:
            raise CapacityError(
                f"a sphere has {needed} neighbours within reach but the neighbour list holds "
                f"{self.capacity}; set contact.neighbour_capacity = {int(needed * 1.5) + 1} in the case "
                f"(or --set contact.neighbour_capacity={int(needed * 1.5) + 1})")

    def load(self, x, v, omega, radius, dry_radius, dry_mass, mass, species, active=None) -> None:
        self.state.load(x, v, omega, radius, dry_radius, dry_mass, mass, species)
        self.state.active[None] = self.state.count if active is None else int(active)
        self.grid.springs.fill(0.0)
        self.grid.wall_springs.fill(0.0)
        self.grid.neighbour_count.fill(0)
        self.grid.skin_used[None] = 1e300

    def contacts(self, snapshot: dict | None = None) -> np.ndarray:
        """(M, 2) pairs of spheres that overlap now (positions and radii from
        ``snapshot`` when given, else copied from the device)."""
        pairs, _ = self.grid.pairs()
        if len(pairs) == 0:
            return pairs
        x = snapshot["x"] if snapshot is not None else self.state.x.to_numpy()
        r = snapshot["radius"] if snapshot is not None else self.state.radius.to_numpy()
        d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
        return pairs[d < r[pairs[:, 0]] + r[pairs[:, 1]]]
