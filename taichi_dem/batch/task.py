"""One run as one Dask task: :func:`run_task` runs on a worker.

The task starts a fresh process, ``python -m taichi_dem.batch.task --case ... --out
...``, rather than running the case inside the worker:

* Taichi initialises once per process (arch, precision and thread count fixed at
  ``ti.init``), so a worker could run cases one after another in its own process only
  while they agree on these; a fresh process honours each case's
  ``execution.precision`` and runs on exactly ``threads`` threads;
* every ``Simulation`` allocates fields that Taichi does not hand back until its
  process ends, so a long-lived worker would grow with each run;
* a crash inside Taichi ends that run's process, not the worker.

The price is the start of a Python process per run (docs/cluster.md gives the measured
figure; ``benchmarks/run_isolation.py`` measures it).  The child dies with the worker
that started it (``PR_SET_PDEATHSIG`` on Linux, and a watchdog that exits when its
parent changes), so when a worker is killed its run stops too and the rerun Dask
schedules elsewhere is the only one writing.

The run is written into a fresh staging folder ``OUT/.staging/<name>.<token>/run``
beside an ``attempt.json`` (worker, host, process ids), and moved into its run folder
with one ``rename`` when the child exits: a run folder is either absent or holds one
attempt's whole output, and a complete run folder found there at that moment is never
replaced.  A child killed by a signal raises :class:`RunInterrupted`, so Dask's
``retries`` run it again; a child that fails on its own (a case error, an unstable
bed) is a failed run, reported and not retried: it would fail the same way.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

from .runs import COMPLETE, OTHER_SETTINGS, folder_status, safe_name

EVENT_TOPIC = "taichi-dem-run"
LOAD_SAMPLE_S = 5.0
STAGING_NAME = ".staging"


class RunInterrupted(RuntimeError):
    """The run's process was killed by a signal while its worker lived on."""


def _log_event(message: dict) -> str:
    """Publish ``message`` on :data:`EVENT_TOPIC` from the worker running this task;
    returns the worker's address ('' outside a worker)."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return ""
    worker.log_event(EVENT_TOPIC, {**message, "worker": worker.address})
    return worker.address


def child_command(request: dict, staged: Path) -> list[str]:
    """``python -m taichi_dem.batch.task ...`` for ``request``, writing into ``staged``."""
    cmd = [sys.executable, "-m", "taichi_dem.batch.task", "--case", str(request["case_path"]),
           "--out", str(staged), "--parent-pid", str(os.getpid()), "--arch", request.get("arch", "cpu")]
    if request.get("threads"):
        cmd += ["--threads", str(request["threads"])]
    for o in request["overrides"]:
        cmd += ["--set", o]
    return cmd


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2))
    os.replace(tmp, path)


def run_task(request: dict) -> dict:
    """Run one case into its run folder (see the module docstring).

    ``request``: ``key``, ``case_path``, ``overrides`` (list of ``KEY=VALUE``),
    ``folder`` (the run folder), ``staging`` (the staging root, on the same file system),
    ``log`` (the child's console output), ``threads`` (Taichi CPU threads), ``arch``.
    Returns ``key``, ``state`` ("complete" or "failed"), ``message``, ``wall_s``,
    ``host``, ``worker``, ``worker_pid``, ``child_pid``, ``returncode``,
    ``load_average`` (1-minute load samples on the worker's host while the run went)
    and ``code`` (a hash of the package sources the run started from).
    """
    from ..config import load_case
    from .timings import package_source_hash

    folder = Path(request["folder"])
    token = uuid.uuid4().hex[:10]
    attempt_dir = Path(request["staging"]) / f"{safe_name(request['key'].replace('/', '_'))}.{token}"
    attempt_dir.mkdir(parents=True)
    staged = attempt_dir / "run"
    log_path = Path(request["log"])
    log_path.parent.mkdir(parents=True, exist_ok=True)
    info = {"key": request["key"], "host": socket.gethostname(), "worker_pid": os.getpid(), "token": token,
            "code": package_source_hash()}
    started = time.perf_counter()
    loads = []
    with open(log_path, "w") as log:
        proc = subprocess.Popen(child_command(request, staged), stdout=log, stderr=subprocess.STDOUT,
                                env={**os.environ, "PYTHONUNBUFFERED": "1"})
        info["child_pid"] = proc.pid
        info["worker"] = _log_event({"event": "started", "key": request["key"], "token": token})
        _write_json(attempt_dir / "attempt.json", info)
        while True:
            if hasattr(os, "getloadavg"):
                loads.append(os.getloadavg()[0])
            try:
                rc = proc.wait(timeout=LOAD_SAMPLE_S)
                break
            except subprocess.TimeoutExpired:
                continue
    wall = time.perf_counter() - started
    if rc < 0:
        raise RunInterrupted(f"{request['key']}: its process {proc.pid} was killed by signal {-rc} "
                             f"(log {log_path})")
    result = {**info, "state": "failed", "message": "", "wall_s": wall, "returncode": rc, "load_average": loads}

    def expected():
        return load_case(request["case_path"], overrides=list(request["overrides"])).to_dict()

    if rc == 0 and folder_status(staged, expected) == COMPLETE:
        result.update(_move_into_place(staged, folder, expected))
    else:
        result["message"] = f"exit status {rc}; see {log_path}"
        if staged.exists() and not folder.exists():  # keep the failed run's run.json and run.log to read
            folder.parent.mkdir(parents=True, exist_ok=True)
            os.rename(staged, folder)
    shutil.rmtree(attempt_dir, ignore_errors=True)
    return result


def _move_into_place(staged: Path, folder: Path, expected) -> dict:
    """Rename the finished ``staged`` run to ``folder``.  A complete run of the same
    case already there (another attempt won) is kept and ours dropped; a complete run
    of another case is kept and ours fails; anything else there is replaced."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(3):
        try:
            os.rename(staged, folder)
            return {"state": "complete"}
        except OSError:
            if not folder.exists():
                raise
        state = folder_status(folder, expected)
        if state == COMPLETE:
            return {"state": "complete", "message": "another attempt had completed it; that one is kept"}
        if state == OTHER_SETTINGS:
            return {"state": "failed", "message": f"{folder} holds a complete run of another case; it is kept"}
        shutil.rmtree(folder, ignore_errors=True)  # an incomplete folder: ours replaces it
    return {"state": "failed", "message": f"could not move the run into {folder}"}


# ---------------------------------------------------------------- the child process
def _die_with_parent(parent_pid: int) -> None:
    """Exit when the process that started us ends: the kernel's parent-death signal on
    Linux, and a watchdog thread everywhere (it also covers a parent gone before the
    signal was armed)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            import signal

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:
        os._exit(3)

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                os._exit(3)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m taichi_dem.batch.task",
                                description="Run one case into a run folder, dying with the parent process "
                                            "(started by a Dask task; see taichi_dem.batch.task).")
    p.add_argument("--case", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--arch", default="cpu")
    p.add_argument("--threads", type=int)
    p.add_argument("--parent-pid", type=int, required=True)
    args = p.parse_args(argv)
    _die_with_parent(args.parent_pid)
    from ..config import load_case
    from ..errors import UserError
    from ..commands.run import run_case

    try:
        case = load_case(args.case, overrides=args.overrides)
        out = run_case(case, Path(args.out), arch=args.arch, threads=args.threads, progress=False)
    except UserError as exc:
        print(f"taichi-dem: error: {exc}", file=sys.stderr)
        return 2
    print(f"run folder: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
