"""The Simulation: owns the engine (device state and step kernels), prepares the bed,
soaks it, and runs the scheduled writers and the stability guard.

Order of work in :meth:`Simulation.run`:
  1. prepare the bed if not done (generate, settle; explicit particles: load);
  2. write the resolved case and run.json; write the t = 0 frame and table rows;
  3. per output interval: advance the steps (engine: kick, drift, grow, walls,
     rebuild if the skin is used up, pair forces, kick), then measure the bed, check
     stability, and write the frame, diagnostics and indices;
  4. mark the run complete and draw the default renders and plots.
A failure (instability, overflow, interrupt) marks run.json failed with its message;
everything already written stays.
"""
from __future__ import annotations

import logging
import math
import sys
import time as wallclock
from pathlib import Path

import numpy as np

from .config import Case, load_case
from .errors import UserError
from .runtime import ensure_taichi

log = logging.getLogger("taichi_dem")


class Simulation:
    """A case on Taichi.  ``arch`` is "cpu" (default) or a GPU arch ("gpu", "cuda")."""

    def __init__(self, case, arch: str = "cpu", debug: bool = False, threads: int | None = None):
        self.case: Case = case if isinstance(case, Case) else load_case(case)
        self.arch = ensure_taichi(arch, debug=debug, threads=threads, precision=self.case.execution.precision)
        from .engine import Engine  # Taichi modules load after ti.init

        self.engine = Engine(self.case, self.case.particle_count(), arch=self.arch)
        self.dt = self.case.time_step()
        self.time = 0.0  # soaking time (s)
        self.step_count = 0  # soaking steps taken
        self.prepared = False
        self.preparation_time = 0.0  # simulated settling time (s)
        self.rng = np.random.default_rng(self.case.seed)
        self._guard = None
        if self.case.preparation.method == "explicit":
            self._load_explicit()  # nothing to prepare: the bed is given
            self.prepared = True

    def close(self) -> None:
        """Free the device fields; the simulation cannot step afterwards."""
        self.engine.close()

    # ------------------------------------------------------------ preparation
    def prepare(self, frame_writer=None) -> None:
        """Make the bed: generation and settling (swelling off), or load explicit
        particles.  The soaking clock is 0 afterwards."""
        case = self.case
        if case.preparation.method == "explicit":
            self._load_explicit()  # back to the given particles
        else:
            groups = ([list(range(len(case.species)))] if case.preparation.method == "mixed"
                      else [[case.species_index(name)] for name in case.preparation.order])
            self.engine.forget_spheres()
            for group in groups:
                self._generate_group(group)
                if frame_writer is not None:
                    frame_writer.write(self.preparation_time, self.engine.state.snapshot())
                self._settle(frame_writer)
        self.time = 0.0
        self.step_count = 0
        self.prepared = True

    def _load_explicit(self) -> None:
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
        radius = np.array([case.species[s].radius for s in species])
        mass = self._dry_mass(species, radius)
        self.engine.load(x, np.array([p.v for p in parts], float), np.array([p.omega for p in parts], float),
                         radius, radius, mass, mass, species)
        self.engine.compute_loads()

    def _dry_mass(self, species, radius):
        density = np.array([self.case.materials[self.case.species[s].material].density for s in species])
        return density * 4.0 / 3.0 * math.pi * radius ** 3

    def _generate_group(self, group: list[int]) -> None:
        from .packing import generation_region, random_positions

        case = self.case
        species = np.concatenate([np.full(case.species[s].count, s, dtype=np.int32) for s in group])
        self.rng.shuffle(species)
        radius = np.array([case.species[s].radius for s in species])
        state = self.engine.state
        n_old = state.active_count
        if n_old:
            old = state.snapshot()
            floor = float(np.max(old["x"][:, 2] + old["radius"]))
            existing_x, existing_r = old["x"], old["radius"]
        else:
            floor = float(case.box.lower[2])
            existing_x = existing_r = None
        lower, upper = generation_region(case, radius, floor)
        x = random_positions(radius, lower, upper, self.rng, existing_x, existing_r)
        state.append(x, radius, self._dry_mass(species, radius), species)
        self.engine.grid.skin_used[None] = 1e300
        self.engine.compute_loads()

    def _settle(self, frame_writer=None) -> None:
        """Run with swelling off until the kinetic energy criterion holds (packing.py)."""
        from .guard import StabilityGuard, measure
        from .packing import rest_energy_scale, translational_kinetic_energy

        prep = self.case.preparation
        chunk = max(1, int(round(prep.check_interval / self.dt)))
        elapsed = 0.0
        snap = self.engine.state.snapshot()
        guard = StabilityGuard(self.case, snap)
        scale = rest_energy_scale(snap["mass"], snap["radius"], self.case.gravity)
        while True:
            self.engine.advance(chunk, 0.0, self.dt, False)
            elapsed += chunk * self.dt
            self.preparation_time += chunk * self.dt
            snap = self.engine.state.snapshot()
            ke = translational_kinetic_energy(snap)
            guard.check(snap, measure(snap, self.engine.contacts(snap), self.case.box), -1.0, 0, self.dt,
                        self.case.rayleigh_time(0.0))
            if elapsed >= prep.min_time and ke < prep.rest_kinetic_energy_ratio * scale:
                break
            if elapsed >= prep.max_time:
                raise UserError(
                    f"the bed did not come to rest within preparation.max_time = {prep.max_time:g} s: kinetic "
                    f"energy {ke:.3g} J is {ke / scale:.3g} of M|g|d, above preparation.rest_kinetic_energy_ratio = "
                    f"{prep.rest_kinetic_energy_ratio:g}; raise preparation.max_time or the ratio")
        log.info("settled in %.3f s of simulated time (kinetic energy %.3g J)", elapsed, ke)
        if frame_writer is not None:
            frame_writer.write(self.preparation_time, snap)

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
        from .config import write_particle_csv

        write_particle_csv(path, self.engine.state.snapshot(), [s.name for s in self.case.species])

    def particles(self) -> dict:
        """numpy arrays keyed id, species, x, v, omega, radius, mass (and f)."""
        snap = self.engine.state.snapshot()
        return {k: snap[k] for k in ("id", "species", "x", "v", "omega", "radius", "mass", "f")}

    def current_time_step(self) -> float:
        """dt for the coming interval: fixed, or following the smallest sphere's
        Rayleigh time as the bed swells (time.follow_rayleigh)."""
        if not self.case.time.follow_rayleigh:
            return self.dt
        return self.case.time_step() * self.case.rayleigh_time(self.time) / self.case.rayleigh_time(0.0)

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
            "engine": {"arch": self.arch, "mode": self.engine.mode, "precision": case.execution.precision},
            "frames": frames,
        }

    def run(self, out_dir=None, progress: bool | None = None) -> Path:
        """Prepare (if needed) and soak to time.soak, writing the run folder
        (default runs/<case name>/).  Returns the folder."""
        from .guard import StabilityGuard, measure
        from .io.run_folder import META_NAME, PVD_NAME, write_json_atomic
        from .io.writers import DiagnosticsWriter, FrameWriter, index_writer_or_none
        from .schedule import Every, steps_between

        import tomli_w

        case = self.case
        out = Path(out_dir) if out_dir else Path("runs") / case.name
        out.mkdir(parents=True, exist_ok=True)
        handler = logging.FileHandler(out / "run.log", mode="w")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        (out / "case.toml").write_text(tomli_w.dumps(case.to_dict()))
        meta = self.meta()
        write_json_atomic(out / META_NAME, meta)
        frames = 0
        writers = []
        try:
            log.info("case %s: %d spheres, dt = %.4g s, mode %s", case.name, case.particle_count(), self.dt,
                     self.engine.mode)
            if not self.prepared:
                prep_writer = FrameWriter(out / "preparation.pvd", stem="preparation",
                                          frame_dir="preparation") if case.output.preparation_frames else None
                started = wallclock.perf_counter()
                self.prepare(prep_writer)
                log.info("prepared in %.2f s wall time", wallclock.perf_counter() - started)
            writers = [DiagnosticsWriter(out / "diagnostics.csv")]
            if case.output.vtk:
                writers.insert(0, FrameWriter(out / PVD_NAME))
            index_writer = index_writer_or_none(out / "indices.csv", meta)
            if index_writer is not None:
                writers.append(index_writer)
            snap = self.engine.state.snapshot()
            self._guard = StabilityGuard(case, snap)
            times = Every(case.time.output_interval).times(case.time.soak)
            bar = _Progress(case.time.soak, enabled=progress)
            started = wallclock.perf_counter()
            for k, target in enumerate(times):
                if k > 0:
                    dt = self.current_time_step()
                    self.dt = dt
                    self.step(steps_between(self.time, target, dt))
                snap = self.engine.state.snapshot()
                contacts = self.engine.contacts(snap)
                measures = measure(snap, contacts, case.box)
                self._guard.check(snap, measures, self.time, self.step_count, self.dt,
                                  case.rayleigh_time(self.time))
                row = {"t": self.time, "step": self.step_count, "dt": self.dt, **measures, "contacts": contacts}
                for w in writers:
                    w.write(self.time, snap, row)
                frames += 1
                meta["frames"] = frames
                write_json_atomic(out / META_NAME, meta)
                bar.update(self.time, self.step_count, wallclock.perf_counter() - started)
            bar.close()
            wall = wallclock.perf_counter() - started
            log.info("soaked %.4g s in %d steps, %.2f s wall time (%.3g particle-steps/s), %d rebuilds",
                     self.time, self.step_count, wall, self.step_count * case.particle_count() / max(wall, 1e-9),
                     int(self.engine.grid.rebuild_count[None]))
            meta.update(status="complete", wall_time=wall)
            write_json_atomic(out / META_NAME, meta)
        except BaseException as exc:
            meta.update(status="failed", message=str(exc) or type(exc).__name__)
            write_json_atomic(out / META_NAME, meta)
            log.error("run failed: %s", meta["message"])
            raise
        finally:
            for w in writers:
                w.close()
            log.removeHandler(handler)
            handler.close()
        self._draw(out)
        return out

    def _draw(self, out: Path) -> None:
        """Default renders and plots; a failure here is logged, never fatal."""
        from .render.plots import plot_run
        from .render.snapshots import render_defaults

        jobs = []
        if self.case.output.renders and self.case.output.vtk:
            jobs.append(render_defaults)
        if self.case.output.plots:
            jobs.append(plot_run)
        for draw in jobs:
            try:
                draw(out)
            except Exception as exc:  # drawing must not lose a finished run
                print(f"taichi-dem: warning: {draw.__name__} failed: {exc}", file=sys.stderr)


class _Progress:
    """Simulated time, steps per second and ETA on a terminal; silent otherwise."""

    def __init__(self, end: float, enabled: bool | None = None):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.end = end
        self._bar = None
        if self.enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            self._bar = Progress(TextColumn("soaking t = {task.fields[t]:.3f} s"), BarColumn(),
                                 TextColumn("{task.fields[rate]:.0f} steps/s"), TimeRemainingColumn(),
                                 transient=False)
            self._task = self._bar.add_task("soak", total=max(end, 1e-12), t=0.0, rate=0.0)
            self._bar.start()

    def update(self, t: float, steps: int, wall: float) -> None:
        if self._bar is not None:
            self._bar.update(self._task, completed=t, t=t, rate=steps / max(wall, 1e-9))

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
