"""The study, whole: `taichi-dem reproduce` from start to finish, against a baseline.

Each row is one call of `python -m taichi_dem reproduce --seeds N --jobs J` on every
case of the study's matrix, into an empty study folder with an empty kernel cache
(`TAICHI_DEM_CACHE`), as on a machine that has never run the study: every shape's
kernels are compiled by the runs that need them.  The rows of one call of this
script run one after another on this machine, so a change of load hits both; the
ratio is the baseline's wall time over this checkout's.

- wall: the whole command (Dask's start, every run, the figures);
- runs: how many runs the call made (a code that runs a case that is another case's
  simulation once, docs/study.md, makes fewer for the same cases), the sum of their
  wall times (timings.json: each on one core, process start to end), and of their
  soaking loops alone (each run.json's `wall_time`);
- kernels: the files the call left in the kernel cache (one per compiled kernel);
- load: the 1-minute load average before and after, and its mean over the runs;
- per run (the last table): each run's wall and soaking time in both codes and their
  ratio, medians over the repeats, so that the cases that gain less show (a case's
  two runs are made at different times even side by side, so a drift of the host's
  speed enters a run's ratio where it leaves the whole calls' alone).

Two runs share the machine at a time, and which two differs from call to call: one call
per code does not resolve a tenth of the soaking loops' sum (docs/notes/2026-12-21-shared-kernels.md).
`--repeats N` makes N calls per code, alternating the codes (this checkout first in odd
repeats, last in even ones), and gives each repeat's ratio and their median;
`--side-by-side` runs a repeat's calls at the same time instead, each on `--jobs`
workers (1 on a 2-core machine: one core each), so that the host's changes of speed,
which on a shared VM reach 1.3-1.5x within minutes, hit both codes alike; each call's
wall time is then about its runs' sum, and the ratio of the runs' sums estimates the
ratio of the `--jobs 2` calls, whose wall time the sum over two workers sets.  A call
that ends first runs again, untimed, until the other has ended (`keep_busy`; rows with
`kept_busy`), so that the slower call does not run its end alone, faster than beside a
run (about 8 % on this machine: docs/notes/2026-12-22-listing-within-reach.md); rows
without ``kept_busy`` (every repeat saved by 2026-12-22) ran without it.
`--group` and `--soak` time a part of the study (each checkout's own case files, with
`time.soak` set), short enough to repeat; such a call prints its comparison and saves
it in benchmarks/results/study_part.json, leaving this page to the whole study.

    python benchmarks/study_bench.py [--seeds 1] [--jobs 2] [--baseline CHECKOUT ...]
                                    [--repeats N] [--group NAME ...] [--soak SECONDS]
                                    # writes docs/study-benchmarks.md
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# the docstring's paragraphs as Markdown, a checkout's environment and commit, as that page takes them
from startup_bench import _unwrapped, checkout_env, commit_of

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "study-benchmarks.md"
RESULTS = ROOT / "benchmarks" / "results" / "study.json"
PART_RESULTS = RESULTS.with_name("study_part.json")  # a call with --group or --soak


def shortened_cases(checkout: Path, folder: Path, soak: float) -> Path:
    """``checkout``'s case files copied into ``folder`` with ``time.soak = soak``."""
    folder.mkdir(parents=True)
    for case in sorted((checkout / "cases").glob("*.toml")):
        text, count = re.subn(r"(?m)^soak\s*=.*$", f"soak = {soak!r}", case.read_text())
        if count != 1:
            raise RuntimeError(f"{case}: expected one 'soak =' line, found {count}")
        (folder / case.name).write_text(text)
    return folder


def reproduce_command(checkout: Path, work: Path, seeds: int, jobs: int, groups=(), soak: float | None = None,
                      extra=()) -> tuple[list[str], dict]:
    """(command, environment) of one call of the study (or of its ``groups``, soaking
    ``soak`` s where given, with the further arguments ``extra``) in ``checkout`` (its
    .venv's Python where it has one, else this interpreter with the checkout first on
    the path), cold kernel cache ``work``/cache, into ``work``/study."""
    cache, out = work / "cache", work / "study"
    python = checkout / ".venv" / "bin" / "python"
    own_python = python.is_file() and checkout != ROOT
    if not own_python:
        python = Path(sys.executable)
    env = checkout_env(checkout, cache, on_path=not own_python)
    env.pop("TAICHI_DEM_COMPILE", None)  # the kernels a user compiles
    command = [str(python), "-m", "taichi_dem", "reproduce", "--seeds", str(seeds), "--jobs", str(jobs),
               "--out", str(out)]
    helped = subprocess.run([str(python), "-m", "taichi_dem", "reproduce", "--help"], cwd=checkout, env=env,
                            capture_output=True, text=True).stdout
    if "--dashboard" in helped:  # a checkout that runs the study on Dask
        command += ["--dashboard", "none"]
    for group in groups:
        command += ["--group", group]
    if soak is not None:
        command += ["--cases", str(shortened_cases(checkout, work / "cases", soak))]
    command += list(extra)
    return command, env


def keep_busy(checkout: Path, work: Path, seeds: int, jobs: int, groups, soak, stop) -> None:
    """Until ``stop`` (a threading.Event) is set, keep the host as busy as ``checkout``'s
    call kept it: the same call again and again into fresh folders under ``work``, not
    timed; the one running when ``stop`` is set is ended."""
    round_ = 0
    while not stop.is_set():
        round_ += 1
        folder = work / f"busy-{round_}"
        folder.mkdir()
        command, env = reproduce_command(checkout, folder, seeds, jobs, groups, soak)
        process = subprocess.Popen(command, cwd=checkout, env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, start_new_session=True)
        while process.poll() is None and not stop.wait(1.0):
            pass
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()


def reproduce(checkout: Path, work: Path, seeds: int, jobs: int, groups=(), soak: float | None = None,
              extra=()) -> dict:
    """One call of the study (reproduce_command), timed, and what it left: see the
    module docstring."""
    cache, out = work / "cache", work / "study"
    command, env = reproduce_command(checkout, work, seeds, jobs, groups, soak, extra)
    before = os.getloadavg()[0]
    started = time.perf_counter()
    done = subprocess.run(command, cwd=checkout, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - started
    if done.returncode != 0 and not (out / "timings.json").is_file():
        raise RuntimeError(f"{checkout}: reproduce failed:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}")
    if done.returncode != 0:  # some runs failed: the row says how many, and their time is not in its sums
        print(f"{checkout}: reproduce exited {done.returncode}:\n{done.stderr[-2000:]}", file=sys.stderr)
    timings = json.loads((out / "timings.json").read_text())
    if not timings.get("invocations"):  # the call died before it recorded itself
        raise RuntimeError(f"{checkout}: reproduce ended without its record:\n{done.stderr[-3000:]}")
    runs = timings["runs"]  # the complete runs
    per_run = {key: {"wall_s": r["wall_s"],
                     "soak_s": json.loads((out / key / "run.json").read_text()).get("wall_time", 0.0)}
               for key, r in runs.items()}
    soak_s = sum(r["soak_s"] for r in per_run.values())
    call = timings["invocations"][-1]
    return {"checkout": checkout.name, "commit": commit_of(checkout), "wall_s": wall, "runs": len(runs),
            "runs_s": sum(r["wall_s"] for r in runs.values()), "soak_s": soak_s,
            "kernels": len(list(cache.glob("*.tic"))), "load_before": before, "load_after": os.getloadavg()[0],
            "load_mean": call.get("load_average_mean"), "load_max": call.get("load_average_max"),
            "failed": call.get("runs_failed"), "exit": done.returncode, "per_run": per_run}


def measure(seeds: int, jobs: int, baselines: list[Path], repeats: int = 1, groups=(),
            soak: float | None = None, side_by_side: bool = False) -> dict:
    """The rows of every call; ``side_by_side``: a repeat's calls run at the same time
    (each on its ``jobs`` workers), so that a change of the machine's speed hits them
    alike, where one after the other it may not, and a call that has ended runs again,
    untimed, until every call of its repeat has (keep_busy): the calls still running
    share the host with it as they did, not run faster alone (a soaking step of this
    machine is about 8 % faster without a second run beside it:
    docs/notes/2026-12-22-listing-within-reach.md)."""
    import threading
    from concurrent.futures import ThreadPoolExecutor

    rows = []
    codes = list(enumerate([("this checkout", ROOT)] + [("baseline", b) for b in baselines]))
    with tempfile.TemporaryDirectory() as tmp:
        for repeat in range(1, repeats + 1):
            ended, lock, everyone_ended = [0], threading.Lock(), threading.Event()

            def call(code, label, checkout):
                work = Path(tmp) / f"{repeat}-{code}"
                work.mkdir()
                try:
                    row = {"label": label, "code": code, "repeat": repeat, "kept_busy": side_by_side,
                           **reproduce(checkout, work, seeds, jobs, groups, soak)}
                finally:  # a failed call counts as ended: the others must not wait for it
                    with lock:
                        ended[0] += 1
                        if ended[0] == len(codes):
                            everyone_ended.set()
                print(row, flush=True)
                if side_by_side:
                    keep_busy(checkout, work, seeds, jobs, groups, soak, everyone_ended)
                return row

            order = codes if repeat % 2 else codes[::-1]
            if side_by_side:
                with ThreadPoolExecutor(len(order)) as pool:
                    rows += list(pool.map(lambda c: call(c[0], *c[1]), order))
            else:
                rows += [call(code, *code_of) for code, code_of in order]
    from taichi_dem.commands.bench import machine  # one description of the machine

    return {"machine": machine(), "seeds": seeds, "jobs": jobs, "repeats": repeats, "groups": list(groups),
            "soak": soak, "side_by_side": side_by_side, "rows": rows}


def _compared(base: dict, ours: dict) -> bool:
    """Both calls did the same selection of cases with every run they started complete
    (their run counts may differ: a code runs a shared case once, docs/study.md)."""
    return all(r["runs"] > 0 and not r.get("failed") and not r.get("exit") for r in (base, ours))


def _comparison(base: dict, ours: dict) -> str:
    """One repeat's comparison of a baseline's call with this checkout's."""
    if not _compared(base, ours):
        return (f"not compared, its call completed {base['runs']} runs ({base.get('failed') or 0} failed) and this "
                f"checkout's {ours['runs']} ({ours.get('failed') or 0} failed; exit status {base.get('exit', 0)} / "
                f"{ours.get('exit', 0)})")
    return (f"the whole call {base['wall_s']:.0f} s -> {ours['wall_s']:.0f} s, "
            f"{base['wall_s'] / ours['wall_s']:.2f}x faster; the runs' sum {base['runs_s']:.0f} -> "
            f"{ours['runs_s']:.0f} s ({base['runs_s'] / ours['runs_s']:.2f}x), of which soaking "
            f"{base['soak_s']:.0f} -> {ours['soak_s']:.0f} s ({base['soak_s'] / ours['soak_s']:.2f}x) and the rest "
            f"(start-up, compilation, preparation, outputs, renders, plots) {base['runs_s'] - base['soak_s']:.0f} -> "
            f"{ours['runs_s'] - ours['soak_s']:.0f} s; kernels compiled {base['kernels']} -> {ours['kernels']}")


def case_table(rows: list[dict]) -> list[str]:
    """Per run, over the repeats whose rows keep their runs (``per_run``), the medians
    of this checkout's and the first baseline's run and soaking times and of their
    ratios (baseline over this checkout), slowest baseline run first; a run one code
    did not make (docs/study.md: a case that is another's simulation) is left out."""
    kept = {(r.get("code"), r.get("repeat", 1)): r for r in rows if r.get("per_run")}
    repeats = sorted(rep for code, rep in kept if code == 0 and (1, rep) in kept)
    if not repeats:
        return []
    pairs = [(kept[(0, rep)]["per_run"], kept[(1, rep)]["per_run"]) for rep in repeats]
    med = statistics.median

    def of(which, key, field):  # which: 0 this checkout, 1 the baseline
        return med(pair[which][key][field] for pair in pairs)

    def ratio(key, field):
        return med(theirs[key][field] / max(mine[key][field], 1e-9) for mine, theirs in pairs)

    keys = [k for k in pairs[0][0] if all(k in mine and k in theirs for mine, theirs in pairs)]
    keys.sort(key=lambda k: -of(1, k, "wall_s"))
    name = kept[(1, repeats[0])]["checkout"]
    table = [f"Per run, medians over the repeat(s) {', '.join(map(str, repeats))}:", "",
             f"| run | this checkout: run / soak (s) | {name}: run / soak (s) | ratio of runs / of soaks |",
             "|---|---|---|---|"]
    for key in keys:
        table.append(f"| {key} | {of(0, key, 'wall_s'):.1f} / {of(0, key, 'soak_s'):.1f} | "
                     f"{of(1, key, 'wall_s'):.1f} / {of(1, key, 'soak_s'):.1f} | "
                     f"{ratio(key, 'wall_s'):.2f} / {ratio(key, 'soak_s'):.2f} |")
    return table


def comparisons(rows: list[dict]) -> list[str]:
    """The lines comparing each baseline with this checkout: per repeat, and their
    median where several repeats compare."""
    def code(r):  # rows saved before repeats: this checkout first, then the baselines in order
        return r.get("code", rows.index(r))

    lines = []
    ours = {r.get("repeat", 1): r for r in rows if code(r) == 0}
    for index in sorted({code(r) for r in rows} - {0}):
        pairs = [(b, ours[b.get("repeat", 1)]) for b in rows if code(b) == index]
        name = pairs[0][0]["checkout"]
        for base, mine in pairs:
            where = f" (repeat {base.get('repeat', 1)})" if len(pairs) > 1 else ""
            lines.append(f"- Against {name}{where}: {_comparison(base, mine)}.")
        compared = [(b, m) for b, m in pairs if _compared(b, m)]
        if len(compared) > 1:
            walls = [b["wall_s"] / m["wall_s"] for b, m in compared]
            soaks = [b["soak_s"] / m["soak_s"] for b, m in compared]
            lines.append(f"- Against {name}, median of {len(compared)} repeats: the whole call "
                         f"{statistics.median(walls):.2f}x faster ({', '.join(f'{w:.2f}' for w in walls)}), "
                         f"the soaking loops' sum {statistics.median(soaks):.2f}x "
                         f"({', '.join(f'{w:.2f}' for w in soaks)}).")
    return lines


def write_doc(data: dict, path: Path = DOC) -> None:
    rows = data["rows"]
    table = ["| repeat | code | wall (s) | runs | sum of runs (s) | of it soaking (s) | kernels compiled | "
             "load before / after | load over the runs (mean / max) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        code = f"{r['checkout']}, {r['commit']}" if r.get("commit") else r["checkout"]
        runs = f"{r['runs']}" + (f" ({r['failed']} failed)" if r.get("failed") else "")
        table.append(f"| {r.get('repeat', 1)} | {r['label']} ({code}) | {r['wall_s']:.0f} | {runs} | "
                     f"{r['runs_s']:.0f} | {r['soak_s']:.0f} | {r['kernels']} | "
                     f"{r['load_before']:.2f} / {r['load_after']:.2f} | {r['load_mean']:.2f} / {r['load_max']:.2f} |")
    lines = comparisons(rows)
    runs = case_table(rows)
    path.write_text(
        "## The study, whole\n\n"
        "Regenerate with `python benchmarks/study_bench.py [--seeds 1] [--jobs 2] [--baseline CHECKOUT ...]` "
        "(benchmarks/results/study.json; `--from-json` rewrites this page from it). "
        + " ".join(__doc__.split("\n\n")[1].split()) + "\n\n" + _unwrapped(__doc__.split("\n\n")[2]) + "\n\n"
        + " ".join(__doc__.split("\n\n")[3].split()) + "\n\n"
        f"Machine: {data['machine']}; {data['seeds']} seed(s) per case, {data['jobs']} runs at a time per call"
        + ("; the calls of a repeat side by side (`--side-by-side`), at the same time" if data.get("side_by_side")
           else "") + f"; {_scope(data)}.\n\n"
        + "\n".join(table) + "\n\n" + "\n".join(lines) + ("\n" if lines else "")
        + ("\n" + "\n".join(runs) + "\n" if runs else "")
        + "\nThe kernels are compiled per shape of case, not per case (docs/case-file.md, \"Which entries "
        "compile kernels\").\n")
    print(f"wrote {path}")


def _scope(data: dict) -> str:
    groups = data.get("groups") or []
    what = f"the groups {', '.join(groups)}" if groups else "every case of the study"
    soak = data.get("soak")
    return what + (f", soaking {soak:g} s" if soak is not None else ", soaking as their case files say")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--baseline", type=Path, action="append", default=[],
                    help="another checkout of taichi_dem to time the same way (repeatable)")
    ap.add_argument("--repeats", type=int, default=1, help="calls per code, the codes alternating")
    ap.add_argument("--group", action="append", default=[], help="a case group only (repeatable; default all)")
    ap.add_argument("--soak", type=float, help="soaking time of every case (s; default the case files')")
    ap.add_argument("--side-by-side", action="store_true",
                    help="run the codes' calls of a repeat at the same time (give --jobs so that their workers "
                         "together fill the cores, e.g. --jobs 1 on two cores)")
    ap.add_argument("--from-json", action="store_true", help="rewrite the page from the saved results")
    args = ap.parse_args(argv)
    if args.from_json:
        data = json.loads(RESULTS.read_text())
    else:
        data = measure(args.seeds, args.jobs, [b.resolve() for b in args.baseline], args.repeats, args.group,
                       args.soak, args.side_by_side)
        if args.group or args.soak is not None:  # a part of the study: not the page's whole study
            PART_RESULTS.write_text(json.dumps(data, indent=2))
            print(f"{_scope(data)}:\n" + "\n".join(comparisons(data["rows"]) + [""] + case_table(data["rows"]))
                  + f"\nsaved {PART_RESULTS}")
            return 0
        RESULTS.write_text(json.dumps(data, indent=2))
    write_doc(data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
