"""The DEM step on Taichi: one ordered list of phases (``Engine.step_phases``), run by
the fused or the parallel launcher (step.py).

The step, in order:
    grow_species -> half_kick -> drift -> grow -> record_skin_use -> check_runaway ->
    reset_loads -> wall_forces -> rebuild_if_due -> pair_forces ->
    collect_partner_loads -> half_kick
and the loads of a given state (``compute_loads``): two such steps with dt = 0
(nothing moves, springs are not advanced), the first with a build asked for.

``fused`` runs many steps in one kernel launch, on one thread or on a team of
workers, one thread each (``execution.workers``; step.py): at a few thousand spheres
a launch costs more than the physics.  ``parallel`` launches one parallel
kernel per run of phases each step, which pays at large N on many threads and on a
GPU.  ``auto`` picks fused on up to two CPU threads and by sphere count
(``execution.parallel_above``) on more (choose_mode).
"""

import os

import numpy as np
import taichi as ti

from . import integrator
from .config import Case, neighbour_capacity
from .contact import geometry, history
from .contact.model import ContactModel
from .fields import FieldAllocator
from .grid import NeighbourGrid
from .partner_loads import PartnerLoads
from .runaway import RunawayCheck
from .runtime import cpu_threads
from .sizing import sphere_slots
from .state import ParticleState
from .step import EACH, LOCAL, ONCE, Group, Launcher, Phase
from .swelling import SwellingLaw
from .walls import Walls


FUSED_UP_TO_THREADS = 2  # auto stays fused on this many CPU threads or fewer, at any size


def choose_mode(case: Case, count: int, arch: str = "cpu", threads: int | None = None) -> str:
    """fused or parallel.  auto: parallel on a GPU (one thread there is hopeless); on
    up to two CPU threads always fused (on a team of workers, team_size): measured on
    2 cores (BENCHMARKS.md, "What Taichi's CPU backend allows"), the parallel pair loop
    pays for its f64 atomics and the fused step won or tied at every size; on more threads by sphere count
    (execution.parallel_above; not measured, no such machine)."""
    mode = case.execution.mode
    if mode == "auto":
        if arch != "cpu":
            return "parallel"
        if (threads or os.cpu_count() or 1) <= FUSED_UP_TO_THREADS:
            return "fused"
        return "parallel" if count > case.execution.parallel_above else "fused"
    return mode


def team_size(case: Case, mode: str, arch: str = "cpu", threads: int = 1, wanted: int = 0) -> int:
    """Workers of the fused step: ``wanted`` (a resumed run's, from its checkpoint)
    or execution.workers, where 0 (auto) means every thread of the pool on a core
    that no other program keeps busy (arguments.idle_cores: a team's barriers spin,
    and a worker that shares its core stalls the team); never more than the pool's
    threads (a barrier would wait for a worker that has no thread) nor the cores
    this process may use; 1 off the fused CPU step."""
    if mode != "fused" or arch != "cpu" or threads <= 1:
        return 1
    from . import arguments

    wanted = wanted or case.execution.workers or arguments.idle_cores()
    return max(1, min(wanted, threads, arguments.usable_cores()))


def sorting_on(case: Case, count: int) -> bool:
    """Spatial sorting: auto turns it on from execution.sort_above spheres, where the
    bed no longer fits in cache (BENCHMARKS.md)."""
    mode = case.execution.spatial_sort
    return mode == "on" or (mode == "auto" and count >= case.execution.sort_above)


def capacity_for(case: Case) -> int:
    return case.contact.neighbour_capacity or neighbour_capacity(case)


def grid_settings(case: Case, capacity: int | None = None) -> tuple:
    """What the neighbour grid takes of a case: the lists' capacity, the skin
    fraction, the box, the species' dry radii and the layout asked for."""
    return (capacity or capacity_for(case), case.contact.skin_fraction, case.box.lower, case.box.upper,
            [sp.radius for sp in case.species], case.contact.grid)


@ti.data_oriented
class Engine:
    """Owns the device state and the step for one case at a time (take_case gives it
    another case of its shape)."""

    def __init__(self, case: Case, count: int, capacity: int | None = None, arch: str = "cpu", workers: int = 0):
        self.arch = arch
        self.shape = self.shape_for(case, count, capacity, arch, workers)
        _, self.mode, self.workers = self.shape[:3]
        self.fields = FieldAllocator()
        self.state = ParticleState(count, self.fields, slots=sphere_slots(count))
        self.partner_loads = PartnerLoads(self.state, self.workers, self.fields)
        self.contact = ContactModel(case, self.fields)
        self.walls = Walls(case.box, self.contact, self.state, self.fields, listed=case.contact.skip_far_walls)
        self.grid = NeighbourGrid(self.state, self.fields, *grid_settings(case, capacity),
                                  movers=(self.state, self.walls))
        self.grid_layout = self.grid.layout
        self.swelling = SwellingLaw(case, self.fields)
        self.runaway = RunawayCheck(self.walls, self.state, self.fields)
        self.gravity = self.fields.vector(3, float)  # a field, not a constant: cases share the kernels
        # What the pair loop reads once of sphere i for all its listed pairs.
        self.Sphere = ti.types.struct(x=ti.types.vector(3, float), radius=float, species=ti.i32)
        launcher = lambda phases, **kw: Launcher(self.state, phases, self.halted, self.fields,
                                                 workers=self.workers, cost=self.slot_cost, **kw)
        # The one kernel that steps, and that compute_loads launches too: the pair law and
        # the lists' build, most of a shape's compilation, are compiled once.
        self.stepper = launcher(self.step_phases())
        self.fields.finalize()
        self._start(case, count, capacity)

    def _start(self, case: Case, count: int, capacity: int | None) -> None:
        """Write the case's numbers into the fields: the engine as built for it."""
        self.case = case
        self.capacity = capacity or capacity_for(case)
        self.sorting = sorting_on(case, count) and not self.grid.renumbers  # dense grids sort at every build
        self.steps_since_sort = case.execution.sort_interval  # sort before the first step
        self.gravity[None] = list(case.gravity)
        for part in (self.state, self.contact, self.walls, self.grid, self.swelling, self.runaway):
            part.initialise()

    @staticmethod
    def shape_for(case: Case, count: int, capacity: int | None = None, arch: str = "cpu", workers: int = 0) -> tuple:
        """Everything the engine's kernels hold of a case as compile-time: the mode and
        team, the allocated sizes, the contact options, the walls, the species and
        swelling.  Cases of one shape run on one engine (take_case); the rest of a
        case (its numbers) lives in fields.  The mode and team follow the threads of
        the pool this process runs (a thread count asked for after Taichi started
        would not change it)."""
        threads = cpu_threads()
        mode = choose_mode(case, count, arch, threads)
        return (arch, mode, team_size(case, mode, arch, threads, wanted=workers), sphere_slots(count),
                ContactModel.shape_for(case), Walls.shape_for(case.box, listed=case.contact.skip_far_walls),
                NeighbourGrid.shape_for(count, *grid_settings(case, capacity)),
                SwellingLaw.shape_for(case))

    def fits(self, case: Case, count: int, capacity: int | None = None, workers: int = 0) -> bool:
        """Whether ``case`` is of this engine's shape (take_case would take it)."""
        return self.shape_for(case, count, capacity, self.arch, workers) == self.shape

    def take_case(self, case: Case, count: int, capacity: int | None = None, workers: int = 0) -> bool:
        """Become the engine of another case of this engine's shape (shape_for), as an
        engine built for it would be: every field zero, then the case's numbers;
        its compiled kernels serve unchanged (a new engine compiles or loads them
        again, some seconds a run).  False, and nothing changed, for another shape."""
        if self.fields.tree is None:
            raise RuntimeError("this engine was closed: it cannot take another case")
        if not self.fits(case, count, capacity, workers):
            return False
        self.fields.zero()
        self.contact.configure(case)
        self.walls.configure(case.box)
        self.state.configure(count)
        self.grid.configure(count, *grid_settings(case, capacity))
        self.swelling.configure(case)
        self._start(case, count, capacity)
        return True

    def close(self) -> None:
        """Free the engine's fields (its SNode tree); the engine is unusable after."""
        self.fields.destroy()

    # ------------------------------------------------------------ the step, in order
    def rebuild(self) -> tuple:
        """The neighbour lists' build, then the walls' lists against it."""
        return self.grid.build_phases(listers=(("list_near_walls", self.walls.list_near_walls),))

    def step_phases(self) -> tuple:
        """One step (step.py).  grow_species touches no sphere, so the fused launcher
        may run the previous step's closing kick after it."""
        return (Phase("grow_species", ONCE, self.grow_species),
                Phase("half_kick", LOCAL, self.half_kick),
                Phase("drift", LOCAL, self.drift),
                Phase("grow", LOCAL, self.grow),
                Phase("record_skin_use", LOCAL, self.grid.record_skin_use),
                Phase("check_runaway", LOCAL, self.runaway.check_sphere),
                Phase("reset_loads", LOCAL, self.reset_loads),
                Phase("wall_forces", LOCAL, self.wall_forces),
                Group("rebuild_if_due", self.rebuild(), self.grid.rebuild_due),
                Phase("pair_forces", EACH, self.pair_forces),
                Phase("collect_partner_loads", LOCAL, self.collect_partner_loads),
                Phase("half_kick", LOCAL, self.half_kick))

    # ------------------------------------------------------------ phases
    @ti.func
    def halted(self) -> ti.i32:
        """A launch stops at once when a list overflowed or a sphere ran away."""
        return self.grid.overflowed() or self.runaway.found()

    @ti.func
    def slot_cost(self, i):
        """What a slot costs a team's worker, in listed pairs: its own (the pair loop)
        plus one for its per-sphere phases (about a pair's cost)."""
        return 1.0 + self.grid.neighbour_count[i]

    @ti.func
    def grow_species(self, clock):
        """Each species' growth at this step's soaking time."""
        if ti.static(self.swelling.active):
            if clock.swelling != 0:
                self.swelling.update(clock.t)

    @ti.func
    def half_kick(self, i, clock):
        integrator.half_kick(self.state, i, clock.dt)

    @ti.func
    def drift(self, i, clock):
        integrator.drift(self.state, i, clock.dt)

    @ti.func
    def grow(self, i, clock):
        """Radius, mass and inertia of sphere i from its species' growth."""
        if ti.static(self.swelling.active):
            if clock.swelling != 0:
                self.swelling.grow(self.state, i)

    @ti.func
    def reset_loads(self, i, clock):
        """Force = weight; torque = 0."""
        self.state.force[i] = self.state.mass[i] * self.gravity[None]
        self.state.torque[i] = ti.Vector([0.0, 0.0, 0.0])

    @ti.func
    def wall_forces(self, i, clock):
        self.walls.add_wall_forces(i, clock.dt)

    @ti.func
    def pair_forces(self, i, clock):
        """Hertz-Mindlin force, torque and spring of each listed pair (i, j > i)."""
        sphere = self.Sphere(x=self.state.x[i], radius=self.state.radius[i], species=self.state.species[i])
        self.grid.update_listed_pairs(i, self.pair_contact, sphere, clock)

    @ti.func
    def pair_contact(self, sphere, i, j, spring, clock):
        """The contact of listed pair (i, j): adds its loads to both spheres and
        returns the pair's advanced spring (zero once they are apart)."""
        new_spring = history.separated_spring()
        rj = self.state.radius[j]
        touching, overlap, n = geometry.sphere_overlap(sphere.x - self.state.x[j], sphere.radius + rj)
        if touching:
            pair = self.contact.sphere_pair(sphere.species, self.state.species[j], sphere.radius, rj,
                                            self.state.mass[i], self.state.mass[j])
            force, f_t, arm_i, arm_j, advanced = self.contact.force(
                overlap, n, self.state.v[i] - self.state.v[j], self.state.omega[i], self.state.omega[j], pair,
                spring, clock.dt)
            new_spring = advanced
            torque_dir = -n.cross(f_t)
            self.add_load(i, force, arm_i * torque_dir, clock)
            self.add_load(j, -force, arm_j * torque_dir, clock)
        return new_spring

    @ti.func
    def add_load(self, k, force, torque, clock):
        """A contact's force and torque on slot k.  On a team: plain stores where slot
        k is this worker's (a listed partner j > i is, below the worker's last slot),
        else held for k's owner (partner_loads).  Off a team: +=, which is atomic on a
        parallel launch (another thread's pair may share k) and a plain add in the
        fused one."""
        if clock.team > 1:
            if k < clock.hi:
                self.state.force[k] = self.state.force[k] + force
                self.state.torque[k] = self.state.torque[k] + torque
            else:
                self.partner_loads.add(clock.worker, k, force, torque)
        else:
            self.state.force[k] += force
            self.state.torque[k] += torque

    @ti.func
    def collect_partner_loads(self, i, clock):
        if clock.team > 1:
            self.partner_loads.collect(i)

    # ------------------------------------------------------------ host API
    def compute_loads(self) -> None:
        """Rebuild the lists and evaluate forces for the current positions (needed
        before the first step, and after state is loaded or spheres are added): two
        steps of length zero, swelling off, the first with a build asked for.  Their
        kicks and drift move nothing (dt = 0) and their springs advance by nothing.
        The first step builds the lists, after it took the walls' loads from the walls'
        lists of the last build, so the second, whose build is not due (the lists are
        fresh), takes every load anew: the walls' and the pairs', summed in the order a
        step sums them.  The step count is kept."""
        self.grid.request_rebuild()
        steps_done = int(self.stepper.steps_done[None])
        try:
            self.launch(self.stepper, 2, 0.0, 0.0, False)
        finally:
            self.stepper.count_from(steps_done)

    def advance(self, steps: int, soak_start: float, dt: float, swelling_on: bool,
                steps_done_before: int = 0) -> None:
        """Advance ``steps`` steps.  Soaking time of step s (1-based) is
        soak_start + (steps_done_before + s) dt."""
        if steps <= 0:
            return
        chunk = self.launch_length()
        done = 0
        while done < steps:
            n = min(chunk, steps - done)
            self._sort_if_due()
            self.stepper.count_from(steps_done_before + done)
            self.launch(self.stepper, n, soak_start, dt, swelling_on)
            done += n
            self.steps_since_sort += n

    def launch_length(self) -> int:
        """Steps per launch: execution.steps_per_launch (long enough that a fused
        launch's cost vanishes, short enough that Ctrl-C and progress stay live), and
        no more than the sorting interval when the host sorts."""
        chunk = self.case.execution.steps_per_launch
        if self.sorting:
            chunk = min(chunk, self.case.execution.sort_interval)
        return chunk

    def launch(self, launcher, steps, soak_start, dt, swelling_on) -> None:
        """``steps`` steps of a launcher's list in this engine's mode; raises when a
        neighbour list overflowed."""
        if self.mode == "fused":
            launcher.run_fused(steps, soak_start, dt, swelling_on)
        else:
            launcher.parallel(steps, soak_start, dt, swelling_on)
        self.grid.raise_on_overflow()
        if self.runaway.found_any():
            t = soak_start + (int(launcher.steps_done[None]) + 1) * dt
            if dt == 0:  # compute_loads
                when = "the loads of the bed as placed, before its first step"
            else:
                when = f"soaking time {t:.6g} s" if swelling_on else "a settling step"
            self.runaway.raise_if_found(self.case, when, dt, self.case.rayleigh_time(t if swelling_on else 0.0))

    # ------------------------------------------------------------ spatial sorting
    def _sort_if_due(self) -> None:
        if self.sorting and self.steps_since_sort >= self.case.execution.sort_interval:
            self.spatial_sort()

    def spatial_sort(self) -> None:
        """Renumber the active spheres in cell order (z, then y, then x), so that a
        sphere's neighbours sit near it in memory (grid.permute).  Ids stay: snapshots
        are in id order.  Only the order of floating-point sums changes."""
        self.steps_since_sort = 0
        n = self.state.active_count
        x = self.state.x.to_numpy()[:n]
        cell = np.floor((x - x.min(axis=0)) / max(float(self.grid.cell_size[None]), 1e-300))
        cell = np.nan_to_num(cell, nan=0.0, posinf=0.0, neginf=0.0).clip(0, 2 ** 20).astype(np.int64)
        extent = cell.max(axis=0) + 1
        order = np.argsort((cell[:, 2] * extent[1] + cell[:, 1]) * extent[0] + cell[:, 0], kind="stable")
        if not np.array_equal(order, np.arange(n)):
            self.renumber(order)

    def renumber(self, order: np.ndarray) -> None:
        """Move the sphere in slot order[k] to slot k, for the active slots."""
        self.grid.permute(order)

    # ------------------------------------------------------------ state
    def load(self, x, v, omega, radius, dry_radius, dry_mass, mass, species, active=None) -> None:
        self.state.load(x, v, omega, radius, dry_radius, dry_mass, mass, species)
        self._forget_contacts()
        self.state.active[None] = self.state.count if active is None else int(active)

    def forget_spheres(self) -> None:
        """No active spheres, no lists, no springs: a bed is about to be made anew."""
        self.state.active[None] = 0
        self._forget_contacts()

    def spheres_moved(self) -> None:
        """Spheres were placed from outside the step: build the lists before the next."""
        self.grid.request_rebuild()

    def _forget_contacts(self) -> None:
        self.grid.invalidate()
        self.walls.forget()
        self.partner_loads.clear()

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

    def contacts(self, snapshot: dict | None = None) -> np.ndarray:
        """(M, 2) 0-based ids (rows of a snapshot) of the pairs that overlap now, from
        ``snapshot``'s positions and radii when given, else the device's."""
        pairs, _ = self.pairs()
        if len(pairs) == 0:
            return pairs
        from .guard import pair_overlaps

        snapshot = snapshot if snapshot is not None else self.state.snapshot()
        return pairs[pair_overlaps(snapshot, pairs) > 0]
