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
at large N on many threads.  ``auto`` picks fused on up to two CPU threads and by
sphere count (``execution.parallel_above``) on more.
"""

import os

import numpy as np
import taichi as ti

from . import integrator
from .config import Case
from .contact import geometry, history
from .contact.model import ContactModel
from .errors import CapacityError
from .fields import FieldAllocator
from .grid import NeighbourGrid, choose_layout, estimate_capacity
from .runtime import cpu_threads
from .state import ParticleState
from .swelling import SwellingLaw
from .walls import Walls, wall_planes


FUSED_UP_TO_THREADS = 2  # auto stays fused on this many CPU threads or fewer, at any size


def choose_mode(case: Case, count: int, arch: str = "cpu", threads: int | None = None) -> str:
    """fused or parallel.  auto: parallel on a GPU (one thread there is hopeless); on
    up to two CPU threads always fused: measured on 2 cores (BENCHMARKS.md, "What
    Taichi's CPU backend allows"), the parallel pair loop pays for its f64 atomics, so
    on two threads it costs 2.2-3.8x the one-thread loop at 2k spheres, and the fused
    step won or tied at every size (SR 2 mixture at 100k: 270-273 ns per particle-step
    fused against 312-335 parallel; 1M lattice: 162-163 against 151-175); on more
    threads by sphere count (execution.parallel_above; not measured here, no such
    machine)."""
    mode = case.execution.mode
    if mode == "auto":
        if arch != "cpu":
            return "parallel"
        if (threads or os.cpu_count() or 1) <= FUSED_UP_TO_THREADS:
            return "fused"
        return "parallel" if count > case.execution.parallel_above else "fused"
    return mode


def sorting_on(case: Case, count: int) -> bool:
    """Spatial sorting: auto turns it on from execution.sort_above spheres, where the
    bed no longer fits in cache (BENCHMARKS.md: a 100k lattice in random order costs
    1.44x its cell-ordered self per step)."""
    mode = case.execution.spatial_sort
    return mode == "on" or (mode == "auto" and count >= case.execution.sort_above)


def capacity_for(case: Case) -> int:
    if case.contact.neighbour_capacity:
        return case.contact.neighbour_capacity
    radii_over_time = [tuple(s.radius_at(t) for s in case.species) for t in (0.0, case.time.soak)]
    return estimate_capacity(radii_over_time, case.contact.skin_fraction)


@ti.data_oriented
class Engine:
    """Owns the device state and the step kernels for one case."""

    def __init__(self, case: Case, count: int, capacity: int | None = None, arch: str = "cpu"):
        self.case = case
        # by the threads of the pool this process runs (a thread count asked for after
        # Taichi started would not change it)
        self.mode = choose_mode(case, count, arch, cpu_threads())
        self.capacity = capacity or capacity_for(case)
        self.fields = FieldAllocator()
        self.state = ParticleState(count, self.fields)
        self.contact = ContactModel(case, self.fields)
        smallest_cell = 2.0 * max(sp.radius for sp in case.species) + case.contact.skin_fraction * min(
            sp.radius for sp in case.species)
        self.grid_layout = choose_layout(case.contact.grid, count, case.box.lower, case.box.upper, smallest_cell)
        planes = wall_planes(case.box)
        self.grid = NeighbourGrid(self.state, self.fields, self.capacity, case.contact.skin_fraction,
                                  case.box.lower, case.box.upper, self.grid_layout, smallest_cell, planes)
        self.walls = Walls(planes, self.contact, self.state, self.grid.wall_springs,
                           self.grid.wall_near if case.contact.skip_far_walls else None)
        self.swelling = SwellingLaw(case, self.fields)
        self.gravity = ti.Vector(list(case.gravity))
        self.steps_done = self.fields.field(ti.i32)
        self.sorting = sorting_on(case, count) and not self.grid.renumbers  # dense grids sort at every build
        self.steps_since_sort = case.execution.sort_interval  # sort before the first step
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
    def advance_fused(self, steps: ti.i32, soak_start: float, dt: float, swelling_on: ti.i32):
        """Up to ``steps`` steps in one launch, on one thread.  Stops early if a
        neighbour list would overflow; counts steps done.  A step's closing half kick
        runs in the next step's first pass over the spheres, just before that step's
        opening kick (the same two kicks in the same order, one pass fewer), and after
        the last step completed in the launch."""
        ti.loop_config(serialize=True)
        for _ in range(1):
            # An overflow ends the launch's steps, so every step after the first follows
            # a completed one, and the last closing kick is due unless a step overflowed.
            for s in range(steps):
                if self.grid.overflow_needed[None] == 0:
                    t = soak_start + (self.steps_done[None] + 1) * dt
                    n = self.state.active[None]
                    self.grow_species(t, swelling_on)
                    for i in range(n):
                        if s > 0:
                            integrator.half_kick(self.state, i, dt)
                        self.begin_step(i, dt, swelling_on)
                    if self.grid.needs_rebuild():
                        self.grid.rebuild_serial()
                    if self.grid.overflow_needed[None] == 0:
                        for i in range(n):
                            self.accumulate_pair_forces(i, dt)
                        self.steps_done[None] += 1
            if steps > 0 and self.grid.overflow_needed[None] == 0:
                for i in range(self.state.active[None]):
                    integrator.half_kick(self.state, i, dt)

    @ti.kernel
    def compute_loads_fused(self):
        """Forces and torques of the current state without advancing springs."""
        ti.loop_config(serialize=True)
        for _ in range(1):
            n = self.state.active[None]
            self.grid.rebuild_serial()  # first: the walls' forces read the lists' wall marks
            if self.grid.overflow_needed[None] == 0:
                for i in range(n):
                    self.reset_loads(i, 0.0)
                for i in range(n):
                    self.accumulate_pair_forces(i, 0.0)

    # ------------------------------------------------------------ parallel kernels
    @ti.kernel
    def begin_steps(self, soak_time: float, dt: float, swelling_on: ti.i32):
        self.grow_species(soak_time, swelling_on)
        for i in range(self.state.active[None]):
            self.begin_step(i, dt, swelling_on)

    @ti.kernel
    def reset_all_loads(self, dt: float):
        for i in range(self.state.active[None]):
            self.reset_loads(i, dt)

    @ti.kernel
    def accumulate_contact_forces(self, dt: float):
        for i in range(self.state.active[None]):
            self.accumulate_pair_forces(i, dt)

    @ti.kernel
    def finish_steps(self, dt: float):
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
            self._rebuild_if_needed(force=True)
            self.reset_all_loads(0.0)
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
            if self.sorting:
                chunk = min(chunk, self.case.execution.sort_interval)
            done = 0
            while done < steps:
                n = min(chunk, steps - done)
                self._sort_if_due()
                self.steps_done[None] = steps_done_before + done
                self.advance_fused(n, soak_start, dt, int(swelling_on))
                self._raise_on_overflow()
                done += n
                self.steps_since_sort += n
            return
        for s in range(1, steps + 1):
            self._sort_if_due()
            self.begin_steps(soak_start + (steps_done_before + s) * dt, dt, int(swelling_on))
            self._rebuild_if_needed()
            self.accumulate_contact_forces(dt)
            self.finish_steps(dt)
            self.steps_since_sort += 1

    # ------------------------------------------------------------ spatial sorting
    def _sort_if_due(self) -> None:
        if self.sorting and self.steps_since_sort >= self.case.execution.sort_interval:
            self.spatial_sort()

    def spatial_sort(self) -> None:
        """Renumber the active spheres in cell order (z, then y, then x), so that a
        sphere's neighbours sit near it in memory.  Every per-sphere field moves with
        its sphere; the neighbour lists are renumbered and each pair's spring goes with
        it (negated when the pair's order flips, since a spring is stored for the pair
        seen from its first sphere).  Ids stay: snapshots are in id order.  Only the
        order of floating-point sums changes."""
        self.steps_since_sort = 0
        state, grid = self.state, self.grid
        n = state.active_count
        x = state.x.to_numpy()[:n]
        cell = np.floor((x - x.min(axis=0)) / max(float(grid.cell_size[None]), 1e-300))
        cell = np.nan_to_num(cell, nan=0.0, posinf=0.0, neginf=0.0).clip(0, 2 ** 20).astype(np.int64)
        extent = cell.max(axis=0) + 1
        order = np.argsort((cell[:, 2] * extent[1] + cell[:, 1]) * extent[0] + cell[:, 0], kind="stable")
        if not np.array_equal(order, np.arange(n)):
            self.renumber(order)

    def renumber(self, order: np.ndarray) -> None:
        """Move the sphere in slot order[k] to slot k, for the active slots."""
        state, grid = self.state, self.grid
        n = state.active_count
        new_slot = np.empty(n, dtype=np.int64)
        new_slot[order] = np.arange(n)
        pairs, springs = grid.pairs()
        a, b = new_slot[pairs[:, 0]], new_slot[pairs[:, 1]]
        flipped = a > b
        springs[flipped] *= -1.0
        first, second = np.minimum(a, b), np.maximum(a, b)
        by_first = np.lexsort((second, first))
        first, second, springs = first[by_first], second[by_first], springs[by_first]
        counts = np.bincount(first, minlength=state.count)
        if counts.max(initial=0) > self.capacity:
            raise self._capacity_error(int(counts.max()))
        rank = np.arange(len(first)) - (np.cumsum(counts) - counts)[first]
        neighbours = np.zeros((state.count, self.capacity), dtype=np.int32)
        pair_springs = np.zeros((state.count, self.capacity, 3), dtype=springs.dtype)
        neighbours[first, rank] = second
        pair_springs[first, rank] = springs
        for f in grid.carried_fields + grid.build_records:
            values = f.to_numpy()
            values[:n] = values[:n][order]
            f.from_numpy(values)
        grid.neighbour_count.from_numpy(counts.astype(np.int32))
        grid.neighbours.from_numpy(neighbours)
        grid.springs.from_numpy(pair_springs)

    def _raise_on_overflow(self) -> None:
        needed = int(self.grid.overflow_needed[None])
        if needed:
            raise self._capacity_error(needed)

    def _capacity_error(self, needed: int) -> CapacityError:
        return CapacityError(
            f"a sphere has {needed} neighbours within reach but the neighbour list holds "
            f"{self.capacity}; set contact.neighbour_capacity = {int(needed * 1.5) + 1} in the case "
            f"(or --set contact.neighbour_capacity={int(needed * 1.5) + 1})")

    def load(self, x, v, omega, radius, dry_radius, dry_mass, mass, species, active=None) -> None:
        self.state.load(x, v, omega, radius, dry_radius, dry_mass, mass, species)
        self._forget_lists()
        self.state.active[None] = self.state.count if active is None else int(active)

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The listed pairs as (M, 2) 0-based ids (first < second) and each pair's
        spring (M, 3), stored as seen from the first sphere of the pair."""
        pairs, springs = self.grid.pairs()
        if len(pairs) == 0:
            return pairs, springs
        ids = self.state.ids()[pairs]
        flipped = ids[:, 0] > ids[:, 1]
        springs[flipped] *= -1.0
        return np.sort(ids, axis=1), springs

    def forget_spheres(self) -> None:
        """No active spheres, no lists, no springs: a bed is about to be made anew."""
        self.state.active[None] = 0
        self._forget_lists()

    def _forget_lists(self) -> None:
        """Empty neighbour lists, zero springs, and a build due before the next step."""
        self.grid.neighbour_count.fill(0)
        self.grid.springs.fill(0.0)
        self.grid.wall_springs.fill(0.0)
        self.grid.wall_near.fill(-1)  # every wall checked until the next build lists them
        self.grid.skin_used[None] = 1e300

    def contacts(self, snapshot: dict | None = None) -> np.ndarray:
        """(M, 2) 0-based ids (rows of a snapshot) of the pairs that overlap now, from
        ``snapshot``'s positions and radii when given, else the device's."""
        pairs, _ = self.pairs()
        if len(pairs) == 0:
            return pairs
        snapshot = snapshot if snapshot is not None else self.state.snapshot()
        x, r = snapshot["x"], snapshot["radius"]
        d = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1)
        return pairs[d < r[pairs[:, 0]] + r[pairs[:, 1]]]
