"""Engine benchmarks: particle-steps per second and where a step's time goes.

A benchmark runs ``steps`` soaking steps (swelling on) of a prepared bed and times
them as a whole, then times each phase on its own with kernels that run only that
phase, to split a step into
- contact detection: neighbour-list rebuilds (time of one rebuild x rebuilds done),
- forces: pair contacts and wall contacts,
- integration: the two half kicks, drift and growth,
and reports each phase's share of their sum, with that sum over the measured step
time (phases timed alone can take longer or shorter than inside the fused step, since
caches and branch history differ; above 1 the split is only indicative).

Beds: ``sr2`` is the study's SR 2 mixed bed (random generation and settling, as a
run does); ``sr2:N`` the same mixture (fines : coarse = 1997 : 250) scaled to about N
spheres, the box's cross-section scaled with N so the bed keeps the study's height,
also generated and settled; ``lattice:N`` is N equal spheres (2 mm) on a simple cubic
lattice (quick to build, but not at rest: it compresses under gravity, so it
rebuilds often; use it for the cost of a step, not of a settled bed); a case file
(``cases/mixed_sr4.toml``) is prepared as its run would be (the study's size ratios).
"""

import json
import math
import time

import numpy as np

SR2_CASE = "mixed_sr2"  # a packaged case (catalog.py)


def lattice_case(count: int, radius: float = 2e-3, mode: str = "auto") -> dict:
    side = max(1, int(round((count / 2) ** (1 / 3) * 1.26)))  # columns per side (bed ~ half as tall as wide)
    layers = int(math.ceil(count / side ** 2))
    spacing = 2 * radius
    width = side * spacing
    box_height = layers * spacing * 4
    idx = np.arange(count)
    ix, iy, iz = idx % side, (idx // side) % side, idx // side ** 2
    x = np.stack([(ix + 0.5) * spacing, (iy + 0.5) * spacing, (iz + 0.5) * spacing * 0.999], axis=1)
    particles = [{"species": "sap", "x": p.tolist()} for p in x]
    return {
        "name": f"lattice_{count}",
        "box": {"lower": [0, 0, 0], "upper": [width, width, box_height]},
        "materials": {"sap": {"youngs_modulus": 5e4, "poisson_ratio": 0.5, "density": 1600, "friction": 0.096,
                              "restitution": 0.5},
                      "wall": {"youngs_modulus": 2.5e7, "poisson_ratio": 0.25, "friction": 0.096, "restitution": 0.5}},
        "species": [{"name": "sap", "material": "sap", "radius": radius, "count": count,
                     "swelling": {"law": "exponential", "rate": 0.003, "diameter_ratio": 6.18}}],
        "preparation": {"method": "explicit", "particles": particles},
        "execution": {"mode": mode},
        "output": {"renders": False, "plots": False},
    }


def _phase_timers(engine):
    """Callables ``fn(n, dt)`` that run one part of the step ``n`` times (the step's own
    phases, through the engine's launcher) and block until done."""
    from .step import Group, Launcher

    step = engine.step_phases()
    parts = {"integration": [p for p in step if p.name in ("grow_species", "half_kick", "drift", "grow")],
             "forces": [p for p in step if p.name in ("reset_loads", "wall_forces", "pair_forces")],
             "detection": [Group("rebuild", engine.rebuild())]}
    timers = {}
    for name, phases in parts.items():
        launcher = Launcher(engine.state, phases, engine.grid.overflowed, counts_steps=False)
        timers[name] = lambda n, dt, launcher=launcher: engine.launch(launcher, n, 0.0, dt, True)
    return timers


def _memory(engine, arch: str) -> dict:
    """What the bed holds: the bytes of the engine's fields (its one SNode tree, per
    sphere and at its neighbour capacity) and, off the CPU, the card's memory in use
    while they are alive (nvidia-smi's memory.used: every process on the card, CUDA
    context and Taichi's memory pool included; None without nvidia-smi)."""
    import taichi as ti

    from .devices import gpu_memory_used_mib

    field_bytes = int(engine.fields.builder.root._cell_size_bytes)
    return {"taichi_arch": ti.lang.impl.current_cfg().arch.name, "neighbour_capacity": engine.capacity,
            "field_bytes": field_bytes, "field_bytes_per_sphere": field_bytes / engine.state.active_count,
            "device_memory_used_mib": None if arch == "cpu" else gpu_memory_used_mib()}


def _timed(fn, *args) -> float:
    import taichi as ti

    ti.sync()
    start = time.perf_counter()
    fn(*args)
    ti.sync()
    return time.perf_counter() - start


def run_benchmark(bed: str, steps: int, mode: str = "auto", arch: str = "cpu", threads: int | None = None,
                  overrides: list[str] | None = None) -> dict:
    """Benchmark one bed; returns a dict of figures (see module docstring)."""
    from .config import load_case
    from .simulation import Simulation

    overrides = list(overrides or [])
    if bed.startswith("sr2:"):
        scale = int(bed.split(":")[1]) / 2247
        side = 0.1 * math.sqrt(scale)
        overrides = [f"species.fine.count={round(1997 * scale)}", f"species.coarse.count={round(250 * scale)}",
                     f"box.upper=[{side}, {side}, 1.0]"] + overrides
    if bed.startswith("lattice:"):
        case = load_case(lattice_case(int(bed.split(":")[1]), mode=mode), overrides=overrides)
    elif bed == "sr2" or bed.startswith("sr2:") or bed.endswith(".toml"):
        from .catalog import resolve_case

        path = resolve_case(bed if bed.endswith(".toml") else SR2_CASE)
        case = load_case(path, overrides=[f"execution.mode={mode}", "output.renders=false", "output.plots=false"]
                         + overrides)
    else:
        raise ValueError(f"unknown bed '{bed}': use sr2, sr2:N, lattice:N or a case file (.toml)")
    built = time.perf_counter()
    sim = Simulation(case, arch=arch, threads=threads)
    prepare_start = time.perf_counter()
    sim.prepare()
    prepare_wall = time.perf_counter() - prepare_start
    engine = sim.engine
    n = engine.state.active_count
    sim.step(2)  # compile the step kernel outside the timing
    rebuilds_before = int(engine.grid.rebuild_count[None])
    total = _timed(sim.step, steps)
    rebuilds = int(engine.grid.rebuild_count[None]) - rebuilds_before
    pairs = int(engine.grid.neighbour_count.to_numpy()[:n].sum())
    contacts = len(engine.contacts())
    memory = _memory(engine, arch)
    # Phases on their own, on a copy of the state (they move spheres and springs).
    # (A dense grid's rebuild renumbers the spheres, so every per-sphere field and the
    # lists are saved and restored, not just the moving state.)
    grid = engine.grid
    kept = grid.carried_fields + [grid.neighbour_count, grid.neighbours, grid.springs] + grid.build_records
    saved = [(f, f.to_numpy()) for f in kept]
    timers = _phase_timers(engine)
    reps = 20  # few enough that the bed does not drift far from its state
    for fn in timers.values():  # compile
        fn(1, sim.dt)
    def restore():
        for f, values in saved:
            f.from_numpy(values)

    per_step = {}
    for name, fn in timers.items():
        # Each phase starts from the bed as the steps left it: a phase run alone for
        # many repetitions (a kick without forces) would otherwise wreck the bed.
        restore()
        r = max(3, reps // 10) if name == "detection" else reps
        elapsed = _timed(fn, r, sim.dt)
        per_step[name] = elapsed / r
    restore()
    detection = per_step["detection"] * rebuilds
    forces = per_step["forces"] * steps
    integration = per_step["integration"] * steps
    phases = detection + forces + integration
    return {
        "bed": bed, "overrides": overrides, "spheres": n, "mode": engine.mode, "grid": engine.grid_layout, "arch": arch,
        "precision": case.execution.precision,
        "threads": threads, "workers": engine.workers, "steps": steps, "dt": sim.dt, "wall_s": total,
        "us_per_step": total / steps * 1e6, "particle_steps_per_s": n * steps / total,
        "ns_per_particle_step": total / (n * steps) * 1e9,
        "rebuilds": rebuilds, "listed_pairs": pairs, "contacts": contacts,
        "rebuild_ms": per_step["detection"] * 1e3,
        # Shares of the phases timed alone (they need not add up to the measured step:
        # phase_time_over_step says how far the sum is from it).
        "share_detection": detection / phases, "share_forces": forces / phases,
        "share_integration": integration / phases, "phase_time_over_step": phases / total,
        "prepare_s": prepare_wall, "setup_s": prepare_start - built, **memory,
    }


def format_row(r: dict) -> str:
    # Off the CPU the threads column names the arch Taichi ran on.
    threads = r["threads"] or ("all" if r.get("arch", "cpu") == "cpu" else r.get("taichi_arch", r["arch"]))
    return (f"| {r['bed']} | {r['spheres']} | {r['mode']} | {threads} | {r.get('precision', 'f64')} | "
            f"{r['steps']} | "
            f"{r['us_per_step']:.0f} | {r['particle_steps_per_s']:.3g} | {r['ns_per_particle_step']:.0f} | "
            f"{r['rebuilds']} | {100 * r['share_detection']:.0f}% | {100 * r['share_forces']:.0f}% | "
            f"{100 * r['share_integration']:.0f}% | {r['phase_time_over_step']:.2f} |")


TABLE_HEADER = ("| bed | spheres | mode | threads | precision | steps | us/step | particle-steps/s | "
                "ns/particle-step | rebuilds | detection | forces | integration | phases alone / step |\n"
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def main_single(args) -> int:
    """Run one configuration in this process and print its JSON (used by ``bench``)."""
    result = run_benchmark(args.bed, args.steps, args.mode, args.arch, args.threads, args.overrides)
    print(json.dumps(result))
    return 0
