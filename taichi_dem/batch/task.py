"""One run as one Dask task: :func:`run_task` runs on a worker.

The task hands its run to the worker's **run server** (:class:`RunServer`): a process
of its own, ``python -m taichi_dem.batch.task --serve``, that runs one request after
another, each with its console output in the run's log, rather than running the case
inside the worker:

* Taichi initialises once per process (arch, precision and thread count fixed at
  ``ti.init``), so a server serves one key (:func:`server_key`: those, the package
  sources it imported and the environment that picks its kernels); a task needing
  another ends the idle servers and starts one of its own;
* a run on a server whose previous run was of the same shape takes that run's engine
  (:meth:`taichi_dem.engine.Engine.take_case`: every field zeroed, the case's numbers
  written), so it loads no kernel of the step and imports nothing again: some
  seconds a run (``benchmarks/run_isolation.py``); a run of another shape is declined
  and goes to a new server, so a server holds one engine and its kernels;
* signal handling needs a process's main thread, which a worker's task thread is not;
  a crash inside Taichi ends the server's process, not the worker.

A server lives while its runs complete, and at most SERVER_IDLE_S without a request:
after a run that did not complete (stopped, failed) it ends with that run's exit status, so a run's process ends when its run ends other
than complete, as the resume rules below need.  Where the batch's runs fill their
host's cores (``draw_in_worker``), the server does not draw: once a run is complete,
the task draws its renders and plots in the worker's own process
(:func:`draw_in_worker`), which keeps VTK and matplotlib imported from one run to the
next.  The server stops with the worker that started it: the kernel sends it SIGTERM
when the worker thread that started it ends (``PR_SET_PDEATHSIG`` on Linux; a
watchdog thread does the same when its parent process changes, and an idle server
ends when its input closes), on which a soaking run writes its checkpoint and ends
"interrupted" (a run still preparing its bed ends at once) and an idle server exits
(writing the kernels it compiled into Taichi's offline cache), so the rerun Dask
schedules elsewhere is the only one writing.  ``python -m taichi_dem.batch.task
--case ...`` (:func:`child_command`) runs one request in a process of its own.

The run is written into a fresh staging folder ``OUT/.staging/<name>.<token>/run``
beside an ``attempt.json`` (worker, host, process ids: ``child_pid`` is the server's),
and moved into its run folder with one ``rename`` when the server has replied (and the
worker has drawn it; a drawing that fails is a warning in the run's log, the run
complete): a run folder is either absent or holds one attempt's whole output, and a
complete run folder found there at that moment is never replaced.  A run whose server
is killed or stopped by a signal raises :class:`RunInterrupted`, so Dask's
``retries`` run it again; a run that fails on its own (a case error, an
unstable bed) is a failed run, reported and not retried: it would fail the same way.

**Resuming.** An attempt that ended with a checkpoint (``checkpoint.npz``: its soak
was stopped, or it ran long enough to write a periodic one) stays in the staging
folder.  The next attempt of the same run (Dask's rerun, or a later call) claims it
with one ``rename`` and continues its soak from the checkpoint
(``taichi-dem run --resume``; bit for bit the uninterrupted run), provided its process
has ended and its resolved case is this run's; otherwise the run starts again from its
beginning.  An attempt on this host whose process is still ending is waited for.
"""
from __future__ import annotations

import argparse
import json
import os
import select
import shutil
import signal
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
CHECKPOINT_NAME = "checkpoint.npz"
# How long a run's process may take to checkpoint and end after its worker is gone,
# before the watchdog ends it, and how long a new attempt waits for it.
STOP_GRACE_S = 120.0
STOPPED_CODES = (128 + signal.SIGINT, 128 + signal.SIGTERM)  # the run command's exit after a stop


# One run drawn at a time in a worker's process (draw_in_worker)
_DRAWING = threading.Lock()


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


def child_command(request: dict, staged: Path, resume: bool = False) -> list[str]:
    """``python -m taichi_dem.batch.task ...`` running ``request`` alone in a process
    of its own, writing into ``staged`` (``resume``: continuing the soak of the
    checkpoint there): the run a task hands its run server (server_request), by hand."""
    cmd = [sys.executable, "-m", "taichi_dem.batch.task", "--case", str(request["case_path"]),
           "--out", str(staged), "--parent-pid", str(os.getpid()), "--arch", request.get("arch", "cpu")]
    if resume:
        cmd.append("--resume")
    if request.get("threads"):
        cmd += ["--threads", str(request["threads"])]
    if request.get("draw_in_worker"):
        cmd.append("--no-drawing")
    for o in request["overrides"]:
        cmd += ["--set", o]
    return cmd


def server_request(request: dict, staged: Path, resume: bool, log: Path) -> dict:
    """The line a run server (serve) gets for ``request``, writing into ``staged``."""
    return {"case": str(request["case_path"]), "overrides": list(request["overrides"]), "out": str(staged),
            "resume": resume, "draw": not request.get("draw_in_worker"), "log": str(log)}


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2))
    os.replace(tmp, path)


def attempt_stem(key: str) -> str:
    return safe_name(key.replace("/", "_"))


def _process_ended(pid: int) -> bool:
    """Whether process ``pid`` of this host has ended (a zombie has)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False


def _run_state(folder: Path) -> str:
    try:
        return json.loads((folder / "run.json").read_text()).get("status", "")
    except (OSError, ValueError):
        return ""


def resumable_attempt(staging: Path, key: str, expected) -> Path | None:
    """The attempt folder of run ``key`` in ``staging`` to continue: its process has
    ended (on this host: waited for up to STOP_GRACE_S; elsewhere: its run.json says
    "interrupted"), it holds a checkpoint, and its resolved case equals
    ``expected()``; the one with the newest checkpoint, or None."""
    from .._toml import tomllib

    from ..config import load_case

    found = []
    for attempt in Path(staging).glob(f"{attempt_stem(key)}.*"):
        try:
            info = json.loads((attempt / "attempt.json").read_text())
        except (OSError, ValueError):
            continue
        run = attempt / "run"
        pid = info.get("child_pid")
        if info.get("ended"):  # a run folder the plan found interrupted and moved here
            pass
        elif info.get("host") == socket.gethostname() and pid:
            deadline = time.monotonic() + STOP_GRACE_S
            while not _process_ended(pid) and time.monotonic() < deadline:
                time.sleep(0.2)
            if not _process_ended(pid):
                continue
        elif _run_state(run) != "interrupted":
            continue
        checkpoint = run / CHECKPOINT_NAME
        if not checkpoint.is_file():
            continue
        try:
            written = load_case(tomllib.loads((run / "case.toml").read_text())).to_dict()
        except Exception:  # noqa: BLE001 - an unreadable case is not this run's
            continue
        if written == expected():
            found.append((checkpoint.stat().st_mtime, attempt))
    return max(found)[1] if found else None


def adopt_interrupted(folder: Path, staging: Path, key: str) -> Path:
    """Move the interrupted run ``folder`` (its process ended, its checkpoint kept)
    into ``staging`` as an ended attempt of run ``key``, for the task to continue."""
    attempt = Path(staging) / f"{attempt_stem(key)}.{uuid.uuid4().hex[:10]}"
    attempt.mkdir(parents=True)
    os.rename(folder, attempt / "run")
    _write_json(attempt / "attempt.json", {"key": key, "host": socket.gethostname(), "ended": True})
    return attempt


def has_checkpoint(attempt: Path) -> bool:
    return (Path(attempt) / "run" / CHECKPOINT_NAME).is_file()


def run_task(request: dict) -> dict:
    """Run one case into its run folder (see the module docstring).

    ``request``: ``key``, ``case_path``, ``overrides`` (list of ``KEY=VALUE``),
    ``folder`` (the run folder), ``staging`` (the staging root, on the same file system),
    ``log`` (the run's console output), ``threads`` (Taichi CPU threads), ``arch``,
    ``draw_in_worker`` (the server leaves its renders and plots to this process).
    Returns ``key``, ``state`` ("complete" or "failed"), ``message``, ``resumed``
    (whether it continued an earlier attempt's checkpoint), ``wall_s`` (the run on its
    server, a new server's start included, and this process's drawing of it), ``host``,
    ``worker``, ``worker_pid``, ``child_pid``, ``returncode``, ``load_average``
    (1-minute load samples on the worker's host while the run went) and ``code`` (a
    hash of the package sources the run started from).
    """
    from ..config import load_case
    from .timings import package_source_hash

    case = load_case(request["case_path"], overrides=list(request["overrides"]))
    expected = case.to_dict  # the resolved case this run must hold

    folder = Path(request["folder"])
    staging = Path(request["staging"])
    staging.mkdir(parents=True, exist_ok=True)
    token = uuid.uuid4().hex[:10]
    attempt_dir = staging / f"{attempt_stem(request['key'])}.{token}"
    earlier = resumable_attempt(staging, request["key"], expected)
    resumed = False
    if earlier is not None:
        try:
            os.rename(earlier, attempt_dir)  # claimed: no other attempt can take it now
            resumed = True
        except OSError:
            pass
    if not resumed:
        attempt_dir.mkdir()
    staged = attempt_dir / "run"
    log_path = Path(request["log"])
    log_path.parent.mkdir(parents=True, exist_ok=True)
    info = {"key": request["key"], "host": socket.gethostname(), "worker_pid": os.getpid(), "token": token,
            "code": package_source_hash(), "resumed": resumed}
    started = time.perf_counter()
    loads = []
    if not resumed:
        log_path.write_text("")
    sampled = lambda: loads.append(os.getloadavg()[0]) if hasattr(os, "getloadavg") else None  # noqa: E731

    def on_accepted(pid):
        info["child_pid"] = pid
        info["worker"] = _log_event({"event": "started", "key": request["key"], "token": token,
                                     "resumed": resumed})
        _write_json(attempt_dir / "attempt.json", info)

    key = server_key(request.get("arch", "cpu"), request.get("threads"), case.execution.precision, info["code"])
    rc, pid = RunServer.run_request(key, server_request(request, staged, resumed, log_path), on_accepted, sampled)
    if rc == 0:  # the server lives on, idle: this attempt's run has ended all the same
        _write_json(attempt_dir / "attempt.json", {**info, "ended": True})
    wall = time.perf_counter() - started
    if rc < 0 or rc in STOPPED_CODES or _run_state(staged) == "interrupted":
        raise RunInterrupted(f"{request['key']}: its process {pid} was "
                             + (f"killed by signal {-rc}" if rc < 0 else f"stopped (exit status {rc})")
                             + f"; log {log_path}")
    result = {**info, "state": "failed", "message": "", "wall_s": wall, "returncode": rc, "load_average": loads}
    if rc == 0 and folder_status(staged, expected) == COMPLETE:
        if request.get("draw_in_worker"):
            with open(log_path, "a") as log:
                try:
                    draw_in_worker(request, staged, log)
                except Exception as exc:  # the run is complete: its pictures must not lose it
                    failure = f"drawing in the worker failed: {type(exc).__name__}: {exc}"
                    print(f"taichi-dem: warning: {failure}", file=log, flush=True)
                    result["message"] = f"complete; {failure} (pictures missing or partial; see {log_path})"
            result["wall_s"] = time.perf_counter() - started
        result.update(_move_into_place(staged, folder, expected))
        if resumed and not result.get("message"):
            result["message"] = "resumed from an earlier attempt's checkpoint"
    else:
        result["message"] = f"exit status {rc}; see {log_path}"
        if staged.exists() and not folder.exists():  # keep the failed run's run.json and run.log to read
            folder.parent.mkdir(parents=True, exist_ok=True)
            os.rename(staged, folder)
    shutil.rmtree(attempt_dir, ignore_errors=True)
    return result


def draw_in_worker(request: dict, staged: Path, log) -> None:
    """Draw the finished run's renders and plots into ``staged`` here, in the worker's
    process, which keeps VTK and matplotlib imported (and their first figure's set-up
    done) for every later run it draws, where each run's own process would pay them
    again.  One drawing at a time per process (pyplot's figures are process-wide);
    warnings (a picture that failed) go to the run's console ``log``, as they do from
    its own process.  The run is complete before this: a failed picture never fails it."""
    import logging

    from ..commands.run import drawer_for
    from ..config import load_case
    from ..render.drawing import render_on_one_thread

    case = load_case(request["case_path"], overrides=list(request["overrides"]))
    render_on_one_thread()  # the other cores run other runs
    handler = logging.StreamHandler(log)
    handler.setLevel(logging.WARNING)
    logger = logging.getLogger("taichi_dem")
    with _DRAWING:
        logger.addHandler(handler)
        try:
            with drawer_for(case, second_process=False, messages=log) as drawer:
                drawer.draw(staged)
        finally:
            logger.removeHandler(handler)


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
    """Stop when the process that started us ends: SIGTERM from the kernel's
    parent-death signal on Linux, and a watchdog thread everywhere (it also covers a
    parent gone before the signal was armed).  A soaking run checkpoints and ends on
    SIGTERM; the watchdog ends the process STOP_GRACE_S later if it has not."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass

    def stop():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(STOP_GRACE_S)
        os._exit(3)

    if os.getppid() != parent_pid:
        os._exit(3)

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent_pid:
                stop()

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def serve_one(request: dict, arch: str, threads: int | None, engine=None, case=None) -> tuple[int, object]:
    """Run ``request`` (case, overrides, out, resume, draw) here: (exit status as the
    run command's, the engine to take the next run of its shape, or None).  ``case``:
    the request's case, where already loaded."""
    from ..commands.run import run_simulation, simulation_for
    from ..config import load_case
    from ..errors import Interrupted, UserError

    try:
        case = case or load_case(request["case"], overrides=list(request["overrides"]))
        out = Path(request["out"])
        simulation = simulation_for(case, out, arch, threads, request["resume"], engine)
        engine = simulation.engine
        out = run_simulation(simulation, out, progress=False, resume=request["resume"], draw=request["draw"])
    except UserError as exc:
        print(f"taichi-dem: error: {exc}", file=sys.stderr)
        return 2, None
    except Interrupted as exc:
        print(f"taichi-dem: {exc}", file=sys.stderr)
        return 128 + exc.signal_number, None
    except Exception:  # noqa: BLE001 - reported in the run's log, as an uncaught error would be
        import traceback

        traceback.print_exc()
        return 1, None
    print(f"run folder: {out}")
    return 0, engine


def _into_log(path: str):
    """Standard output and error (the file descriptors, so Taichi's own output too)
    into the log at ``path`` until the returned function is called."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)

    def restore():
        sys.stdout.flush()
        sys.stderr.flush()
        for target, fd in zip((1, 2), saved):
            os.dup2(fd, target)
            os.close(fd)
    return restore


SERVER_IDLE_S = 300.0  # an idle server ends after this long (its engine freed, its kernels cached)


def server_key(arch: str, threads: int | None, precision: str, code: str) -> tuple:
    """What a run server is fixed to: Taichi's arch, threads and precision (fixed at
    ``ti.init``), the package sources it imported (timings.package_source_hash) and
    the environment that chooses its kernels and their cache."""
    from ..runtime import CACHE_ENV, COMPILE_ENV

    return (arch, threads, precision, code,
            tuple(os.environ.get(name, "") for name in (CACHE_ENV, COMPILE_ENV, "TAICHI_DEM_LOG")))


def _request_case(request: dict):
    """The case of ``request``, or None where it does not load (serve_one loads it
    again and reports why in the run's log)."""
    from ..config import load_case

    try:
        return load_case(request["case"], overrides=list(request["overrides"]))
    except Exception:  # noqa: BLE001 - reported by serve_one
        return None


def _fits(engine, case, request: dict) -> bool:
    """Whether the engine of a server's last run takes the run of ``request``."""
    from ..commands.run import run_workers

    return engine.fits(case, case.particle_count(), workers=run_workers(case, Path(request["out"]),
                                                                          request["resume"]))


def serve(reply_fd: int, arch: str, threads: int | None) -> int:
    """The run server: one request a line on standard input (JSON: serve_one's and
    ``log``).  Each is answered on ``reply_fd`` at once, ``accepted`` or ``declined``
    (a case of another shape than the engine it holds: the server ends, so that
    another shape's run starts with a fresh process, which holds only its own
    kernels), then, accepted, run with its output in its log and answered with its
    exit status.  Runs of one shape share one engine (engine.Engine.take_case).  The
    server ends after a run that did not complete (a stop, an error), with that run's
    status, when its input closes, and after SERVER_IDLE_S without a request.
    SIGTERM (its worker's end) ends it as an exit does, so that Taichi writes the
    kernels it compiled into the offline cache, which it does only when a process
    exits; a soak under way checkpoints first (simulation.py takes the signal while
    it soaks)."""
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    reply = lambda message: os.write(reply_fd, (json.dumps(message) + "\n").encode())  # noqa: E731
    engine = None
    try:
        while select.select([sys.stdin], [], [], SERVER_IDLE_S)[0]:
            line = sys.stdin.readline()
            if not line:
                break
            request = json.loads(line)
            case = _request_case(request)
            if engine is not None and case is not None and not _fits(engine, case, request):
                reply({"declined": "another shape"})
                break
            reply({"accepted": True})
            restore = _into_log(request["log"])
            try:
                rc, engine = serve_one(request, arch, threads, engine, case)
            finally:
                restore()
            reply({"returncode": rc})
            if rc != 0:
                return rc
        return 0
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # exiting: see _exit_on_sigterm


def _exit_on_sigterm(signum, frame):
    """SIGTERM ends a server as an exit does.  A second one (the watchdog's follows its
    parent's death signal, and a stopped soak's) is ignored: raised during the exit, it
    would cut short Taichi's writing of the kernel cache."""
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    sys.exit(128 + signum)


class RunServer:
    """A run server process of this worker (serve), started by the first task that
    needs one and kept, idle, for the next task of the same key (server_key)."""

    _idle: list = []
    _lock = threading.Lock()

    def __init__(self, key: tuple):
        self.key = key
        arch, threads = key[:2]
        read, write = os.pipe()
        cmd = [sys.executable, "-m", "taichi_dem.batch.task", "--serve", "--reply-fd", str(write),
               "--parent-pid", str(os.getpid()), "--arch", arch]
        if threads:
            cmd += ["--threads", str(threads)]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, pass_fds=(write,),
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        os.close(write)
        self.replies = os.fdopen(read, "rb", buffering=0)
        self._pending = b""
        self.pid = self.proc.pid

    @classmethod
    def take(cls, key: tuple) -> "RunServer":
        """A live idle server of ``key`` (the idle servers of other keys end), else a new one."""
        with cls._lock:
            found, kept = None, []
            for server in cls._idle:
                if server.key != key or server.proc.poll() is not None:
                    server.end()
                elif found is None:
                    found = server
                else:
                    kept.append(server)
            cls._idle = kept
        return found or cls(key)

    @classmethod
    def end_idle(cls) -> None:
        """End every idle server (each exits once it reads the end of its input)."""
        with cls._lock:
            servers, cls._idle = cls._idle, []
        for server in servers:
            server.end(wait=True)

    @classmethod
    def run_request(cls, key: tuple, line: dict, on_accepted=None, waiting=None) -> tuple[int, int]:
        """Run ``line`` (server_request) on an idle server of ``key`` or a new one:
        (exit status, the server's pid); a negative status: the server was killed by
        that signal.  A server that ended before it took the request, or declined it
        (another shape), is replaced by a new one, once.  ``on_accepted(pid)``: called
        when a server has taken it; ``waiting``: every LOAD_SAMPLE_S while it runs.
        A server whose run completed goes back to the idle ones; any other ends."""
        server = cls.take(key)
        for fresh in (False, True):
            if server.offer(line, waiting):
                break
            status = server.end(wait=True)
            if fresh:
                return status, server.pid
            server = cls(key)
        if on_accepted is not None:
            on_accepted(server.pid)
        reply = server._message(waiting)
        if reply is not None and reply.get("returncode") == 0:
            with cls._lock:
                cls._idle.append(server)
            return 0, server.pid
        status = server.end(wait=True)
        return (status if reply is None else reply["returncode"]), server.pid

    def offer(self, line: dict, waiting=None) -> bool:
        """Send a request; whether the server took it."""
        try:
            self.proc.stdin.write((json.dumps(line) + "\n").encode())
            self.proc.stdin.flush()
        except OSError:
            return False  # the server has ended
        reply = self._message(waiting)
        return reply is not None and bool(reply.get("accepted"))

    def _message(self, waiting=None) -> dict | None:
        """The server's next reply line, or None when it ended first."""
        while b"\n" not in self._pending:
            if waiting is not None:
                waiting()
            if select.select([self.replies], [], [], LOAD_SAMPLE_S)[0]:
                chunk = self.replies.read(4096)
                if not chunk:
                    return None
                self._pending += chunk
        line, self._pending = self._pending.split(b"\n", 1)
        return json.loads(line)

    def end(self, wait: bool = False):
        """Close the server's input (it ends once idle); ``wait``: for its exit status."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        self.replies.close()
        if wait:
            return self.proc.wait()
        return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m taichi_dem.batch.task",
                                description="Run one case into a run folder, or serve runs one after another "
                                            "(--serve), stopping with the parent process (started by a Dask task; "
                                            "see taichi_dem.batch.task).")
    p.add_argument("--case")
    p.add_argument("--out")
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--arch", default="cpu")
    p.add_argument("--threads", type=int)
    p.add_argument("--resume", action="store_true", help="continue the soak from the folder's checkpoint")
    p.add_argument("--no-drawing", action="store_true",
                   help="leave the renders and plots to the task's worker, which draws them once this process has "
                        "ended: the host's cores are busy with other runs")
    p.add_argument("--serve", action="store_true", help="run the requests read from standard input (serve)")
    p.add_argument("--reply-fd", type=int, help="where --serve writes each run's exit status")
    p.add_argument("--parent-pid", type=int, required=True)
    args = p.parse_args(argv)
    _die_with_parent(args.parent_pid)
    if args.serve:
        return serve(args.reply_fd, args.arch, args.threads)
    if not (args.case and args.out):
        p.error("--case and --out are required without --serve")
    rc, _ = serve_one({"case": args.case, "overrides": args.overrides, "out": args.out, "resume": args.resume,
                       "draw": not args.no_drawing}, args.arch, args.threads)
    return rc


if __name__ == "__main__":
    sys.exit(main())
