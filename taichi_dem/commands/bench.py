"""``taichi-dem bench``: engine speed, with each configuration in its own process
(Taichi's arch and thread count are fixed per process)."""
from __future__ import annotations

import json
import platform
import subprocess
import sys
from pathlib import Path

from .. import arguments
from ..config import PRECISIONS
from ..runtime import ARCHES

DEFAULT_BEDS = ["sr2", "sr2:10000", "sr2:100000"]


def register(subparsers) -> None:
    p = subparsers.add_parser("bench", help="benchmark the engine: particle-steps/s and the split of a step",
                              description="Time soaking steps of prepared beds and split a step into contact "
                                          "detection, forces and integration. Prints a table; --json saves it.")
    p.add_argument("--bed", action="append", type=arguments.bench_bed,
                   help="sr2, sr2:N (the SR 2 mixture scaled to N spheres), lattice:N or a case (file or "
                        "packaged name), e.g. mixed_sr4 (repeatable; default sr2, sr2:10000, sr2:100000)")
    p.add_argument("--steps", type=arguments.non_negative_int, default=0,
                   help="steps per bed (default, or 0: about 3e7 particle-steps)")
    p.add_argument("--mode", default="auto", choices=["auto", "fused", "parallel"])
    p.add_argument("--threads", type=arguments.thread_count, action="append",
                   help="CPU threads (repeatable, default 1 and 2, as far as the machine has cores)")
    p.add_argument("--precision", action="append", choices=PRECISIONS,
                   help="floating-point precision (repeatable, default f64); each bed runs every "
                        "precision back to back, so their ratio is measured in one run")
    p.add_argument("--arch", default="cpu", choices=ARCHES)
    p.add_argument("--json", metavar="FILE", type=arguments.output_file, help="write the results as JSON")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   type=arguments.override,
                   help="override a case entry of every bed, e.g. --set contact.skin_fraction=1")
    p.add_argument("--single", action="store_true", help=argparse_suppress())
    p.set_defaults(func=bench_command)


def argparse_suppress():
    import argparse

    return argparse.SUPPRESS


def _steps_for(bed: str, steps: int) -> int:
    if steps:
        return steps
    n = 2247 if bed.endswith(".toml") or ":" not in bed else int(bed.split(":")[1])  # case files: study beds
    return max(50, min(5000, int(3e7 / n)))


def machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def bench_command(args) -> int:
    from ..benchmark import TABLE_HEADER, format_row, main_single

    if args.single:
        args.bed = args.bed[0]
        args.threads = args.threads[0] if args.threads else None
        return main_single(args)
    beds = args.bed or DEFAULT_BEDS
    # Off the CPU a thread count means nothing: one run per bed and precision.
    threads = args.threads or (sorted({1, min(2, arguments.usable_cores())}) if args.arch == "cpu" else [None])
    results = []
    print(f"machine: {machine()}")
    print(TABLE_HEADER)
    precisions = args.precision or ["f64"]
    for bed in beds:
        for t in threads:
            for precision in precisions:
                cmd = [sys.executable, "-m", "taichi_dem.cli", "bench", "--single", "--bed", bed, "--steps",
                       str(_steps_for(bed, args.steps)), "--mode", args.mode, "--arch", args.arch]
                cmd += ["--threads", str(t)] if t is not None else []
                cmd += [f"--set={o}" for o in args.overrides]
                if args.precision:
                    cmd.append(f"--set=execution.precision={precision}")
                done = subprocess.run(cmd, capture_output=True, text=True)
                if done.returncode != 0:
                    why = done.stderr.strip().splitlines()[-1] if done.stderr else done.returncode
                    print(f"| {bed} | failed: {why} |")
                    continue
                result = json.loads(done.stdout.strip().splitlines()[-1])
                result["threads"] = t
                results.append(result)
                print(format_row(result), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "results": results}, indent=2))
    return 0
