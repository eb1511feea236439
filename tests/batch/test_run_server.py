"""A worker's run server (batch/task.py): runs of one shape on one server and one
engine, another shape on a fresh server (the old one declines and ends), and a
server that ended while idle replaced without losing the run."""
import os
import signal
from pathlib import Path

import pytest

from taichi_dem.batch.task import RunServer, server_key, server_request
from taichi_dem.batch.timings import package_source_hash

CASE = Path(__file__).resolve().parents[2] / "cases" / "demo.toml"
TINY = ["species.fine.count=30", "species.coarse.count=6", "time.soak=0.2", "output.renders=false",
        "output.plots=false", "execution.workers=1"]
TAKEN = "engine: an earlier run's in this process"


@pytest.fixture
def key():
    RunServer.end_idle()
    yield server_key("cpu", 1, "f64", package_source_hash())
    RunServer.end_idle()


def run(key, tmp_path: Path, name: str, extra=()) -> tuple[int, int, str]:
    """(exit status, server pid, the run's console log and run.log) of the tiny case
    with ``extra``."""
    request = {"case_path": str(CASE), "overrides": TINY + list(extra)}
    log = tmp_path / f"{name}.log"
    rc, pid = RunServer.run_request(key, server_request(request, tmp_path / name, False, log))
    run_log = tmp_path / name / "run.log"
    return rc, pid, log.read_text() + (run_log.read_text() if run_log.is_file() else "")


def test_runs_of_one_shape_share_a_server_and_another_shape_gets_a_fresh_one(key, tmp_path):
    rc, first, log = run(key, tmp_path, "a", ["seed=1"])
    assert rc == 0 and TAKEN not in log
    rc, pid, log = run(key, tmp_path, "b", ["seed=2"])
    assert rc == 0 and pid == first and TAKEN in log
    rc, other, log = run(key, tmp_path, "c", ["contact.tangential=increment"])  # another shape: declined
    assert rc == 0 and other != first and TAKEN not in log
    assert not Path(f"/proc/{first}").exists()  # the server that declined has ended
    rc, pid, log = run(key, tmp_path, "d", ["contact.tangential=increment", "seed=4"])
    assert rc == 0 and pid == other and TAKEN in log
    assert (tmp_path / "d" / "run.json").is_file()


def test_a_server_that_ended_while_idle_is_replaced(key, tmp_path):
    rc, first, _ = run(key, tmp_path, "a")
    assert rc == 0
    os.kill(first, signal.SIGTERM)  # as its worker's end would
    os.waitpid(first, 0)
    rc, pid, log = run(key, tmp_path, "b")
    assert rc == 0 and pid != first and TAKEN not in log


def test_a_failed_run_ends_its_server(key, tmp_path):
    rc, first, log = run(key, tmp_path, "bad", ["time.output_interval=-1"])
    assert rc == 2 and "error" in log
    rc, pid, _ = run(key, tmp_path, "good")
    assert rc == 0 and pid != first
