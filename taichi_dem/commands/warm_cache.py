"""``taichi-dem warm-cache [CASE ...]``: compile a case's kernels into the kernel cache.

Taichi specialises the step's kernels to a case's shape: its species count, grid
layout, walls, contact options, precision, mode and team, and the bracket of its
sizes (sphere slots, list entries, cells: sizing.py).  The case's numbers (box,
materials, gravity, radii, swelling, skin, capacity) are fields, so every case of one
shape runs on the same compiled kernels: warming one warms them all.  This
command builds each case's Simulation in memory and runs the work a run launches
(generation, one settling check, a few soaking steps, a contact count) with the
settling cut short; nothing is written but the cache (runtime.kernel_cache_dir).

A kernel's cache key also names the fields it reads, which a process numbers in the
order it creates them: kernels compiled for a second Simulation in one process do
not match a run's, where that case's fields come first. So one case warms in this
process and several warm one child process each.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

from .. import arguments
from ..errors import UserError
from ..runtime import ARCHES

DEFAULT_CASES = ("demo", "mixed_sr2")
SOAK_STEPS = 5
# Settling stops at its first kinetic-energy check: one check interval of steps.
SHORT_SETTLING = ["preparation.min_time=0", "preparation.rest_kinetic_energy_ratio=1e300",
                  "preparation.check_interval=1e-3"]


def register(subparsers) -> None:
    p = subparsers.add_parser("warm-cache", help="compile the kernels of cases once, so later runs start warm",
                              description="Compile the kernels of each case (default: "
                                          f"{', '.join(DEFAULT_CASES)}) into Taichi's offline cache by "
                                          "running a few steps of it in memory; scripts/setup.sh runs it.")
    p.add_argument("cases", nargs="*", type=arguments.case_source, metavar="CASE",
                   help="case files or packaged case names (default: " + " ".join(DEFAULT_CASES) + ")")
    p.add_argument("--arch", default="cpu", choices=ARCHES, help="Taichi arch (default cpu)")
    p.add_argument("--threads", type=arguments.thread_count,
                   help="CPU threads, as the runs will use (default: all cores)")
    p.set_defaults(func=warm_cache_command)


def warm_case(path, arch: str = "cpu", threads: int | None = None) -> float:
    """Compile one case's kernels (in memory); returns the wall time it took."""
    from ..config import load_case
    from ..simulation import Simulation

    started = time.perf_counter()
    case = load_case(path, overrides=SHORT_SETTLING)
    sim = Simulation(case, arch=arch, threads=threads)
    sim.prepare()
    sim.step(SOAK_STEPS)
    sim.engine.contacts(sim.engine.state.snapshot())
    sim.close()
    return time.perf_counter() - started


def warm_cache_command(args: argparse.Namespace) -> int:
    from ..catalog import resolve_case
    from ..runtime import kernel_cache_dir

    paths = args.cases or [resolve_case(name) for name in DEFAULT_CASES]
    if len(paths) == 1:
        wall = warm_case(paths[0], arch=args.arch, threads=args.threads)
        print(f"warm-cache: {paths[0]}: {wall:.1f} s", flush=True)
    else:
        for path in paths:
            command = [sys.executable, "-m", "taichi_dem", "warm-cache", str(path), "--arch", args.arch]
            command += ["--threads", str(args.threads)] if args.threads else []
            done = subprocess.run(command, capture_output=True, text=True)
            if done.returncode != 0:
                why = (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[-1]
                raise UserError(f"warming {path} failed: {why}")
            print(next(line for line in done.stdout.splitlines() if line.startswith("warm-cache: ")), flush=True)
    print(f"warm-cache: kernels cached in {kernel_cache_dir()}")
    return 0
