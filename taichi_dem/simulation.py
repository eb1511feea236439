"""The Simulation: the state (the engine and its device fields) and the operations
that observe it (writers and checks, each with a trigger: schedule.py).

Order of work in :meth:`Simulation.run`:
  1. prepare the bed if not done (packing.py: generate and settle; explicit
     particles: load);
  2. open the run folder (the resolved case, run.json, run.log) and make the case's
     operations: the stability check, the frame series, diagnostics, indices and the
     run status, in that order;
  3. at t = 0 and at each later time some operation's trigger fires: advance the steps
     to it (engine.py lists a step's phases), take one sample of the bed (snapshot,
     overlapping pairs, measures) and hand it to each operation that fires then, in
     order;
  4. close the operations and mark the run complete.
Between launches, at most every ``output.checkpoint_interval`` of wall time and when
SIGINT or SIGTERM arrives, the soak writes a checkpoint (checkpoint.py); a stopped
run is marked "interrupted" and ``run(..., resume=True)`` continues it bit for bit.
A failure (instability, overflow, a write the disk refuses) marks run.json failed with
its message where run.json can still be written; everything already written stays
whole (io/atomic.py), and a bed that outgrew its lists continues from its checkpoint
with a larger contact.neighbour_capacity.  Renders and plots are the run command's (commands/run.py),
drawn from the finished folder.
"""
from __future__ import annotations

import dataclasses
import logging
import signal
import threading
import time as wallclock
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .config import Case, load_case
from .errors import CapacityError, Interrupted, UserError, describe_os_error
from .runtime import cpu_threads, ensure_taichi

log = logging.getLogger("taichi_dem")


@dataclass
class SoakPosition:
    """Where a soak stands: the index of the next output time to sample and, inside
    the interval leading to it, its start time, its steps and the steps done."""
    output: int = 0
    interval_start: float = 0.0
    interval_steps: int = 0
    interval_done: int = 0


class Simulation:
    """A case on Taichi.  ``arch`` is "cpu" (default) or a GPU arch ("gpu", "cuda").
    ``engine``: an earlier simulation's engine, which this one takes over when the case
    is of its shape (engine.Engine.take_case: no kernel compiled or loaded again) and
    closes otherwise; the earlier simulation cannot step afterwards."""

    def __init__(self, case, arch: str = "cpu", debug: bool = False, threads: int | None = None, workers: int = 0,
                 engine=None):
        self.case: Case = case if isinstance(case, Case) else load_case(case)
        self.arch = ensure_taichi(arch, debug=debug, threads=threads, precision=self.case.execution.precision)
        from .engine import Engine  # Taichi modules load after ti.init

        count = self.case.particle_count()
        if engine is not None and not engine.take_case(self.case, count, workers=workers):
            engine.close()
            engine = None
        self.engine_taken = engine is not None
        self.engine = engine or Engine(self.case, count, arch=self.arch, workers=workers)
        self.dt = self.case.time_step()
        self.time = 0.0  # soaking time (s)
        self.step_count = 0  # soaking steps taken
        self.prepared = False
        self.stiffness = None  # (soak start, latest) frequency bounds when the step follows them
        self._stiffness_probe = None
        self.output_wall = 0.0  # wall time (s) spent sampling the bed and writing outputs in the soak
        self.preparation_time = 0.0  # simulated settling time (s)
        self.rng = np.random.default_rng(self.case.seed)
        self.operations: list = []
        self.position = SoakPosition()
        self._stop_signal = 0  # set by a SIGINT or SIGTERM during the soak
        if self.case.preparation.method == "explicit":
            self._load_explicit()  # nothing to prepare: the bed is given
            self.prepared = True

    def close(self) -> None:
        """Free the device fields; the simulation cannot step afterwards."""
        self.engine.close()

    # ------------------------------------------------------------ preparation
    def prepare(self, frame_writer=None, progress=None) -> None:
        """Make the bed: generation and settling (swelling off), or load explicit
        particles.  The soaking clock is 0 afterwards.  ``frame_writer`` (a writer)
        gets the bed after each generation and each settling; ``progress``
        (progress.RunProgress) the settling's progress."""
        from .packing import generate_group, settle

        case = self.case
        if case.preparation.method == "explicit":
            self._load_explicit()  # back to the given particles
        else:
            groups = ([list(range(len(case.species)))] if case.preparation.method == "mixed"
                      else [[case.species_index(name)] for name in case.preparation.order])
            self.engine.forget_spheres()
            if progress is not None:
                progress.start("preparing", self.preparation_time, self._preparation_steps())
            for group in groups:
                generate_group(self.engine, case, group, self.rng)
                self._write_preparation_frame(frame_writer)
                elapsed, ke = settle(self.engine, case, self.dt,
                                     lambda simulated, measures: self._count_preparation(simulated, measures, progress))
                log.info("settled in %.3f s of simulated time (kinetic energy %.3g J)", elapsed, ke)
                self._write_preparation_frame(frame_writer)
            if progress is not None:
                progress.finish(self.preparation_time, self._preparation_steps())
        self.time = 0.0
        self.step_count = 0
        self.prepared = True

    def _write_preparation_frame(self, frame_writer) -> None:
        from .schedule import Sample

        if frame_writer is not None:
            frame_writer.write(Sample(self.preparation_time, 0, self.dt, self.engine.state.snapshot()))

    def _count_preparation(self, simulated: float, measures: dict, progress=None) -> None:
        self.preparation_time += simulated
        if progress is not None:
            progress.measured(measures, self.preparation_time)
            progress.advanced(self.preparation_time, self._preparation_steps())

    def _preparation_steps(self) -> int:
        return int(round(self.preparation_time / self.dt))

    def _load_explicit(self) -> None:
        from .packing import dry_mass

        case = self.case
        parts = case.preparation.particles
        species = np.array([case.species_index(p.species) for p in parts], dtype=np.int32)
        x = np.array([p.x for p in parts], float)
        lower, upper = np.array(case.box.lower), np.array(case.box.upper)
        outside = np.any((x < lower) | (x > upper), axis=1)
        if outside.any():
            k = int(np.argmax(outside))
            raise UserError(f"preparation.particles[{k}].x = {x[k].tolist()} lies outside the box "
                            f"{lower.tolist()} to {upper.tolist()}")
        radius = np.array([case.species[s].radius if p.radius is None else p.radius for s, p in zip(species, parts)])
        mass = dry_mass(case, species, radius)
        self.engine.load(x, np.array([p.v for p in parts], float), np.array([p.omega for p in parts], float),
                         radius, radius, mass, mass, species)
        self.engine.compute_loads()

    # ------------------------------------------------------------ soaking
    def step(self, n: int = 1) -> None:
        """Advance n soaking steps (swelling on).  Prepares the bed first if needed."""
        if not self.prepared:
            self.prepare()
        self.engine.advance(int(n), self.time, self.dt, True)
        self.time += n * self.dt
        self.step_count += n

    def save_bed(self, path) -> None:
        """Write the spheres as they are now (positions, species, velocities, spins)
        as a CSV that a case loads with ``preparation.method = "explicit"`` and
        ``preparation.file``: a settled bed to soak again under other settings.
        Radii are the species' dry radii on loading, so save a bed before soaking."""
        from .io.particles import write_particle_csv

        write_particle_csv(path, self.engine.state.snapshot(), [s.name for s in self.case.species])

    def particles(self) -> dict:
        """numpy arrays keyed id, species, x, v, omega, radius, mass (and f)."""
        snap = self.engine.state.snapshot()
        return {k: snap[k] for k in ("id", "species", "x", "v", "omega", "radius", "mass", "f")}

    def current_time_step(self) -> float:
        """dt for the coming interval: fixed, or following the smallest sphere's
        Rayleigh time as the bed swells (time.follow_rayleigh), no faster than
        time.follow_limit allows and never below the dry step."""
        settings = self.case.time
        if not settings.follow_rayleigh:
            return self.dt
        growth = self.case.rayleigh_time(self.time) / self.case.rayleigh_time(0.0)
        limit = settings.follow_limit
        if limit == "stiffness":
            start, now = self.stiffness or (0.0, 0.0)
            limit = start / now if start > 0 and now > 0 else growth  # no contacts: nothing stiffer than T_R
        return self.case.time_step() * max(1.0, min(growth, limit))

    def _measure_stiffness(self, sample) -> None:
        """Keep the bed's frequency bound (stiffness.py) at the soak's start and now, when
        the step follows it."""
        settings = self.case.time
        if not (settings.follow_rayleigh and settings.follow_limit == "stiffness"):
            return
        if self._stiffness_probe is None:
            from .stiffness import StiffnessProbe

            self._stiffness_probe = StiffnessProbe(self.case)
        bound = self._stiffness_probe.frequency_bound(sample.snapshot, sample.contacts)
        self.stiffness = (self.stiffness[0] if self.stiffness else bound, bound)

    def sample(self, output_time: float | None = None):
        """The bed now, for the operations: snapshot, overlapping pairs, measures;
        ``output_time``: the output time it stands for (default: now)."""
        from .guard import measure
        from .schedule import Sample

        snap = self.engine.state.snapshot()
        contacts = self.engine.contacts(snap)
        return Sample(self.time, self.step_count, self.dt, snap, contacts, measure(snap, contacts, self.case.box),
                      output_time)

    # ------------------------------------------------------------ the full run
    def meta(self, status: str = "running", message: str = "", frames: int = 0) -> dict:
        case = self.case
        by_size = sorted(range(len(case.species)), key=lambda s: case.species[s].radius)
        from .io.run_folder import FORMAT_TAG

        return {
            "format": FORMAT_TAG, "version": 1, "case_name": case.name, "status": status, "message": message,
            "box": {"lower": list(case.box.lower), "upper": list(case.box.upper), "walls": list(case.box.walls)},
            "species": [{"name": s.name, "radius": s.radius, "count": s.count, "material": s.material,
                         "final_radius": s.radius_at(case.time.soak)} for s in case.species],
            "analysis": {"fine": case.species[by_size[0]].name, "coarse": case.species[by_size[-1]].name,
                         "cell_size": case.final_radius_max()},
            "time": {"dt": self.dt, "end": case.time.soak, "output_interval": case.time.output_interval},
            "engine": {"arch": self.arch, "mode": self.engine.mode, "precision": case.execution.precision,
                       "workers": self.engine.workers},
            "frames": frames,
        }

    def default_operations(self, out: Path, status) -> list:
        """The case's operations on the output grid: the stability check first (a
        blow-up stops the run before it is written), then the writers, run.json last."""
        from .guard import StabilityCheck
        from .io.run_folder import PVD_NAME
        from .io.writers import DiagnosticsWriter, FrameWriter, index_writer_or_none
        from .schedule import Every

        every = Every(self.case.time.output_interval)
        ops = [StabilityCheck(every, self.case, self.engine.state.snapshot())]
        if self.case.output.vtk:
            ops.append(FrameWriter(every, out / PVD_NAME, box=self.case.box))
        if self.case.output.contacts:
            from .contact_forces import ContactForces
            from .io.contact_series import CONTACTS_PVD_NAME
            from .io.writers import ContactWriter

            ops.append(ContactWriter(every, out / CONTACTS_PVD_NAME, ContactForces(self.engine.contact)))
        ops.append(DiagnosticsWriter(every, out / "diagnostics.csv"))
        ops.append(index_writer_or_none(every, out / "indices.csv", status.meta))
        ops.append(status)
        return [op for op in ops if op is not None]

    def run(self, out_dir=None, progress: bool | None = None, resume: bool = False) -> Path:
        """Prepare (if needed) and soak to time.soak, writing the run folder
        (default runs/<case name>/); ``resume``: continue the soak of that folder
        from its checkpoint instead.  Returns the folder."""
        from .io.writers import RunStatusWriter
        from .progress import RunProgress

        case = self.case
        out = Path(out_dir) if out_dir else Path("runs") / case.name
        out.mkdir(parents=True, exist_ok=True)
        handler = _open_log(out / "run.log", append=resume)
        reporter = RunProgress(case.time.soak, case.output.log_interval, bar=progress)
        with _signals_stop(self) as stopper:  # before run.json says "running": a signal always finds it
            status = RunStatusWriter(None, out, self.meta())
            try:
                stopper.arm()
                self._write_case(out)
                bookmarks = self._resume_from(out) if resume else None
                self._prepare_for_run(out, reporter)
                self.operations = self.default_operations(out, status)
                for op, bookmark in zip(self.operations, bookmarks or ()):
                    op.resume(bookmark)
                wall = self._soak(out, reporter)
                log.info("soaked %.4g s in %d steps, %.2f s wall time (%.2f s of it sampling and writing outputs; "
                         "%.3g particle-steps/s), %d rebuilds", self.time, self.step_count, wall, self.output_wall,
                         self.step_count * case.particle_count() / max(wall, 1e-9),
                         int(self.engine.grid.rebuild_count[None]))
                status.finish("complete", wall_time=wall)  # a signal from here on finds the run complete
            except Interrupted as exc:
                _mark(status, "interrupted", message=str(exc), signal=signal.Signals(exc.signal_number).name)
                log.error("run interrupted: %s", exc)
                raise
            except CapacityError as exc:  # the bed outgrew its lists: a larger capacity continues it
                message = str(exc)
                if self.operations and (out / "checkpoint.npz").is_file():
                    message += (f"; with that setting the run continues from its checkpoint: taichi-dem run CASE "
                                f"--out {out} --resume")
                _mark(status, "failed", message=message)
                log.error("run failed: %s", message)
                raise CapacityError(message) from None
            except OSError as exc:  # a disk fault (full, read-only): one line naming the file
                if exc.filename is None:
                    raise
                resumable = bool(self.operations) and (out / "checkpoint.npz").is_file()
                message = describe_os_error(exc, f"then continue with taichi-dem run CASE --out {out} --resume"
                                            if resumable else "")
                _mark(status, "failed", message=message)
                log.error("run failed: %s", message)
                raise UserError(message) from None
            except BaseException as exc:
                _mark(status, "failed", message=str(exc) or type(exc).__name__)
                log.error("run failed: %s", status.meta["message"])
                raise
            finally:
                reporter.close()
                for op in self.operations:
                    op.close()
                log.removeHandler(handler)
                handler.close()
        return out

    # ------------------------------------------------------------ checkpoints
    def checkpoint_host_state(self) -> dict:
        """What a checkpoint holds besides the device fields (checkpoint.py)."""
        return {"case": self.case.to_dict(), "arch": self.arch, "precision": self.case.execution.precision,
                "mode": self.engine.mode, "threads": cpu_threads(), "workers": self.engine.workers,
                "grid_layout": self.engine.grid_layout, "time": self.time, "step_count": self.step_count,
                "dt": self.dt, "preparation_time": self.preparation_time, "rng": self.rng.bit_generator.state,
                "steps_since_sort": self.engine.steps_since_sort, "stiffness": self.stiffness, "position": dataclasses.asdict(self.position),
                "operations": [type(op).__name__ for op in self.operations],
                "bookmarks": [op.bookmark() for op in self.operations]}

    def write_checkpoint(self, out: Path) -> None:
        from . import checkpoint

        started = wallclock.perf_counter()
        path = checkpoint.write(out, self.engine, self.checkpoint_host_state())
        log.info("checkpoint at soaking time %.6g s (step %d): %s, %.3g MB in %.3f s", self.time, self.step_count,
                 path.name, path.stat().st_size / 1e6, wallclock.perf_counter() - started)

    def _resume_from(self, out: Path) -> list:
        """Load the folder's checkpoint (refusing one of another case or set-up) and
        return the operations' bookmarks."""
        from . import checkpoint

        arrays, host = checkpoint.read(out)
        differ = checkpoint.differing_keys(self.case.to_dict(), host["case"])
        if differ:
            raise UserError(f"the checkpoint in {out} is of another case: {', '.join(differ[:8])} differ; give the "
                            "case the run was started with, or run it again with --overwrite")
        # what must match, and the option that sets it
        mine = {"arch": (self.arch, "--arch"), "precision": (self.case.execution.precision, "execution.precision"),
                "mode": (self.engine.mode, "execution.mode"), "threads": (cpu_threads(), "--threads"),
                "workers": (self.engine.workers, "execution.workers"),
                "grid_layout": (self.engine.grid_layout, "contact.grid")}
        # checkpoints from before teams ran one worker; those from before the layout was
        # written are taken at their word (their case's automatic layout may have changed)
        host = {"workers": 1, "grid_layout": self.engine.grid_layout, **host}
        for key, (value, option) in mine.items():
            written = host[key]
            if written != value:
                raise UserError(f"the checkpoint in {out} was written with {key} {written}, this run has {value}: "
                                f"resume with the same {key} ({option}) for results equal "
                                "to an uninterrupted run")
        checkpoint.restore(self.engine, arrays)
        self.time, self.step_count, self.dt = host["time"], host["step_count"], host["dt"]
        self.preparation_time = host["preparation_time"]
        self.rng.bit_generator.state = host["rng"]
        self.engine.steps_since_sort = host["steps_since_sort"]
        self.stiffness = tuple(host["stiffness"]) if host.get("stiffness") else None
        self.position = SoakPosition(**host["position"])
        self.prepared = True
        log.info("resumed from the checkpoint at soaking time %.6g s (step %d)", self.time, self.step_count)
        return host["bookmarks"]

    def _write_case(self, out: Path) -> None:
        import tomli_w

        from .config import estimate_work
        from .io.atomic import write_file

        write_file(out / "case.toml", tomli_w.dumps(self.case.to_dict()))
        log.info("case %s: %d spheres, dt = %.4g s, mode %s on %d worker%s", self.case.name,
                 self.case.particle_count(), self.dt, self.engine.mode, self.engine.workers,
                 "s" if self.engine.workers > 1 else "")
        if self.engine_taken:
            log.info("engine: an earlier run's in this process, of this case's shape (its kernels compiled)")
        log.info("work: %s", estimate_work(self.case).describe())

    def _prepare_for_run(self, out: Path, progress=None) -> None:
        from .io.writers import FrameWriter

        if self.prepared:
            return
        frames = (FrameWriter(None, out / "preparation.pvd", stem="preparation", frame_dir="preparation")
                  if self.case.output.preparation_frames else None)
        started = wallclock.perf_counter()
        self.prepare(frames, progress)
        log.info("prepared in %.2f s wall time", wallclock.perf_counter() - started)

    def _soak(self, out: Path, progress) -> float:
        """From output time to output time: advance the interval's steps, then hand a
        sample to each operation that fires; ``progress`` (progress.RunProgress) hears
        of each launch and each sample.  Returns the wall time."""
        from .schedule import merged_times, steps_between

        end = self.case.time.soak
        started = last_checkpoint = wallclock.perf_counter()
        times = merged_times([op.trigger for op in self.operations if op.trigger], end)
        progress.start("soaking", self.time, self.step_count)
        while self.position.output < len(times):
            k = self.position.output
            if k > 0 and self.position.interval_steps == 0:
                self.dt = self.current_time_step()
                self.position = SoakPosition(k, self.time, steps_between(self.time, times[k], self.dt), 0)
            while self.position.interval_done < self.position.interval_steps:
                self._advance_in_interval()
                progress.advanced(self.time, self.step_count)
                last_checkpoint = self._checkpoint_if_due(out, last_checkpoint)
            due = [op for op in self.operations if op.trigger is None or op.trigger.fires(times[k], end)]
            writing = wallclock.perf_counter()
            sample = self.sample(times[k])
            for op in due:
                op.write(sample)
            self._measure_stiffness(sample)
            self.output_wall += wallclock.perf_counter() - writing
            self.position = SoakPosition(k + 1)
            progress.measured(sample.measures, sample.time)
            last_checkpoint = self._checkpoint_if_due(out, last_checkpoint)
        progress.finish(self.time, self.step_count)
        return wallclock.perf_counter() - started

    def _advance_in_interval(self) -> None:
        """One launch's worth of the current interval's steps.  The soaking time stays
        interval start + steps done x dt, so that a resumed interval steps through the
        same times as an uninterrupted one."""
        p = self.position
        n = min(self.engine.launch_length(), p.interval_steps - p.interval_done)
        self.engine.advance(n, p.interval_start, self.dt, True, steps_done_before=p.interval_done)
        p.interval_done += n
        self.step_count += n
        self.time = p.interval_start + p.interval_done * self.dt

    def _checkpoint_if_due(self, out: Path, last: float) -> float:
        """Write a checkpoint when the interval has passed or a stop was asked for
        (then stop); returns the time of the last checkpoint."""
        every = self.case.output.checkpoint_interval
        now = wallclock.perf_counter()
        if self._stop_signal or (every > 0 and now - last >= every):
            self.write_checkpoint(out)
            last = now
        if self._stop_signal:
            name = signal.Signals(self._stop_signal).name
            raise Interrupted(self._stop_signal, f"stopped by {name} at soaking time {self.time:.6g} s (step "
                                                 f"{self.step_count}); checkpoint written: continue with "
                                                 f"taichi-dem run CASE --out {out} --resume")
        return last


class _signals_stop:
    """While soaking, SIGINT and SIGTERM ask the simulation to checkpoint and stop at
    the end of the current launch; before the soak (preparation) they stop at once.
    Only in the main thread (elsewhere Python cannot install handlers)."""

    def __init__(self, sim: Simulation):
        self.sim = sim
        self.previous = {}

    def _handle(self, signum, frame):
        # soaking: stop at a launch boundary; not armed (before arm(), or a second
        # signal, such as a batch task's watchdog's after its parent's death signal,
        # while the first stop marks the run): recorded, for arm() or the stop under way
        if self.sim.operations or not self.armed:
            self.sim._stop_signal = self.sim._stop_signal or signum
        else:
            self._stop(signum)

    def _stop(self, signum) -> None:
        self.armed = False
        raise Interrupted(signum, f"stopped by {signal.Signals(signum).name} while preparing the bed (no "
                                  "checkpoint before the soak starts)")

    def arm(self) -> None:
        """From here a signal before the soak stops the run at once, and one that came
        since the handlers were installed (while run.json was first written) does now."""
        if self.sim._stop_signal and not self.sim.operations:
            self._stop(self.sim._stop_signal)
        self.armed = True

    def __enter__(self):
        self.armed = False
        self.sim._stop_signal = 0
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self.previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc):
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)
        return False


def _mark(status, state: str, **fields) -> None:
    """Record how the run ended in run.json if the disk still lets it be written (a
    full disk may not): the error that ended the run is reported either way."""
    try:
        status.finish(state, **fields)
    except OSError as exc:
        log.error("run.json could not be marked %s: %s", state, describe_os_error(exc))


class _LogFile(logging.FileHandler):
    """run.log; a line that cannot be written (a full disk) is dropped, not printed
    with a traceback: the run's own error says what failed."""

    def handleError(self, record) -> None:
        pass

    def close(self) -> None:
        try:
            super().close()  # flushes what a full disk refused: that fails again
        except OSError:
            pass


def _open_log(path: Path, append: bool = False) -> logging.Handler:
    handler = _LogFile(path, mode="a" if append else "w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    return handler
