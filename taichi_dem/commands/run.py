"""``taichi-dem run CASE [--out DIR] [--set KEY=VALUE ...]``: prepare, soak, write."""
from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run a case file: prepare the bed, swell it, write the run folder",
                              description="Prepare the bed of a case (generation and settling), soak it, and "
                                          "write a run folder (ParaView series, CSV tables, renders, plots).")
    p.add_argument("case", help="case file (TOML), e.g. cases/mixed_sr2.toml")
    p.add_argument("--out", metavar="DIR", help="run folder (default runs/<case name>/)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case entry by dotted key, e.g. --set time.soak=2 (repeatable)")
    p.add_argument("--arch", default="cpu", help="Taichi arch: cpu (default), gpu, cuda, vulkan")
    p.add_argument("--threads", type=int, help="CPU threads (default: all cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    from ..config import load_case
    from ..simulation import Simulation

    case = load_case(args.case, overrides=args.overrides)
    sim = Simulation(case, arch=args.arch, threads=args.threads)
    out = sim.run(args.out, progress=False if args.no_progress else None)
    print(f"run folder: {out}")
    return 0
