"""Run a batch of runs on Dask: plan, submit, follow, record.

:func:`execute` takes :class:`~taichi_dem.batch.runs.BatchRun` s that write into one
output folder ``OUT`` and

1. **plans**: a complete run is skipped; a complete run of another case (its folder
   holds a run whose resolved case differs) stops the call before anything runs,
   unless ``overwrite``; an interrupted run that kept its checkpoint is moved into the
   staging folder for its task to continue; any other folder is incomplete, deleted,
   and its run starts again from the beginning;
2. **submits** one task per remaining run (:func:`taichi_dem.batch.task.run_task`),
   longest first (Dask priority = estimated sphere-steps), to a ``LocalCluster`` of
   ``jobs`` single-threaded worker processes, or to a running scheduler
   (``scheduler``); a worker that dies mid-run has its task rescheduled by Dask on
   another worker (up to ``distributed.scheduler.allowed-failures`` times), and a run
   whose process alone was killed is retried (:data:`RETRIES`);
3. **follows** the runs: a progress line (done, running, failed, waiting) each time
   one of these counts changes, a line per run started, rerun, done or failed, and the
   Dask dashboard's address when the scheduler serves one;
4. **records** each run's wall time and where it ran in ``OUT/timings.json``
   (:mod:`taichi_dem.batch.timings`).

``OUT`` must be on a file system that every worker sees (one machine, or a cluster's
shared file system).  One call at a time writes into an ``OUT``: a lock file
``OUT/.batch.lock`` refuses a second one.
"""
from __future__ import annotations

import datetime
import logging
import math
import os
import shutil
import socket
import threading
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserError
from .runs import COMPLETE, MISSING, OTHER_SETTINGS, BatchRun, safe_name
from .task import CHECKPOINT_NAME, EVENT_TOPIC, STAGING_NAME, adopt_interrupted, has_checkpoint, run_task
from .timings import read_timings, write_timings

RETRIES = 2
LOCK_NAME = ".batch.lock"
DEFAULT_DASHBOARD = ":8787"
# Dask settings of the LocalCluster: its periodic work takes from the runs beside it,
# and a task here only waits on its run's process.  Each worker's statistical profiler
# (every 10 ms) and memory monitor (0.1 s), and each process's event-loop tick (20 ms)
# and system monitor (0.5 s): measured in docs/dask-overhead.md
# (benchmarks/dask_overhead.py).
QUIET_CLUSTER = {"distributed.worker.profile.enabled": False, "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.admin.tick.interval": "1s", "distributed.admin.system-monitor.interval": "5s"}


def machine_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class ClusterOptions:
    """Where the runs go: a ``LocalCluster`` of ``jobs`` single-threaded workers
    (default one per core), or the running scheduler at ``scheduler``
    (``tcp://host:8786``).  ``dashboard``: the LocalCluster's dashboard address (None:
    none).  ``threads``: Taichi CPU threads of each run."""

    jobs: int | None = None
    scheduler: str | None = None
    dashboard: str | None = DEFAULT_DASHBOARD
    threads: int = 1

    @property
    def local_workers(self) -> int:
        """Worker processes of the LocalCluster."""
        return self.jobs or machine_cores()

    def leaves_cores_idle(self, runs: int) -> bool:
        """Whether ``runs`` runs leave a core of their host idle, which a run's second
        drawing process (render/drawing.py) could use: the LocalCluster's busy workers
        (at most one per run) times their threads below the cores; never on a running
        scheduler, whose workers are taken to fill their hosts."""
        if self.scheduler:
            return False
        return min(self.local_workers, runs) * self.threads < machine_cores()


@dataclass
class Outcome:
    """What became of one run: ``state`` is "skipped" (complete already), "complete" or
    "failed"; ``attempts`` counts the times a worker started it."""

    run: BatchRun
    state: str
    wall_s: float = math.nan
    log: Path | None = None
    message: str = ""
    worker: str = ""
    attempts: int = 0


@contextmanager
def dask_client(options: ClusterOptions, echo=print):
    """A ``distributed.Client`` on a new LocalCluster or on ``options.scheduler``; the
    LocalCluster is closed on exit, a running cluster is left running."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - a dependency of the package
        raise UserError(f"dask.distributed is not installed ({exc}); pip install 'dask[distributed]'") from None
    cluster = None
    if options.scheduler:
        try:
            client = Client(options.scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise UserError(f"cannot reach the Dask scheduler at {options.scheduler}: {exc}") from None
        workers = client.nthreads()
        echo(f"Dask: scheduler {options.scheduler}, {len(workers)} workers, "
             f"{sum(workers.values())} threads")
        if not workers:
            echo("Dask: no worker yet; the runs wait until one connects")
    else:
        import dask

        jobs = options.local_workers
        with dask.config.set(QUIET_CLUSTER):  # read as the scheduler and workers start
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=options.dashboard, silence_logs=logging.ERROR)
        client = Client(cluster)
        echo(f"Dask: LocalCluster of {jobs} single-threaded worker processes at {cluster.scheduler_address}")
    try:
        wanted = cluster is None or options.dashboard is not None
        if wanted and "dashboard" in client.scheduler_info().get("services", {}):
            import importlib.util

            if cluster is not None and importlib.util.find_spec("bokeh") is None:
                echo(f"Dask dashboard: none (pip install 'bokeh>=3.1' for one at {client.dashboard_link})")
            else:
                echo(f"Dask dashboard: {client.dashboard_link}")
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@contextmanager
def output_lock(out: Path):
    """Hold ``OUT/.batch.lock`` while a call writes into ``out``; a lock whose process
    is alive on this host refuses the call, a stale one is taken over."""
    path = out / LOCK_NAME
    me = f"{socket.gethostname()} {os.getpid()}"
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                host, pid = path.read_text().split()
                alive = host != socket.gethostname() or _pid_alive(int(pid))
            except (OSError, ValueError):
                alive = False
            if alive:
                raise UserError(f"another taichi-dem call ({path.read_text().strip()}) is writing into {out}; "
                                f"wait for it, or remove {path} if it is gone") from None
            path.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as fh:
            fh.write(me)
        break
    try:
        yield
    finally:
        path.unlink(missing_ok=True)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def plan(runs: list[BatchRun], overwrite: bool = False, echo=print,
         staging: Path | None = None) -> tuple[list[BatchRun], list[BatchRun]]:
    """(complete runs to skip, runs to do).  Deletes the folders of the runs to do, but
    moves an interrupted run that kept its checkpoint into ``staging`` for its task to
    continue; raises a UserError, deleting nothing, when a folder holds a complete run
    of another case and ``overwrite`` is false."""
    folders = [r.folder.resolve() for r in runs]
    if len(set(folders)) != len(folders):
        raise UserError("two runs of this call write into the same folder: "
                        + ", ".join(str(f) for f in folders if folders.count(f) > 1))
    states = [(run, run.status()) for run in runs]
    others = [run for run, state in states if state == OTHER_SETTINGS]
    if others and not overwrite:
        listed = ", ".join(str(r.folder) for r in others[:5]) + (" ..." if len(others) > 5 else "")
        raise UserError(f"{len(others)} run folder(s) hold complete runs of other settings: {listed}. "
                        "Give another --out, or --overwrite to replace them")
    skipped, todo = [], []
    for run, state in states:
        if state == COMPLETE:
            skipped.append(run)
            echo(f"skip {run.key}: complete in {run.folder}")
            continue
        if state == "status 'interrupted'" and staging is not None and (run.folder / CHECKPOINT_NAME).is_file():
            echo(f"resume {run.key} from its checkpoint ({state})")
            adopt_interrupted(run.folder, staging, run.key)
        elif state != MISSING:
            echo(f"{'overwrite' if state == OTHER_SETTINGS else 'rerun'} {run.key} from its start ({state})")
            shutil.rmtree(run.folder)
        todo.append(run)
    return skipped, todo


def clear_staging(out: Path) -> None:
    """Delete the staging folder's attempts, except those holding a checkpoint (a later
    attempt of their run continues them); the folder itself once empty."""
    staging = out / STAGING_NAME
    if not staging.is_dir():
        return
    for attempt in staging.iterdir():
        if not has_checkpoint(attempt):
            shutil.rmtree(attempt, ignore_errors=True)
    if not any(staging.iterdir()):
        staging.rmdir()


def _request(run: BatchRun, out: Path, options: ClusterOptions, draw_in_worker: bool) -> dict:
    """The task's request for ``run``; ``draw_in_worker``: where the call's runs fill
    their hosts' cores (not ``ClusterOptions.leaves_cores_idle``), the worker draws
    each run's renders and plots, not the run's process (batch/task.py)."""
    return {"key": run.key, "case_path": str(Path(run.case_path).resolve()), "overrides": list(run.overrides),
            "folder": str(run.folder.resolve()), "staging": str((out / STAGING_NAME).resolve()),
            "log": str((out / "logs" / run.log_name).resolve()), "threads": options.threads, "arch": "cpu",
            "draw_in_worker": draw_in_worker}


class _Followed:
    """The runs' states as the client sees them: started events from the workers
    (thread-safe: the handler runs on the client's event loop) and finished futures."""

    def __init__(self):
        self.lock = threading.Lock()
        self.running: dict[str, str] = {}   # key -> worker address
        self.attempts: dict[str, int] = {}
        self.news: list[tuple] = []
        self.done: set[str] = set()

    def on_event(self, event) -> None:
        _, msg = event
        if not isinstance(msg, dict) or msg.get("event") != "started":
            return
        with self.lock:
            key = msg["key"]
            self.attempts[key] = self.attempts.get(key, 0) + 1
            if key not in self.done:  # an event can arrive after its run's result
                self.running[key] = msg.get("worker", "")
            self.news.append(("start", key, msg.get("worker", ""), self.attempts[key], bool(msg.get("resumed"))))

    def finished(self, key: str) -> None:
        with self.lock:
            self.running.pop(key, None)
            self.done.add(key)

    def prune(self, workers: set[str]) -> list[tuple[str, str]]:
        """Forget runs whose worker left the cluster; returns (key, worker) of each."""
        with self.lock:
            lost = [(k, w) for k, w in self.running.items() if w and w not in workers]
            for k, _ in lost:
                del self.running[k]
        return lost

    def take_news(self) -> list:
        with self.lock:
            news, self.news = self.news, []
        return news


def execute(runs: list[BatchRun], out, options: ClusterOptions | None = None, echo=print,
            overwrite: bool = False, invocation: dict | None = None, on_outcome=None) -> list[Outcome]:
    """Do every incomplete run of ``runs`` on Dask (module docstring); returns one
    :class:`Outcome` per run, in the order given.  ``invocation``: extra fields of this
    call's record in ``timings.json`` (e.g. the study's groups); ``on_outcome``: called
    with each run's Outcome as soon as it is known (a skipped run's once the plan is
    made, the others' as they end), while the other runs go on."""
    options = options or ClusterOptions()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with output_lock(out):
        clear_staging(out)  # attempts of earlier calls that were killed, but those that can be continued
        skipped, todo = plan(runs, overwrite, echo, staging=out / STAGING_NAME)
        timings = read_timings(out)
        outcomes = {r.key: Outcome(r, "skipped", timings["runs"].get(r.key, {}).get("wall_s", math.nan))
                    for r in skipped}
        if on_outcome is not None:
            for outcome in outcomes.values():
                on_outcome(outcome)
        started = time.perf_counter()
        loads: list[float] = []
        workers_count = 0
        if todo:
            (out / "logs").mkdir(exist_ok=True)
            with dask_client(options, echo) as client:
                workers_count = len(client.nthreads())
                for outcome, result in _submit_and_follow(client, todo, out, options, echo):
                    outcomes[outcome.run.key] = outcome
                    if result is not None:
                        loads += result.get("load_average", [])
                        if outcome.state == "complete":
                            timings["runs"][outcome.run.key] = _run_record(outcome, result)
                            write_timings(out, timings)
                    if on_outcome is not None:
                        on_outcome(outcome)
        clear_staging(out)
        executed = [o for o in outcomes.values() if o.state != "skipped"]
        timings["invocations"].append({
            "finished": datetime.datetime.now().isoformat(timespec="seconds"),
            "elapsed_s": time.perf_counter() - started, "jobs": workers_count or options.local_workers,
            "scheduler": options.scheduler or "local", "runs_executed": len(executed),
            "runs_skipped": len(outcomes) - len(executed),
            "runs_failed": sum(1 for o in executed if o.state == "failed"),
            "retried": sum(1 for o in executed if o.attempts > 1),
            "load_average_mean": (sum(loads) / len(loads)) if loads else None,
            "load_average_max": max(loads) if loads else None,
            "cores": machine_cores(), **(invocation or {})})
        write_timings(out, timings)
    return [outcomes[r.key] for r in runs]


def _run_record(outcome: Outcome, result: dict) -> dict:
    loads = result.get("load_average") or []
    return {"wall_s": outcome.wall_s, "finished": datetime.datetime.now().isoformat(timespec="seconds"),
            "code": result.get("code"), "host": result.get("host"), "worker": result.get("worker"),
            "attempts": outcome.attempts, "resumed": bool(result.get("resumed")),
            "load_average_mean": (sum(loads) / len(loads)) if loads else None,
            "load_average_max": max(loads) if loads else None, **outcome.run.labels}


def _submit_and_follow(client, todo: list[BatchRun], out: Path, options: ClusterOptions, echo):
    """Submit every run of ``todo`` and yield (Outcome, task result or None) as each
    ends, printing the progress lines."""
    from distributed import wait

    followed = _Followed()
    client.subscribe_topic(EVENT_TOPIC, followed.on_event)
    futures = {}
    by_key = {run.key: run for run in todo}
    costs = {run.key: run.cost_estimate() for run in todo}
    in_worker = not options.leaves_cores_idle(len(todo))  # no core left for a run's second drawing process
    for run in sorted(todo, key=lambda r: -costs[r.key]):
        key = f"taichi_dem_run-{safe_name(run.key.replace('/', '_'))}-{uuid.uuid4().hex[:8]}"
        future = client.submit(run_task, _request(run, out, options, in_worker), key=key, priority=costs[run.key],
                               retries=RETRIES, pure=False)
        futures[future] = run
    remaining = set(futures)
    done_count = failed_count = 0
    last = None
    echo(f"progress: {len(todo)} runs submitted")
    try:
        while remaining:
            try:
                done, _ = wait(list(remaining), timeout=1.0, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            for kind, key, worker, attempt, resumed in followed.take_news():
                run = by_key[key]
                notes = ([f"attempt {attempt}"] if attempt > 1 else []) + (["from its checkpoint"] if resumed else [])
                echo(f"{'run ' if attempt == 1 else 'rerun'} {key} -> {run.folder} on {worker or 'a worker'}"
                     + (f" ({', '.join(notes)})" if notes else ""))
            for future in done:
                remaining.discard(future)
                run = futures[future]
                followed.finished(run.key)
                attempts = followed.attempts.get(run.key, 0)
                log = out / "logs" / run.log_name
                if future.status == "finished":
                    result = future.result()
                    outcome = Outcome(run, result["state"], result["wall_s"], log, result.get("message", ""),
                                      result.get("worker", ""), attempts)
                else:
                    result = None
                    exc = future.exception()
                    outcome = Outcome(run, "failed", math.nan, log, f"{type(exc).__name__}: {exc}", "", attempts)
                if outcome.state == "complete":
                    done_count += 1
                    echo(f"done {run.key} in {outcome.wall_s:.1f} s"
                         + (f" on {outcome.worker}" if outcome.worker else "")
                         + (f" after {attempts} attempts" if attempts > 1 else "")
                         + (f" ({outcome.message})" if outcome.message else ""))
                else:
                    failed_count += 1
                    echo(f"FAILED {run.key}: {outcome.message or 'no message'}; log {log}")
                yield outcome, result
            for key, worker in followed.prune(set(client.nthreads())):
                echo(f"worker {worker} left while running {key}; Dask reschedules the run")
            with followed.lock:
                running = len(followed.running)
            counts = (done_count, running, failed_count, len(remaining) - running)
            if counts != last:
                echo(f"progress: {counts[0]} done, {counts[1]} running, {counts[2]} failed, {counts[3]} waiting "
                     f"(of {len(todo)})")
                last = counts
    finally:
        client.unsubscribe_topic(EVENT_TOPIC)
        for future in remaining:
            future.cancel()
