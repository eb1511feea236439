"""The Dask executor on a tiny bed (36 spheres, 0.5 s of soaking): a run on the cluster
is bit for bit the run made serially in this process; a worker killed by a signal
mid-run has its run redone elsewhere with the same result; an attempt stopped mid-soak
is continued from its checkpoint; complete runs are skipped and never silently
replaced."""
import json
import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import pytest

import taichi_dem
from taichi_dem.batch.executor import LOCK_NAME, ClusterOptions, execute, output_lock, plan
from taichi_dem.batch.runs import COMPLETE, OTHER_SETTINGS, BatchRun
from taichi_dem.batch.task import STAGING_NAME, child_command, run_task
from taichi_dem.errors import UserError

CASE = Path(__file__).resolve().parents[2] / "cases" / "demo.toml"
# One worker, as on the cluster's one-thread workers: a run is bit for bit the same
# wherever it runs on a team of the same size (docs/cluster.md).
TINY = ("species.fine.count=30", "species.coarse.count=6", "time.soak=0.5", "output.renders=false",
        "output.plots=false", "seed=3", "execution.workers=1")
GUARD_S = 300.0  # failure guard only: nothing below waits for a fixed time


def tiny_run(out: Path, key: str, extra=()) -> BatchRun:
    return BatchRun(key, CASE, TINY + tuple(extra), out / key)


def compared_files(folder: Path) -> list[Path]:
    """Everything a run writes except run.json (which holds its wall time), run.log and
    a checkpoint (written when a run is stopped)."""
    return sorted(p.relative_to(folder) for p in folder.rglob("*")
                  if p.is_file() and p.name not in ("run.json", "run.log", "checkpoint.npz"))


def assert_bitwise_equal(a: Path, b: Path) -> None:
    files = compared_files(a)
    assert files == compared_files(b)
    assert any(str(f).startswith("frames/") for f in files) and Path("indices.csv") in files
    for f in files:
        assert (a / f).read_bytes() == (b / f).read_bytes(), f"{f} differs"
    meta_a, meta_b = (json.loads((x / "run.json").read_text()) for x in (a, b))
    for meta in (meta_a, meta_b):
        meta.pop("wall_time")
        meta.pop("message", None)
        meta.pop("writer")  # which process wrote it, and when
    assert meta_a == meta_b and meta_a["status"] == "complete"


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> Path:
    """The tiny case run in this process, as `taichi-dem run` does."""
    folder = tmp_path_factory.mktemp("serial") / "run"
    case = taichi_dem.load_case(CASE, overrides=list(TINY))
    taichi_dem.Simulation(case).run(folder, progress=False)
    return folder


@pytest.fixture(scope="module")
def cluster_out(tmp_path_factory) -> tuple[Path, list]:
    """The same case run by execute() on its own LocalCluster of 2 workers."""
    out = tmp_path_factory.mktemp("cluster")
    lines = []
    outcomes = execute([tiny_run(out, "tiny")], out, ClusterOptions(jobs=2, dashboard=":0"), echo=lines.append)
    return out, outcomes, lines


def test_a_run_on_the_cluster_equals_the_serial_run_bit_for_bit(serial, cluster_out):
    out, outcomes, lines = cluster_out
    assert [o.state for o in outcomes] == ["complete"]
    assert outcomes[0].attempts == 1 and outcomes[0].worker.startswith("tcp://")
    assert_bitwise_equal(serial, out / "tiny")
    assert any(line.startswith("Dask: LocalCluster of 2 single-threaded worker processes") for line in lines)
    assert "progress: 1 done, 0 running, 0 failed, 0 waiting (of 1)" in lines
    assert not (out / STAGING_NAME).exists() and not (out / LOCK_NAME).exists()
    timings = json.loads((out / "timings.json").read_text())
    assert timings["runs"]["tiny"]["wall_s"] > 0 and timings["invocations"][-1]["runs_executed"] == 1


def test_a_workers_later_run_of_one_shape_takes_the_earlier_runs_engine_bit_for_bit(serial, tmp_path,
                                                                                     monkeypatch):
    """One worker, two runs of one shape: the longer runs first (longest first), the
    second in the same run server on its engine (engine.Engine.take_case), and still
    equals the serial run bit for bit.  The server, ended with its worker, leaves its
    kernels in the kernel cache for the next call."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("TAICHI_DEM_CACHE", str(cache))
    out = tmp_path / "batch"
    longer = tiny_run(out, "longer", extra=("time.soak=0.8", "seed=4"))
    outcomes = execute([tiny_run(out, "tiny"), longer], out, ClusterOptions(jobs=1), echo=lambda m: None)
    assert [o.state for o in outcomes] == ["complete", "complete"]
    taken = "engine: an earlier run's in this process"
    assert taken not in (out / "longer" / "run.log").read_text()
    assert taken in (out / "tiny" / "run.log").read_text()
    assert_bitwise_equal(serial, out / "tiny")
    _wait_for(lambda: len(list(cache.glob("*.tic"))) > 10, "the server's kernels in the cache", 60.0)


def test_complete_runs_are_skipped_and_never_silently_replaced(cluster_out):
    out, _, _ = cluster_out
    before = (out / "tiny" / "run.json").stat().st_mtime_ns
    lines = []
    outcomes = execute([tiny_run(out, "tiny")], out, ClusterOptions(jobs=2), echo=lines.append)
    assert [o.state for o in outcomes] == ["skipped"]
    assert lines == [f"skip tiny: complete in {out / 'tiny'}"]  # no cluster was started
    other = tiny_run(out, "tiny", extra=("time.soak=0.3",))
    assert other.status() == OTHER_SETTINGS
    with pytest.raises(UserError, match="complete runs of other settings"):
        execute([other], out, ClusterOptions(jobs=2), echo=lines.append)
    assert (out / "tiny" / "run.json").stat().st_mtime_ns == before
    assert tiny_run(out, "tiny").status() == COMPLETE


def test_plan_reruns_incomplete_folders_and_overwrites_only_when_told(tmp_path, cluster_out):
    out, _, _ = cluster_out
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(out / "tiny", copy)
    other = BatchRun("copy", CASE, TINY + ("time.soak=0.3",), copy)
    skipped, todo = plan([other], overwrite=True, echo=lambda m: None)
    assert todo == [other] and not copy.exists()
    shutil.copytree(out / "tiny", copy)
    meta = json.loads((copy / "run.json").read_text())
    meta["status"] = "running"  # a run killed mid-soak
    (copy / "run.json").write_text(json.dumps(meta))
    lines = []
    skipped, todo = plan([BatchRun("copy", CASE, TINY, copy)], echo=lines.append)
    assert todo and lines == ["rerun copy from its start (status 'running')"] and not copy.exists()


def test_a_second_call_into_the_same_folder_is_refused(tmp_path):
    with output_lock(tmp_path):
        with pytest.raises(UserError, match="another taichi-dem call"):
            with output_lock(tmp_path):
                pass
    (tmp_path / LOCK_NAME).write_text(f"{socket.gethostname()} 999999999")  # its process is gone
    with output_lock(tmp_path):
        assert (tmp_path / LOCK_NAME).read_text().split()[1] == str(os.getpid())
    assert not (tmp_path / LOCK_NAME).exists()


def _wait_for(predicate, what: str, timeout: float = GUARD_S):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"gave up waiting for {what} after {timeout:.0f} s")


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"  # a zombie has ended
    except FileNotFoundError:
        return True


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="watches processes through /proc")
def test_killed_workers_and_killed_runs_are_redone(tmp_path, serial):
    """Two runs on a LocalCluster of 2 workers (reached through --scheduler's path).
    Once each run has started writing, one's worker process is killed with SIGKILL
    (Dask reschedules its task; the run's own process must die with it, mid-run), and
    the other's run process alone is killed (the task raises and Dask retries it).
    Both end complete, bit for bit the serial run."""
    import logging

    from distributed import LocalCluster

    out = tmp_path / "sweep"
    runs = [tiny_run(out, "a"), tiny_run(out, "b")]
    lines, result = [], {}
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0",
                      silence_logs=logging.CRITICAL) as cluster:
        options = ClusterOptions(scheduler=cluster.scheduler_address)

        def go():
            try:
                result["outcomes"] = execute(runs, out, options, echo=lines.append)
            except BaseException as exc:  # reported by the main thread
                result["error"] = exc

        thread = threading.Thread(target=go, daemon=True)
        thread.start()

        def started_attempt(skip=()):
            for attempt in (out / STAGING_NAME).glob("*/attempt.json"):
                info = json.loads(attempt.read_text())
                if info["key"] not in skip and (attempt.parent / "run" / "run.json").is_file():
                    return {**info, "folder": attempt.parent / "run"}  # the run is writing its folder
            return None

        victim = _wait_for(started_attempt, "a run to start writing")
        os.kill(victim["worker_pid"], signal.SIGKILL)
        _wait_for(lambda: _gone(victim["child_pid"]), "the killed worker's run process to end", 60.0)
        # it stopped with its worker, mid-run, rather than finishing as an orphan
        log = victim["folder"] / "run.log"
        assert json.loads((victim["folder"] / "run.json").read_text())["status"] == "interrupted", (
            victim, log.read_text()[-3000:] if log.is_file() else "no run.log")

        other = _wait_for(lambda: started_attempt(skip=(victim["key"],)), "the other run to start writing")
        os.kill(other["child_pid"], signal.SIGKILL)
        thread.join(GUARD_S)
        assert not thread.is_alive(), "the batch did not finish"
    assert "error" not in result, result.get("error")
    outcomes = {o.run.key: o for o in result["outcomes"]}
    assert all(o.state == "complete" for o in outcomes.values()), "\n".join(lines)
    assert outcomes[victim["key"]].attempts == 2 and outcomes[victim["key"]].worker != victim["worker"]
    assert outcomes[other["key"]].attempts == 2
    for key in (victim["key"], other["key"]):
        assert any(line.startswith(f"rerun {key}") and "(attempt 2)" in line for line in lines), "\n".join(lines)
    for key in ("a", "b"):
        assert_bitwise_equal(serial, out / key)
    assert not (out / STAGING_NAME).exists()
    timings = json.loads((out / "timings.json").read_text())
    assert timings["runs"][victim["key"]]["attempts"] == 2 and timings["invocations"][-1]["retried"] == 2
    assert timings["invocations"][-1]["scheduler"] == cluster.scheduler_address


def test_an_interrupted_run_is_continued_from_its_checkpoint(tmp_path):
    """A run stopped by SIGTERM mid-soak (as when its worker goes) keeps its checkpoint;
    the plan adopts its folder and the next attempt continues it, bit for bit the
    uninterrupted run."""
    long = TINY + ("time.soak=40",)
    reference = tmp_path / "reference"
    taichi_dem.Simulation(taichi_dem.load_case(CASE, overrides=list(long))).run(reference, progress=False)
    out = tmp_path / "out"
    run = BatchRun("long", CASE, long, out / "long")
    request = {"key": run.key, "case_path": str(CASE), "overrides": list(long), "folder": str(run.folder),
               "staging": str(out / STAGING_NAME), "log": str(out / "logs" / "long.log"), "threads": None}
    run.folder.parent.mkdir(parents=True)
    proc = subprocess.Popen(child_command(request, run.folder), stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        _wait_for(lambda: (run.folder / "indices.csv").is_file()
                  and len((run.folder / "indices.csv").read_text().splitlines()) >= 4, "the soak to be under way")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(GUARD_S) == 128 + signal.SIGTERM
    finally:
        proc.kill()
    assert json.loads((run.folder / "run.json").read_text())["status"] == "interrupted"
    assert (run.folder / "checkpoint.npz").is_file()

    lines = []
    skipped, todo = plan([run], echo=lines.append, staging=out / STAGING_NAME)
    assert todo == [run] and lines == ["resume long from its checkpoint (status 'interrupted')"]
    assert not run.folder.exists() and len(list((out / STAGING_NAME).glob("long.*/run/checkpoint.npz"))) == 1
    result = run_task(request)
    assert result["state"] == "complete" and result["resumed"], result
    assert "resumed from the checkpoint" in (run.folder / "run.log").read_text()
    assert_bitwise_equal(reference, run.folder)
    assert not list((out / STAGING_NAME).iterdir())
