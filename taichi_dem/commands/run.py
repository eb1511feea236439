"""``taichi-dem run CASE [--out DIR] [--set KEY=VALUE ...] [--overwrite | --resume]``: prepare, soak,
write (or continue a stopped run from its checkpoint)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import arguments
from ..errors import UserError
from ..runtime import ARCHES


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run a case file: prepare the bed, swell it, write the run folder",
                              description="Prepare the bed of a case (generation and settling), soak it, and "
                                          "write a run folder (ParaView series, CSV tables, renders, plots).")
    p.add_argument("case", type=arguments.case_source,
                   help="case file (TOML), e.g. cases/mixed_sr2.toml, or the name of a packaged case, "
                        "e.g. mixed_sr2 (taichi-dem cases lists them)")
    p.add_argument("--out", metavar="DIR", type=arguments.output_folder,
                   help="run folder (default runs/<case name>/)")
    p.add_argument("--overwrite", action="store_true",
                   help="write into the run folder even if it holds an earlier run")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in the folder from its last checkpoint (after a kill, Ctrl-C or a "
                        "scheduler's time limit); the case must be the one the run was started with")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   type=arguments.override,
                   help="override a case entry by dotted key, e.g. --set time.soak=2 (repeatable)")
    p.add_argument("--arch", default="cpu", choices=ARCHES, help="Taichi arch (default cpu)")
    p.add_argument("--threads", type=arguments.thread_count, help="CPU threads (default: all cores)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar: progress lines on stderr instead (every output.log_interval s)")
    p.set_defaults(func=run_command)


def refuse_missing_gpu(arch: str) -> None:
    """A GPU arch asked for on a machine without one is one line, not a crash:
    Taichi is asked in a subprocess first (it may segfault where CUDA is missing)."""
    from ..devices import probe_gpu

    probe = probe_gpu(arch)
    if not probe.available:
        raise UserError(f"--arch {arch}: no GPU arch here ({probe.reason}); run on the CPU (--arch cpu, the default)")


def refuse_earlier_run(out: Path, overwrite: bool, resume: bool = False) -> None:
    """A folder that holds a run (its run.json) is written into only with --overwrite,
    or continued with --resume (which needs a run that did not complete)."""
    import json

    from ..io.run_folder import META_NAME

    meta_path = out / META_NAME
    if overwrite and resume:
        raise UserError("--overwrite starts the run again and --resume continues it: give one of them")
    if resume:
        if not meta_path.is_file():
            raise UserError(f"{out} holds no run to resume ({META_NAME} is missing); run the case without --resume")
        try:
            status = json.loads(meta_path.read_text()).get("status")
        except (OSError, ValueError, AttributeError):
            status = None
        if status == "complete":
            raise UserError(f"the run in {out} is complete: nothing to resume")
        return
    if not overwrite and meta_path.is_file():
        raise UserError(f"{out} already holds a run ({META_NAME}); give --overwrite to replace it, "
                        "--resume to continue it, or --out another folder")


def run_command(args: argparse.Namespace) -> int:
    from ..config import load_case

    case = load_case(args.case, overrides=args.overrides)
    out = Path(args.out) if args.out else Path("runs") / case.name
    refuse_earlier_run(out, args.overwrite, args.resume)
    if args.arch != "cpu":
        refuse_missing_gpu(args.arch)
    print(f"taichi-dem run: {case.name}: {describe_work(case)}", file=sys.stderr, flush=True)
    out = run_case(case, out, arch=args.arch, threads=args.threads, progress=False if args.no_progress else None,
                   resume=args.resume)
    print(f"run folder: {out}")
    return 0


# A planning figure for the wall-time estimate: the fused step's cost per sphere and
# step on one core of the machine BENCHMARKS.md was measured on (its engine tables).
SECONDS_PER_PARTICLE_STEP = 3e-7


def describe_work(case) -> str:
    """The run's work before it starts (config.estimate_work) and a rough wall time,
    so that an accidental tiny step is seen at once, not after hours."""
    from ..config import estimate_work

    work = estimate_work(case)
    seconds = work.steps * work.spheres * SECONDS_PER_PARTICLE_STEP
    wall = f"{seconds / 3600:.1f} h" if seconds > 5400 else f"{seconds / 60:.1f} min" if seconds > 90 else f"{seconds:.0f} s"
    return f"{work.describe()}; stepping about {wall} on one core"


def run_case(case, out, arch: str = "cpu", threads: int | None = None, progress: bool | None = None,
             resume: bool = False, draw: bool = True) -> Path:
    """Prepare and soak a case into the run folder ``out`` (``resume``: continue its
    soak from the folder's checkpoint), then, unless ``draw`` is false (a batch task
    draws them in its worker: batch/task.py), draw its default renders and plots
    (what ``taichi-dem run`` does after checking its arguments)."""
    return run_simulation(simulation_for(case, out, arch, threads, resume), out, progress, resume, draw)


def simulation_for(case, out, arch: str = "cpu", threads: int | None = None, resume: bool = False, engine=None):
    """The Simulation of a run of ``case`` into ``out`` (``engine``: an earlier
    simulation's, taken over where the case's shape allows: simulation.Simulation)."""
    from ..simulation import Simulation

    return Simulation(case, arch=arch, threads=threads, workers=run_workers(case, out, resume), engine=engine)


def run_workers(case, out, resume: bool) -> int:
    """The team a run asks for: a resumed run keeps the team it was checkpointed with
    where the case leaves the team to the idle cores, whose count may have changed
    since (a team of another size sums the pair loads in another order: not bit for
    bit the same); else the case's (0: the idle cores)."""
    from ..checkpoint import written_workers

    return written_workers(out) if resume and not case.execution.workers else 0


def run_simulation(simulation, out, progress: bool | None = None, resume: bool = False, draw: bool = True) -> Path:
    """Run ``simulation`` into ``out`` and draw it (run_case).  The simulation is made
    before the second drawing process starts, which then imports while the bed is
    prepared and soaked (render/drawing.py): the engine counts the idle cores for its
    team (engine.team_size), which the drawing process's start-up would take from."""
    from contextlib import nullcontext

    with drawer_for(simulation.case) if draw else nullcontext() as drawer:
        out = simulation.run(out, progress=progress, resume=resume)
        if drawer is not None:
            drawer.draw(out)
    return out


def drawer_for(case, second_process: bool = True, messages=None):
    """The Drawer of a case's default renders (output.renders, with the series) and
    plots (output.plots); ``messages``: where its warnings go (default stderr)."""
    from ..render.drawing import Drawer

    return Drawer(case.output.renders and case.output.vtk, case.output.plots, second_process, messages=messages)
