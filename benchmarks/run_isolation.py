"""What a run costs a batch worker beside its soak: a fresh process per run against
the worker's run server (taichi_dem.batch.task).

Two beds of one shape (the study's `mixed_sr2` and `mixed_sr3`, `time.soak` cut short,
renders and plots off, one thread, kernels already in a kernel cache of this script's
own) run in rounds; each round runs
1. each bed in a fresh process, ``python -m taichi_dem.batch.task --case ...``: Python's
   and Taichi's start-up, the kernels loaded from the cache, the run (the run alone in
   a process, as `child_command` starts it);
2. both beds twice, alternating, on one run server (``RunServer``, as a task hands it
   its run): the first run of a server loads the kernels, each later one takes the
   engine of the run before (engine.Engine.take_case).
The figure is each run's wall time as its task sees it (request to reply), and the
run's soaking loop (run.json's ``wall_time``) beside it, so that the part a server
saves (the rest) is read from one script run.  Prints a table; ``--json`` saves it.

    python benchmarks/run_isolation.py [--rounds 3] [--soak 1] [--json FILE]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
BEDS = ("mixed_sr2", "mixed_sr3")
QUIET = ["output.renders=false", "output.plots=false", "execution.precision=f32"]


def request(bed: str, soak: float) -> dict:
    from taichi_dem.catalog import resolve_case

    return {"key": bed, "case_path": str(resolve_case(bed)), "overrides": QUIET + [f"time.soak={soak}", "seed=1"],
            "draw_in_worker": True}


def soak_seconds(folder: Path) -> float:
    return json.loads((folder / "run.json").read_text())["wall_time"]


def fresh_run(req: dict, out: Path) -> tuple[float, float]:
    from taichi_dem.batch.task import child_command

    started = time.perf_counter()
    done = subprocess.run(child_command({**req, "threads": 1}, out), stdout=subprocess.DEVNULL,
                          stderr=subprocess.STDOUT)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise RuntimeError(f"the run into {out} failed")
    return wall, soak_seconds(out)


def server_runs(plan: list[tuple[dict, Path]]) -> list[tuple[float, float]]:
    """Each (request, folder) of ``plan`` on one new run server, in order."""
    from taichi_dem.batch.task import RunServer, server_key, server_request
    from taichi_dem.batch.timings import package_source_hash

    key = server_key("cpu", 1, "f32", package_source_hash())
    RunServer.end_idle()
    times = []
    try:
        for req, out in plan:
            log = out.with_suffix(".log")
            started = time.perf_counter()
            rc, _ = RunServer.run_request(key, server_request(req, out, False, log))
            if rc != 0:
                raise RuntimeError(f"the run into {out} failed; see {log}")
            times.append((time.perf_counter() - started, soak_seconds(out)))
    finally:
        RunServer.end_idle()
    return times


def spread(values: list[float]) -> str:
    return f"{statistics.median(values):.2f} ({min(values):.2f}-{max(values):.2f})"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--soak", type=float, default=1.0, help="soaking time of each run (s)")
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args()
    reqs = [request(bed, args.soak) for bed in BEDS]
    rows = {"fresh process": [], "run server, its first run": [], "run server, a later run": []}
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ["TAICHI_DEM_CACHE"] = str(tmp / "cache")
        os.environ.pop("TAICHI_DEM_COMPILE", None)  # the kernels a user compiles
        fresh_run(reqs[0], tmp / "warm-up")  # fills the kernel cache
        for r in range(args.rounds):
            for k, req in enumerate(reqs):
                rows["fresh process"].append(fresh_run(req, tmp / f"fresh-{r}-{k}"))
            served = server_runs([(reqs[k % 2], tmp / f"server-{r}-{k}") for k in range(4)])
            rows["run server, its first run"].append(served[0])
            rows["run server, a later run"].extend(served[1:])
            loads.append(os.getloadavg()[0])
    print(f"{len(BEDS)} beds of one shape ({', '.join(BEDS)}), {args.soak:g} s of soaking, f32, one thread, "
          f"renders and plots off, warm kernel cache; seconds per run, median (min-max), {args.rounds} rounds; "
          f"1-minute load average {min(loads):.2f}-{max(loads):.2f}")
    print("| run | runs | whole run | soaking loop | the rest |")
    print("|---|---|---|---|---|")
    results = {"beds": list(BEDS), "soak_s": args.soak, "rounds": args.rounds, "load_average": loads, "rows": {}}
    for name, times in rows.items():
        walls, soaks = [w for w, _ in times], [s for _, s in times]
        rest = [w - s for w, s in times]
        print(f"| {name} | {len(times)} | {spread(walls)} | {spread(soaks)} | {spread(rest)} |")
        results["rows"][name] = {"wall_s": walls, "soak_s": soaks}
    saved = statistics.median([w - s for w, s in rows["fresh process"]]) - statistics.median(
        [w - s for w, s in rows["run server, a later run"]])
    print(f"a later run on a server saves {saved:.2f} s of the rest (medians)")
    results["saved_per_run_s"] = saved
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
