"""``OUT/timings.json``: each run's wall time and where it ran, and each call's elapsed
time and machine load.

    {"runs": {KEY: {"wall_s", "finished", "code", "host", "worker", "load_average_mean",
                    "load_average_max", ...labels}},
     "invocations": [{"finished", "elapsed_s", "jobs", "scheduler", "runs_executed",
                      "runs_skipped", "runs_failed", "retried", "load_average_mean",
                      "load_average_max", "cores", ...}]}

The load is the 1-minute load average of each worker's host, sampled every 5 s while
its run went: a load above that host's cores means other work shared them and the wall
times are inflated.  ``code`` hashes the package's Python sources when the run started:
runs with different hashes ran different code.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..io.run_folder import write_json_atomic

TIMINGS_NAME = "timings.json"


def package_source_hash() -> str:
    """A short hash of the package's Python sources now: runs that started with
    different hashes ran different code (e.g. an engine edited while a study ran)."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:12]


def read_timings(out: Path) -> dict:
    path = Path(out) / TIMINGS_NAME
    if path.is_file():
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            pass
    return {"runs": {}, "invocations": []}


def write_timings(out: Path, timings: dict) -> None:
    write_json_atomic(Path(out) / TIMINGS_NAME, timings)
