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
- ``fused``: every step of a launch inside one kernel, on one thread.  A step's
  trailing LOCAL run (the closing half kick) is merged into the next step's first
  LOCAL pass, where it runs for each sphere just before that step's opening phases:
  the same work in the same order, one pass over the spheres fewer.  The ONCE phases
  that lead a step must therefore touch no sphere.  After the last step of the launch
  the closing run follows on its own.
- ``parallel``: one kernel per run of phases (its leading ONCE phases, then one
  parallel loop); a group's guard is read on the host once per step, so that a step
  without a rebuild launches no rebuild kernels.
"""

from typing import NamedTuple

import taichi as ti

ONCE, LOCAL, EACH, IN_ORDER = "once", "local", "each", "in_order"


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

    def __init__(self, state, steps, halted, alloc=None, counts_steps: bool = True):
        self.state = state
        self.steps = tuple(steps)
        self.halted = halted
        self.steps_done = alloc.field(ti.i32) if alloc is not None else ti.field(ti.i32, ())
        self.counts_steps = counts_steps
        self.Clock = ti.types.struct(t=float, dt=float, swelling=ti.i32)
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
        return self.Clock(t=soak_start + (self.steps_done[None] + 1) * dt, dt=dt, swelling=swelling)

    # ------------------------------------------------------------ fused
    @ti.func
    def serial_pass(self, phases: ti.template(), merged: ti.template(), merge_due, clock):
        """One pass over the active spheres: ``merged`` (when merge_due), then phases."""
        for i in range(self.state.active[None]):
            if ti.static(len(merged) > 0):
                if merge_due:
                    for phase in ti.static(merged):
                        if phase.when():
                            phase.run(i, clock)
            for phase in ti.static(phases):
                if phase.when():
                    phase.run(i, clock)

    @ti.func
    def serial_entries(self, entries: ti.template(), clock):
        for e in ti.static(entries):
            if ti.static(e[0] == "once"):
                if e[1].when():
                    e[1].run(clock)
            else:
                self.serial_pass(e[1], (), 0, clock)

    @ti.func
    def fused_step(self, clock, merge_due):
        """One step on one thread; the previous step's tail runs in the first pass."""
        going = 1
        for k in ti.static(range(len(self.fused_plan))):
            e = ti.static(self.fused_plan[k])
            if going:
                if ti.static(e[0] == "group"):
                    if e[1].when():
                        self.serial_entries(e[2], clock)
                        going = 1 - self.halted()
                elif ti.static(e[0] == "once"):
                    if e[1].when():
                        e[1].run(clock)
                elif ti.static(k == self.merge_at):
                    self.serial_pass(e[1], self.tail, merge_due, clock)
                else:
                    self.serial_pass(e[1], (), 0, clock)

    @ti.kernel
    def fused(self, steps: ti.i32, soak_start: float, dt: float, swelling: ti.i32):
        """Up to ``steps`` steps in one launch, on one thread (module docstring)."""
        ti.loop_config(serialize=True)
        for _ in range(1):
            for s in range(steps):
                if not self.halted():
                    self.fused_step(self.clock(soak_start, dt, swelling), s > 0)
                    if ti.static(self.counts_steps):
                        if not self.halted():
                            self.steps_done[None] += 1
            if ti.static(len(self.tail) > 0):
                if steps > 0 and not self.halted():
                    # the last step's closing run; its clock is the step's own
                    clock = self.Clock(t=soak_start + self.steps_done[None] * dt, dt=dt, swelling=swelling)
                    self.serial_entries(self.tail_plan, clock)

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
