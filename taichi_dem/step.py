"""A step as an ordered list of phases, and the two launchers built from that list.

A phase is a kind, a ``ti.func`` and a guard (a ``ti.func`` returning 0 or 1, read on
the device just before the phase runs):
  ONCE      run(clock)      scalars, on one thread (the species' growth, a build's sizing)
  LOCAL     run(i, clock)   per active slot i, reading and writing slot i only, so
                            consecutive LOCAL phases share one pass over the spheres
  EACH      run(i, clock)   per active slot i, in parallel, in a pass of its own (it
                            reads or writes other slots: the pair loop, a renumbering)
  IN_ORDER  run(i, clock)   per active slot in ascending order, on one thread
A ``Group`` is a list of phases that runs only where its guard holds when the group
starts (the rebuild of the neighbour lists).  ``halted`` (a list overflowed, a sphere
ran away) skips the rest of a launch: every later phase outside a group and every
later step.
``clock`` is a ``Clock`` record: the step's soaking time t, the time step dt and
whether swelling is on.  Step s of a launch (s = 1, 2, ...) runs at soaking time
t = soak_start + (steps_done + s) dt, ``steps_done`` counted on the device.

Two launchers, built from the same list:
- ``fused``: every step of a launch inside one kernel.  A step's
  trailing LOCAL run (the closing half kick) is merged into the next step's first
  LOCAL pass, where it runs for each sphere just before that step's opening phases:
  the same work in the same order, one pass over the spheres fewer.  The ONCE phases
  that lead a step must therefore touch no sphere.  After the last step of the launch
  the closing run follows on its own.
  On one worker the whole launch runs on one thread.  On a team of W workers (one
  thread each, ``team``) worker w takes slots [bounds[w], bounds[w + 1]) of every
  LOCAL and EACH pass, worker 0 alone runs the ONCE and IN_ORDER phases, and all wait
  at a barrier after each of them and after every decision they must take alike (a
  group's guard, a halt), so that a pass reads only what the passes before it wrote.
  The bounds give each worker an equal share of ``cost`` (a ti.func of the slot: its
  pairs, say), set by worker 0 when a launch starts and after each group that ran (a
  rebuild changes the lists and the slots).
  The clock tells a phase its worker's slots (lo, hi) and the team's size, for what
  a phase writes outside its own slot (the pair loop's partner, engine.py).
- ``parallel``: one kernel per run of phases (its leading ONCE phases, then one
  parallel loop); a group's guard is read on the host once per step, so that a step
  without a rebuild launches no rebuild kernels.
"""

from typing import NamedTuple

import taichi as ti

ONCE, LOCAL, EACH, IN_ORDER = "once", "local", "each", "in_order"

# Taichi's CPU backend hands each thread at least 512 iterations of a parallel loop
# (BENCHMARKS.md, "What Taichi's CPU backend allows"): a loop of W blocks of 512 runs
# one block on each of W threads, so that worker w starts at iteration w * TEAM_BLOCK.
TEAM_BLOCK = 512


@ti.func
def always():
    return 1


class Phase(NamedTuple):  # a tuple, so that ti.static takes it
    name: str
    kind: str
    run: object
    when: object = always


class Group(NamedTuple):
    name: str
    phases: tuple
    when: object = always


def passes(phases) -> tuple:
    """A flat list of phases as serial entries: ("once", phase) or ("pass", phases),
    consecutive LOCAL phases in one pass."""
    out = []
    for phase in phases:
        if phase.kind == ONCE:
            out.append(("once", phase))
        elif phase.kind == LOCAL and out and out[-1][0] == "pass" and out[-1][1][-1].kind == LOCAL:
            out[-1] = ("pass", out[-1][1] + (phase,))
        else:
            out.append(("pass", (phase,)))
    return tuple(out)


def kernel_runs(phases) -> tuple:
    """A flat list of phases as parallel kernels: (leading ONCE phases, loop phases)
    with at most one loop each (a LOCAL run, or one EACH or IN_ORDER phase)."""
    out = []
    once = ()
    for kind, body in passes(phases):
        if kind == "once":
            once += (body,)
        else:
            out.append((once, body))
            once = ()
    if once:
        out.append((once, ()))
    return tuple(out)


def plan(items, entries_of) -> tuple:
    """A step list as a launcher's entries: each run of phases between groups as
    ``entries_of(phases)`` gives it, each group as ("group", group, its entries)."""
    out, flat = [], []
    for item in items:
        if isinstance(item, Group):
            out += entries_of(flat)
            flat = []
            out.append(("group", item, entries_of(item.phases)))
        else:
            flat.append(item)
    return tuple(out) + tuple(entries_of(flat))


@ti.data_oriented
class Launcher:
    """Runs ``steps`` (phases and groups, in order) over ``state``'s active slots.
    ``halted`` is a ti.func (1 once a group has halted the launch).  The launcher
    owns the step count its clock reads (``steps_done``, advanced per step when
    ``counts_steps``), placed by ``alloc`` (a FieldAllocator) when given."""

    def __init__(self, state, steps, halted, alloc=None, counts_steps: bool = True, workers: int = 1,
                 cost=None):
        self.state = state
        self.steps = tuple(steps)
        self.halted = halted
        counter = (lambda shape=(): alloc.field(ti.i32, shape)) if alloc is not None else \
            (lambda shape=(): ti.field(ti.i32, shape))
        self.steps_done = counter()
        self.counts_steps = counts_steps
        self.workers = int(workers)
        # The team's barrier: arrivals since the launch began (reset by the host); its
        # workers' first slots (bounds[W] = the active count) and what a slot costs.
        self.arrivals = counter() if self.workers > 1 else None
        self.bounds = counter(self.workers + 1) if self.workers > 1 else None
        self.cost = cost  # (a team's, ti.func of a slot)
        # lo, hi: the worker's slots; team: the workers of this launch (1 off a team).
        self.Clock = ti.types.struct(t=float, dt=float, swelling=ti.i32, lo=ti.i32, hi=ti.i32, worker=ti.i32,
                                     team=ti.i32)
        # The trailing LOCAL run, merged by the fused launcher into the next step.
        tail = []
        for item in reversed(self.steps):
            if isinstance(item, Phase) and item.kind == LOCAL:
                tail.insert(0, item)
            else:
                break
        # (only where a LOCAL pass before it can take it; else the tail runs in place)
        if not any(isinstance(item, Phase) and item.kind == LOCAL for item in self.steps[:len(self.steps) - len(tail)]):
            tail = []
        self.tail = tuple(tail)
        body = self.steps[:len(self.steps) - len(self.tail)]
        # Serial plan: ("once", phase), ("pass", phases), ("group", group, its entries).
        self.fused_plan = plan(body, passes)
        self.merge_at = next((k for k, e in enumerate(self.fused_plan)
                              if e[0] == "pass" and e[1][0].kind == LOCAL), -1)
        self.tail_plan = passes(self.tail)
        # Parallel plan: ("run", (once, loop)) or ("group", group, runs).
        self.units = plan(self.steps, lambda phases: tuple(("run", r) for r in kernel_runs(phases)))

    # ------------------------------------------------------------ shared
    def count_from(self, steps_done: int) -> None:
        """The next step is step steps_done + 1 of the soak."""
        self.steps_done[None] = steps_done

    @ti.func
    def clock(self, soak_start, dt, swelling):
        """The clock of the next step, for a launch on one worker (every slot its own)."""
        return self.Clock(t=soak_start + (self.steps_done[None] + 1) * dt, dt=dt, swelling=swelling,
                          lo=0, hi=self.state.active[None], worker=0, team=1)

    @ti.func
    def share_clock(self, t, dt, swelling, w):
        """The clock of worker w's share of a fused launch: its slots (bounds), every
        active slot on one worker."""
        lo, hi = 0, self.state.active[None]
        if ti.static(self.workers > 1):
            lo, hi = self.bounds[w], self.bounds[w + 1]
        return self.Clock(t=t, dt=dt, swelling=swelling, lo=lo, hi=hi, worker=w, team=self.workers)

    @ti.func
    def balance(self):
        """Worker 0: bounds that give each worker an equal share of the slots' cost."""
        n = self.state.active[None]
        total = 0.0
        for i in range(n):
            total += self.cost(i)
        w = 1
        share = 0.0
        self.bounds[0] = 0
        for i in range(n):
            share += self.cost(i)
            while w < self.workers and share >= total * w / self.workers:
                self.bounds[w] = i + 1
                w += 1
        while w <= self.workers:
            self.bounds[w] = n
            w += 1

    @ti.func
    def sync(self, passed):
        """The team's barrier: wait until every worker has arrived here; ``passed``
        counts the barriers this worker passed in this launch (returned plus one).
        Nothing on one worker.  Taichi's atomics are sequentially consistent, so what a
        worker wrote before it arrived is seen by every worker after the barrier."""
        if ti.static(self.workers > 1):
            ti.atomic_add(self.arrivals[None], 1)
            goal = (passed + 1) * self.workers
            while ti.atomic_or(self.arrivals[None], 0) < goal:
                pass
        return passed + 1

    # ------------------------------------------------------------ fused
    @ti.func
    def serial_pass(self, phases: ti.template(), merged: ti.template(), merge_due, clock):
        """One pass over the clock's slots: ``merged`` (when merge_due), then phases."""
        for i in range(clock.lo, clock.hi):
            if ti.static(len(merged) > 0):
                if merge_due:
                    for phase in ti.static(merged):
                        if phase.when():
                            phase.run(i, clock)
            for phase in ti.static(phases):
                if phase.when():
                    phase.run(i, clock)

    @ti.func
    def whole(self, clock):
        """The clock of a phase that worker 0 runs over every slot (ONCE, IN_ORDER)."""
        return self.Clock(t=clock.t, dt=clock.dt, swelling=clock.swelling, lo=0, hi=self.state.active[None],
                          worker=clock.worker, team=clock.team)

    @ti.func
    def run_once(self, phase: ti.template(), clock, passed):
        if clock.worker == 0:
            if phase.when():
                phase.run(self.whole(clock))
        return self.sync(passed)

    @ti.func
    def run_pass(self, phases: ti.template(), merged: ti.template(), merge_due, clock, passed):
        if ti.static(phases[0].kind == IN_ORDER):
            if clock.worker == 0:
                self.serial_pass(phases, merged, merge_due, self.whole(clock))
        else:
            self.serial_pass(phases, merged, merge_due, clock)
        return self.sync(passed)

    @ti.func
    def serial_entries(self, entries: ti.template(), clock, passed):
        for e in ti.static(entries):
            if ti.static(e[0] == "once"):
                passed = self.run_once(e[1], clock, passed)
            else:
                passed = self.run_pass(e[1], (), 0, clock, passed)
        return passed

    @ti.func
    def fused_step(self, clock, merge_due, passed):
        """One step of a fused launch (on one worker, or one worker's share of it);
        the previous step's tail runs in the first pass.  Returns ``passed``."""
        going = 1
        for k in ti.static(range(len(self.fused_plan))):
            e = ti.static(self.fused_plan[k])
            if going:
                if ti.static(e[0] == "group"):
                    due = e[1].when()
                    passed = self.sync(passed)  # every worker has read the guard
                    if due:
                        passed = self.serial_entries(e[2], clock, passed)
                        going = 1 - self.halted()  # no phase writes a halt before the next barrier
                        if ti.static(self.workers > 1):  # new lists: new bounds, and the clock over them
                            if clock.worker == 0:
                                self.balance()
                            passed = self.sync(passed)
                            clock = self.share_clock(clock.t, clock.dt, clock.swelling, clock.worker)
                elif ti.static(e[0] == "once"):
                    passed = self.run_once(e[1], clock, passed)
                elif ti.static(k == self.merge_at):
                    passed = self.run_pass(e[1], self.tail, merge_due, clock, passed)
                else:
                    passed = self.run_pass(e[1], (), 0, clock, passed)
        return passed

    @ti.kernel
    def fused(self, steps: ti.i32, soak_start: float, dt: float, swelling: ti.i32):
        """Up to ``steps`` steps in one launch, on one thread (module docstring)."""
        ti.static_assert(self.workers == 1, "a team launches with run_fused")
        ti.loop_config(serialize=True)
        for _ in range(1):
            self.fused_worker(0, steps, soak_start, dt, swelling)

    @ti.kernel
    def team(self, steps: ti.i32, soak_start: float, dt: float, swelling: ti.i32):
        """Up to ``steps`` steps in one launch, on a team of ``workers`` threads (module
        docstring); the host resets ``arrivals`` before (run_fused)."""
        for k in range(self.workers * TEAM_BLOCK):
            if k % TEAM_BLOCK == 0:
                self.fused_worker(k // TEAM_BLOCK, steps, soak_start, dt, swelling)

    def run_fused(self, steps: int, soak_start: float, dt: float, swelling: bool) -> None:
        """A fused launch: on one thread, or on the team."""
        if self.workers == 1:
            self.fused(steps, soak_start, dt, int(swelling))
        else:
            self.arrivals[None] = 0
            self.team(steps, soak_start, dt, int(swelling))

    @ti.func
    def fused_worker(self, w, steps, soak_start, dt, swelling):
        """Worker w's share of a fused launch: its slots of each pass (``bounds``)."""
        passed = 0
        if ti.static(self.workers > 1):
            if w == 0:
                self.balance()
            passed = self.sync(passed)
        for s in range(steps):
            stop = self.halted()
            passed = self.sync(passed)  # every worker has read the halt
            if stop:
                break
            clock = self.share_clock(soak_start + (self.steps_done[None] + 1) * dt, dt, swelling, w)
            passed = self.fused_step(clock, s > 0, passed)
            if ti.static(self.counts_steps):
                if w == 0 and not self.halted():
                    self.steps_done[None] += 1
        if ti.static(len(self.tail) > 0):
            stop = self.halted()
            passed = self.sync(passed)  # the step count is the last step's
            if steps > 0 and not stop:
                # the last step's closing run; its clock is the step's own
                clock = self.share_clock(soak_start + self.steps_done[None] * dt, dt, swelling, w)
                passed = self.serial_entries(self.tail_plan, clock, passed)

    # ------------------------------------------------------------ parallel
    def kernel_run(self, unit: int, part: int) -> tuple:
        entry = self.units[unit]
        return entry[1] if entry[0] == "run" else entry[2][part][1]

    @ti.kernel
    def parallel_run(self, unit: ti.template(), part: ti.template(), tick: ti.template(), soak_start: float,
                     dt: float, swelling: ti.i32):
        """One run of phases: its ONCE phases, then its loop (parallel; on one thread in
        slot order for IN_ORDER); ``tick`` advances the step count after it."""
        run = ti.static(self.kernel_run(unit, part))
        unit_guarded = ti.static(self.units[unit][0] == "run")  # a group's phases see its halt through
        if ti.static(len(run[0]) > 0):
            ti.loop_config(serialize=True)  # ONCE phases may hold loops of their own
            for _ in range(1):
                if not (unit_guarded and self.halted()):
                    for phase in ti.static(run[0]):
                        if phase.when():
                            phase.run(self.clock(soak_start, dt, swelling))
        if ti.static(len(run[1]) > 0):
            count = self.state.active[None]
            if ti.static(unit_guarded):
                if self.halted():
                    count = 0
            if ti.static(run[1][0].kind == IN_ORDER):
                ti.loop_config(serialize=True)
            for i in range(count):
                clock = self.clock(soak_start, dt, swelling)
                for phase in ti.static(run[1]):
                    if phase.when():
                        phase.run(i, clock)
        if ti.static(tick):
            if not self.halted():
                self.steps_done[None] += 1

    @ti.kernel
    def group_due(self, unit: ti.template()) -> ti.i32:
        return ti.static(self.units[unit][1]).when() and not self.halted()

    @ti.kernel
    def is_halted(self) -> ti.i32:
        return self.halted()

    def parallel(self, steps: int, soak_start: float, dt: float, swelling: bool) -> None:
        """Up to ``steps`` steps, one kernel per run of phases; stops when halted."""
        last = len(self.units) - 1
        tick = self.counts_steps
        if tick and self.units[last][0] != "run":
            raise ValueError("a step that counts must end with a run of phases, not a group")
        for _ in range(steps):
            for u, entry in enumerate(self.units):
                if entry[0] == "run":
                    self.parallel_run(u, 0, tick and u == last, soak_start, dt, int(swelling))
                elif self.group_due(u):
                    for part in range(len(entry[2])):
                        self.parallel_run(u, part, False, soak_start, dt, int(swelling))
                    if self.is_halted():
                        return
