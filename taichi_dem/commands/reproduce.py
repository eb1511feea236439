"""``taichi-dem reproduce``: run the study's case groups and draw their figures.

    taichi-dem reproduce [--group NAME ...] [--seeds N] [--jobs J | --scheduler ADDRESS] [--quick]
                         [--precision f32|f64] [--out DIR] [--report]

Runs every case of the chosen groups (default all) at seeds 1..N (default 3), each in
``OUT/<case>/seed<K>/``, as Dask tasks (a LocalCluster of J single-threaded workers,
or a running scheduler), skipping runs already complete and rerunning incomplete ones
from their start; writes the figures of each group to ``OUT/figures/<group>/`` as soon
as all of its runs have ended (:class:`GroupFigures`);
with ``--report`` also copies them to ``renders/study/``, renders the bed gallery
into ``renders/`` and regenerates ``REPRODUCTION.md``.  See docs/study.md.
"""
from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from .. import arguments
from ..errors import UserError
from .dask_options import add_dask_arguments, cluster_options

DEFAULT_SEEDS = 3


def register(subparsers) -> None:
    from ..config import PRECISIONS
    from ..study.matrix import GROUP_NAMES, STUDY_PRECISION

    p = subparsers.add_parser(
        "reproduce", help="run the whole study (or a group of it) and draw its figures",
        description="Run the study's cases (its case matrix: docs/study.md) at seeds 1..N, one run folder each, "
                    "as Dask tasks, skipping runs already complete (an incomplete run continues from its "
                    "checkpoint where it has one, else restarts), then "
                    "draw each group's figures (mean over seeds with a band); --report also regenerates "
                    "REPRODUCTION.md. See docs/study.md and docs/cluster.md.")
    p.add_argument("--group", action="append", choices=GROUP_NAMES, metavar="NAME",
                   help=f"a case group: {', '.join(GROUP_NAMES)} (repeatable; default all)")
    p.add_argument("--seeds", type=arguments.positive_int, default=DEFAULT_SEEDS, metavar="N",
                   help=f"replicate seeds 1..N per case (default {DEFAULT_SEEDS})")
    add_dask_arguments(p)
    p.add_argument("--quick", action="store_true",
                   help="quick variant: a quarter of the spheres in a quarter of the cross-section (same bed "
                        "height) and 5 s of soaking; default --out runs/study-quick")
    p.add_argument("--precision", choices=PRECISIONS, default=STUDY_PRECISION,
                   help=f"floating-point precision of every run (default {STUDY_PRECISION}: it moves the study's "
                        "numbers about as much as a change of seed does, and is faster; docs/study.md, "
                        "\"Precision\")")
    p.add_argument("--out", metavar="DIR", type=arguments.output_folder, help="study folder (default runs/study, or runs/study-quick)")
    p.add_argument("--report", action="store_true",
                   help="also copy the figures to renders/study/, render the gallery into renders/ and "
                        "regenerate REPRODUCTION.md")
    p.add_argument("--cases", metavar="DIR", help="folder of the case files (default: the repository's cases/)")
    # Internal: a smaller quick variant for the tests, and where --report writes.
    p.add_argument("--quick-divisor", type=arguments.positive_real, default=None, help=argparse.SUPPRESS)
    p.add_argument("--quick-soak", type=arguments.positive_real, default=None, help=argparse.SUPPRESS)
    p.add_argument("--report-root", default=".", help=argparse.SUPPRESS)
    p.add_argument("--no-gallery", action="store_true", help=argparse.SUPPRESS)
    p.set_defaults(func=reproduce_command)


def reproduce_command(args: argparse.Namespace) -> int:
    from ..study.matrix import GROUP_NAMES, QuickSettings, cases_by_group
    from ..study.runner import default_cases_dir, distinct_runs, make_jobs, read_timings, run_jobs

    options = cluster_options(args)
    quick = None
    if args.quick or args.quick_divisor or args.quick_soak:
        defaults = QuickSettings()
        quick = QuickSettings(count_divisor=args.quick_divisor or defaults.count_divisor,
                              soak=args.quick_soak if args.quick_soak is not None else defaults.soak)
        if quick.count_divisor < 1 or quick.soak <= 0:
            raise UserError("the quick variant needs a count divisor >= 1 and a soak > 0 s")
    out = Path(args.out) if args.out else Path("runs") / ("study-quick" if quick else "study")
    cases_dir = Path(args.cases) if args.cases else default_cases_dir()
    groups = [g for g in GROUP_NAMES if g in (args.group or GROUP_NAMES)]
    by_group = cases_by_group()
    jobs = {g: make_jobs(by_group[g], args.seeds, out, cases_dir, quick, args.precision) for g in groups}
    all_jobs = distinct_runs([j for g in groups for j in jobs[g]])  # a shared run runs once
    missing = sorted({j.case_path.name for j in all_jobs if not j.case_path.is_file()})
    if missing:
        raise UserError(f"{cases_dir} lacks {', '.join(missing)}; write the case files with "
                        f"'python -m taichi_dem.study.matrix --write {cases_dir}'")
    started = time.perf_counter()
    where = f"on the scheduler {args.scheduler}" if args.scheduler else f"{args.jobs or 'one per core'} at a time"
    print(f"reproduce: {len(all_jobs)} runs ({args.seeds} seeds per case) in {len(groups)} groups "
          f"({', '.join(groups)}), {where}, in {args.precision}, into {out}" + (" [quick]" if quick else ""),
          flush=True)
    drawn = GroupFigures(groups, by_group, jobs, out)
    outcomes = run_jobs(all_jobs, out, options, echo=lambda m: print(m, flush=True), overwrite=args.overwrite,
                        on_ended=drawn.run_ended)
    failed = [o for o in outcomes if o.state == "failed"]
    results, figures = drawn.finish()
    if args.report:
        from ..study.report import copy_figures, write_report

        root = Path(args.report_root)
        copied = copy_figures(figures, root / "renders" / "study")
        if not args.no_gallery:
            _gallery(results, root / "renders")
        command = "taichi-dem reproduce " + " ".join(shlex.quote(a) for a in _command_args(args))
        path = write_report(root / "REPRODUCTION.md", results, copied, read_timings(out), command.strip(),
                            quick is not None, args.seeds, root, args.precision)
        print(f"report {path}")
    print(f"reproduce: {len(outcomes) - len(failed)} of {len(outcomes)} runs complete; "
          f"{time.perf_counter() - started:.1f} s elapsed")
    if failed:
        print("failed runs: " + ", ".join(f"{o.job.key} ({o.message}; log {o.log})" for o in failed),
              file=sys.stderr)
        return 1
    return 0


class GroupFigures:
    """Each group's figures (``OUT/figures/<group>/``), drawn as soon as every run of
    the group has ended, while the other groups' runs go on, so that the end of the
    call waits only for the groups whose runs end last.  A group whose drawing fails
    then is drawn again by :meth:`finish`, where a failure stops the call as it would
    after the runs: an error in a figure never stops the runs."""

    def __init__(self, groups: list[str], by_group: dict, jobs: dict, out: Path):
        self.groups, self.by_group, self.jobs, self.out = groups, by_group, jobs, out
        self.waiting = {g: {j.key for j in jobs[g]} for g in groups}
        self.drawn: dict[str, tuple] = {}  # group -> (its GroupResult, its figure paths)
        self.failed: set[str] = set()  # groups left to finish()

    def run_ended(self, key: str) -> None:
        for g, keys in self.waiting.items():
            keys.discard(key)
            if not keys and g not in self.drawn and g not in self.failed:
                try:
                    self._draw(g)
                except Exception as exc:  # noqa: BLE001 - drawn again, and reported, after the runs
                    self.failed.add(g)
                    print(f"reproduce: the {g} figures failed ({exc}); drawing them again after the runs",
                          file=sys.stderr, flush=True)

    def finish(self) -> tuple[list, dict]:
        """Draw the groups not drawn yet; returns the groups' results (in order) and
        their figure paths by group."""
        for g in self.groups:
            if g not in self.drawn:
                self._draw(g)
        return [self.drawn[g][0] for g in self.groups], {g: self.drawn[g][1] for g in self.groups}

    def _draw(self, g: str) -> None:
        from ..study.figures import group_figures
        from ..study.results import load_group

        result = load_group(g, self.by_group[g], self.jobs[g])
        paths = group_figures(result, self.out / "figures" / g)
        for p in paths:
            print(f"figure {p}", flush=True)
        self.drawn[g] = (result, paths)


def _command_args(args) -> list[str]:
    out = []
    for g in args.group or []:
        out += ["--group", g]
    if args.seeds != DEFAULT_SEEDS:
        out += ["--seeds", str(args.seeds)]
    if args.jobs:
        out += ["--jobs", str(args.jobs)]
    if args.scheduler:
        out += ["--scheduler", args.scheduler]
    if args.quick:
        out.append("--quick")
    out += ["--precision", args.precision]  # always: the default may change, the report's runs do not
    if args.out:
        out += ["--out", str(args.out)]
    if args.report:
        out.append("--report")
    return out


GALLERY_CASES = ("mixed_sr2", "layered_sr2")


def _gallery(results, renders_dir: Path) -> None:
    """The bed gallery (initial and swollen) of the SR 2 mixed and layered beds, seed 1."""
    from ..render.gallery import render_gallery

    paths = [c.folder_of(1) for result in results for c in result.cases
             if c.name in GALLERY_CASES and 1 in c.seeds]
    if not paths:
        return
    from ..study.report import MAX_FIGURE_BYTES, _shrink_png

    try:
        for p in render_gallery(paths, renders_dir):
            if p.stat().st_size > MAX_FIGURE_BYTES:
                _shrink_png(p)  # keep the committed pictures small
            print(f"gallery {p}")
    except UserError as exc:
        print(f"gallery skipped: {exc}", file=sys.stderr)
