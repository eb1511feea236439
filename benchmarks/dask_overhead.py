"""What Dask's own processes take from the runs beside them.

A LocalCluster of two one-thread workers, as `reproduce --jobs 2` starts on this
machine, each running one task that only waits (as a batch task waits on its run's
process): the CPU each process uses over a window, as a share of one core, with
Dask's default settings, with each setting of `taichi_dem.batch.executor.QUIET_CLUSTER`
alone, and with all of them.  The configurations alternate within each repeat, so a
change of load hits them alike; the 1-minute load average is given before each.

    python benchmarks/dask_overhead.py [--repeats 2] [--window 20]   # writes docs/dask-overhead.md
    python benchmarks/dask_overhead.py --from-json   # rewrites it from benchmarks/results/dask_overhead.json
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "dask-overhead.md"
RESULTS = ROOT / "benchmarks" / "results" / "dask_overhead.json"


def _cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def shares(config: dict, window: float) -> dict:
    """CPU share of one core (%) of each worker and of this process (the client, the
    scheduler and the workers' nannies)."""
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set(config):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    with cluster, Client(cluster) as client:
        workers = sorted(client.run(os.getpid).values())
        tasks = [client.submit(time.sleep, window + 5, pure=False) for _ in workers]
        time.sleep(2.5)
        pids = workers + [os.getpid()]
        before, started = [_cpu_seconds(p) for p in pids], time.perf_counter()
        time.sleep(window)
        after, elapsed = [_cpu_seconds(p) for p in pids], time.perf_counter() - started
        client.gather(tasks)
    share = [100 * (b - a) / elapsed for a, b in zip(before, after)]
    return {"workers": share[:-1], "scheduler": share[-1]}


def measure(repeats: int, window: float) -> dict:
    from taichi_dem.batch.executor import QUIET_CLUSTER
    from taichi_dem.commands.bench import machine  # one description of the machine

    configs = [("Dask's defaults", {})] + [(f"`{key}` = {value}", {key: value}) for key, value in QUIET_CLUSTER.items()]
    configs.append(("`QUIET_CLUSTER` (all of the above)", dict(QUIET_CLUSTER)))
    rows = []
    for repeat in range(1, repeats + 1):
        for label, config in configs:
            rows.append({"repeat": repeat, "settings": label, "load": os.getloadavg()[0], **shares(config, window)})
            print(rows[-1], flush=True)
    return {"machine": machine(), "window_s": window, "rows": rows}


def write_doc(data: dict, path: Path = DOC) -> None:
    table = ["| repeat | settings | load before | worker 1 (% of a core) | worker 2 | client, scheduler and nannies | in all |",
             "|---|---|---|---|---|---|---|"]
    for r in data["rows"]:
        total = sum(r["workers"]) + r["scheduler"]
        table.append(f"| {r['repeat']} | {r['settings']} | {r['load']:.2f} | {r['workers'][0]:.1f} | "
                     f"{r['workers'][1]:.1f} | {r['scheduler']:.1f} | {total:.1f} |")
    path.write_text(
        "## What Dask's own processes take\n\n"
        "Regenerate with `python benchmarks/dask_overhead.py [--repeats 2] [--window 20]` "
        "(benchmarks/results/dask_overhead.json; `--from-json` rewrites this page from it). "
        + " ".join(__doc__.split("\n\n")[1].split()) + f" Each figure is measured over {data['window_s']:g} s.\n\n"
        f"Machine: {data['machine']}.\n\n" + "\n".join(table) + "\n\n"
        "The LocalCluster of `reproduce` and `sweep` runs with `QUIET_CLUSTER` (docs/cluster.md, "
        "\"What the cluster itself takes\").\n")
    print(f"wrote {path}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--window", type=float, default=20.0, help="seconds measured per configuration")
    ap.add_argument("--from-json", action="store_true", help="rewrite the page from the saved results")
    args = ap.parse_args(argv)
    if args.from_json:
        data = json.loads(RESULTS.read_text())
    else:
        data = measure(args.repeats, args.window)
        RESULTS.write_text(json.dumps(data, indent=2))
    write_doc(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
