"""What a fresh process per run costs: the executor's choice (taichi_dem.batch.task).

For each bed, rounds alternate between
1. a fresh process per run, as a Dask task starts it: ``python -m taichi_dem.batch.task``
   (Python and Taichi start-up, kernels loaded from Taichi's offline cache, the run);
2. a warm process that has already run the same bed once, running it again through
   ``Simulation(case).run`` (what a worker running one case over and over in its own
   process would do);
3. a warm process that has run the other bed first (what a worker running the cases of
   a sweep or a study one after another in its own process would do).
Each run is on one thread and writes a fresh run folder; the figure is the wall time
per run.  The first round also fills Taichi's offline cache for each bed.

    python benchmarks/run_isolation.py [--rounds 3] [--json FILE]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "demo.toml"
BEDS = {
    "tiny (36 spheres, 0.5 s)": ["species.fine.count=30", "species.coarse.count=6", "time.soak=0.5"],
    "demo (340 spheres, 1 s)": ["time.soak=1"],
}
QUIET = ["output.renders=false", "output.plots=false"]

WARM = r"""
import json, sys, time
import taichi_dem
for overrides, out in json.loads(sys.argv[1]):
    case = taichi_dem.load_case(sys.argv[2], overrides=overrides)
    started = time.perf_counter()
    taichi_dem.Simulation(case, threads=1).run(out, progress=False)
    print("RUN_S", time.perf_counter() - started, flush=True)
"""


def fresh_run(overrides: list[str], out: Path) -> float:
    cmd = [sys.executable, "-m", "taichi_dem.batch.task", "--case", str(CASE), "--out", str(out), "--threads", "1",
           "--parent-pid", str(os.getpid())]
    for o in overrides:
        cmd += ["--set", o]
    started = time.perf_counter()
    if subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode != 0:
        raise RuntimeError(f"the run into {out} failed")
    return time.perf_counter() - started


def warm_runs(plan: list[tuple[list[str], Path]]) -> list[float]:
    """Runs each (overrides, folder) of ``plan`` in one process, in order; their times."""
    done = subprocess.run([sys.executable, "-c", WARM, json.dumps([[o, str(f)] for o, f in plan]), str(CASE)],
                          capture_output=True, text=True, check=True)
    return [float(line.split()[1]) for line in done.stdout.splitlines() if line.startswith("RUN_S ")]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--json", metavar="FILE")
    args = p.parse_args()
    results = {}
    names = list(BEDS)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k, name in enumerate(names):
            bed, other = BEDS[name] + QUIET, BEDS[names[1 - k]] + QUIET
            fresh, same, after_other = [], [], []
            for r in range(args.rounds):
                stem = tmp / f"{k}-{r}"
                fresh.append(fresh_run(bed, Path(f"{stem}-fresh")))
                same.append(warm_runs([(bed, Path(f"{stem}-a")), (bed, Path(f"{stem}-b"))])[1])
                after_other.append(warm_runs([(other, Path(f"{stem}-c")), (bed, Path(f"{stem}-d"))])[1])
            results[name] = {"fresh_process_s": fresh, "warm_process_same_bed_s": same,
                             "warm_process_after_other_bed_s": after_other}
            print(f"{name}, seconds per run (min-max of {args.rounds}): fresh process "
                  f"{min(fresh):.2f}-{max(fresh):.2f}; warm process, same bed before {min(same):.2f}-{max(same):.2f}; "
                  f"warm process, the other bed before {min(after_other):.2f}-{max(after_other):.2f}", flush=True)
    results["load_average"] = os.getloadavg()
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
