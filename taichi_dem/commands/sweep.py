"""``taichi-dem sweep CASE --grid KEY=V1,V2,... [--grid ...] [--seeds N] [--set KEY=VALUE ...]``:
every combination of the grids at seeds 1..N, one run folder each, on Dask; then the
summary tables and the comparison charts across the grid (docs/cluster.md)."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import arguments
from .dask_options import add_dask_arguments, cluster_options


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="run a case over grids of parameters and seeds on Dask, then summarise",
        description="Run CASE at every combination of the --grid values (Cartesian product) and seeds 1..N, one "
                    "run folder each (OUT/<key>=<value>__.../seed<K>), as Dask tasks on a LocalCluster or a "
                    "running scheduler; runs already complete are skipped. Then write OUT/summary.csv (per grid "
                    "point the mean and std over seeds of every index at the end, the X% of S, M1, M2 and the "
                    "second-half mean vbar_p), OUT/summary_runs.csv (one row per run), print the table and draw "
                    "the comparison charts into OUT/plots/. See docs/cluster.md.")
    p.add_argument("case", type=arguments.case_source,
                   help="case file (TOML), or the name of a packaged case (taichi-dem cases lists them)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=V1,V2,...", type=arguments.override,
                   help="a case entry and its values (repeatable: the product of all grids is run)")
    p.add_argument("--seeds", type=arguments.positive_int, default=1, metavar="N", help="replicate seeds 1..N per grid point "
                   "(default 1)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   type=arguments.override,
                   help="override a case entry for every run, as for 'taichi-dem run' (repeatable)")
    p.add_argument("--out", metavar="DIR", type=arguments.output_folder, help="sweep folder (default runs/sweep-<case name>)")
    p.add_argument("--no-plots", action="store_true", help="skip the comparison charts")
    add_dask_arguments(p)
    p.set_defaults(func=sweep_command)


def sweep_command(args: argparse.Namespace) -> int:
    from ..batch.executor import execute
    from ..batch.sweep import (SWEEP_NAME, format_summary, grid_points, parse_grid, plot_sweep, summarise,
                               sweep_runs, write_summaries, write_sweep_description)

    case_path = Path(args.case)
    options = cluster_options(args)
    grids = [parse_grid(g) for g in args.grid]
    out = Path(args.out) if args.out else Path("runs") / f"sweep-{case_path.stem}"
    runs = sweep_runs(case_path, grids, args.seeds, args.overrides, out)
    points = grid_points(grids)
    started = time.perf_counter()
    print(f"sweep: {len(runs)} runs ({len(points)} grid points x {args.seeds} seeds) of {case_path} into {out}",
          flush=True)
    outcomes = execute(runs, out, options, echo=lambda m: print(m, flush=True), overwrite=args.overwrite,
                       invocation={"command": "sweep"})
    write_sweep_description(out, case_path, grids, args.seeds, args.overrides)
    print(f"wrote {out / SWEEP_NAME}")
    complete = {o.run.key for o in outcomes if o.state in ("skipped", "complete")}
    summaries, quantities = summarise(points, runs, complete)
    print()
    print(format_summary(summaries, quantities))
    print()
    for path in write_summaries(out, grids, summaries, quantities):
        print(f"wrote {path}")
    if not args.no_plots:
        for path in plot_sweep(summaries, out / "plots"):
            print(f"wrote {path}")
    failed = [o for o in outcomes if o.state == "failed"]
    print(f"sweep: {len(outcomes) - len(failed)} of {len(outcomes)} runs complete; "
          f"{time.perf_counter() - started:.1f} s elapsed")
    if failed:
        print("failed runs: " + ", ".join(f"{o.run.key} ({o.message})" for o in failed), file=sys.stderr)
        return 1
    return 0
