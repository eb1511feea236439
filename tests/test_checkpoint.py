"""Checkpoints and resume (checkpoint.py, Simulation.run(resume=True), taichi-dem run
--resume): a real ``taichi-dem run`` process is stopped (SIGKILL at some launch after
a checkpoint, or SIGINT / SIGTERM), resumed with --resume, and its final frame and
tables compared bit for bit with an uninterrupted run of the same case."""
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import taichi_dem
from builders import generated_case
from taichi_dem.io.run_folder import read_csv
from taichi_dem.io.vtk_series import read_frame, read_pvd

TABLES = ("diagnostics.csv", "indices.csv")
WAIT_LIMIT = 300.0  # s: a guard against a hung process, never a pass condition


def case_file(folder: Path, checkpoint_interval: float) -> Path:
    case = generated_case(counts=(40, 6), soak=4.0, output=0.1)
    case["output"]["checkpoint_interval"] = checkpoint_interval
    case["execution"] = {"workers": 1}  # the runs compared bit for bit have one team size whatever the load
    path = folder / "case.toml"
    path.write_text(tomli_w.dumps(case))
    return path


def start(case: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "taichi_dem", "run", str(case), "--out", str(out),
                             "--no-progress", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(process: subprocess.Popen) -> tuple[int, str]:
    _, err = process.communicate(timeout=WAIT_LIMIT)
    return process.returncode, err


def wait_for_checkpoints(out: Path, count: int, process: subprocess.Popen) -> None:
    """Until run.log records ``count`` checkpoints (or the process ends: a failure)."""
    deadline = time.monotonic() + WAIT_LIMIT
    log = out / "run.log"
    while time.monotonic() < deadline:
        if log.is_file() and log.read_text().count("checkpoint at soaking time") >= count:
            return
        assert process.poll() is None, f"the run ended before its checkpoint {count}: {process.stderr.read()}"
        time.sleep(0.02)
    raise AssertionError("no checkpoint within the wait limit")


def assert_same_run(a: Path, b: Path) -> None:
    for table in TABLES:
        assert (a / table).read_bytes() == (b / table).read_bytes(), table
    frames_a, frames_b = read_pvd(a / "particles.pvd"), read_pvd(b / "particles.pvd")
    assert [t for t, _ in frames_a] == [t for t, _ in frames_b]
    last_a, last_b = read_frame(frames_a[-1][1]), read_frame(frames_b[-1][1])
    for key in last_a:
        np.testing.assert_array_equal(last_a[key], last_b[key], err_msg=key)
    assert frames_a[-1][1].read_bytes() == frames_b[-1][1].read_bytes()
    assert json.loads((b / "run.json").read_text())["status"] == "complete"


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference")
    case = case_file(folder, checkpoint_interval=0.05)
    code, err = finish(start(case, folder / "run"))
    assert code == 0, err
    return case, folder / "run"


@pytest.mark.parametrize("stop", ["SIGKILL", "SIGTERM", "SIGINT"])
def test_a_stopped_run_resumes_to_the_uninterrupted_result_bit_for_bit(uninterrupted, tmp_path, stop):
    case, reference = uninterrupted
    out = tmp_path / "run"
    process = start(case, out)
    wait_for_checkpoints(out, random.Random(stop).randint(1, 3), process)
    process.send_signal(getattr(signal, stop))
    code, err = finish(process)
    meta = json.loads((out / "run.json").read_text())
    if stop == "SIGKILL":
        assert code == -signal.SIGKILL and meta["status"] == "running"
        from taichi_dem.io.run_folder import RunFolder

        folder = RunFolder(out, warn=False)  # the killed process could not say so: its pid is gone
        assert folder.status == "stale" and "--resume" in folder.status_note
    else:
        assert code == 128 + getattr(signal, stop), err
        assert meta["status"] == "interrupted" and meta["signal"] == stop, (meta, err)
        assert "--resume" in err and "Traceback" not in err
    rows = len(read_csv(out / "diagnostics.csv")["t"])
    assert 0 < rows < len(read_csv(reference / "diagnostics.csv")["t"])  # stopped mid-soak
    code, err = finish(start(case, out, "--resume"))
    assert code == 0, err
    assert_same_run(reference, out)


def test_resume_refuses_another_case_naming_the_keys(uninterrupted, tmp_path):
    case, reference = uninterrupted
    out = tmp_path / "run"
    process = start(case, out, "--set", "output.checkpoint_interval=0")
    wait_for_frames(out, process)
    process.send_signal(signal.SIGTERM)
    assert finish(process)[0] == 128 + signal.SIGTERM
    code, err = finish(start(case, out, "--resume", "--set", "seed=4", "--set", "time.soak=2.5"))
    assert code == 2 and "Traceback" not in err
    assert "seed" in err and "time.soak" in err


def wait_for_frames(out: Path, process: subprocess.Popen, rows: int = 2) -> None:
    deadline = time.monotonic() + WAIT_LIMIT
    while time.monotonic() < deadline:
        table = out / "diagnostics.csv"
        if table.is_file() and table.read_text().count("\n") > rows:
            return
        assert process.poll() is None, process.stderr.read()
        time.sleep(0.02)
    raise AssertionError("no frames within the wait limit")


def test_resume_and_overwrite_are_refused_where_they_do_not_apply(uninterrupted, tmp_path):
    from taichi_dem.cli import main

    case, reference = uninterrupted
    assert main(["run", str(case), "--out", str(reference), "--resume"]) == 2  # complete: nothing to resume
    assert main(["run", str(case), "--out", str(tmp_path / "none"), "--resume"]) == 2  # no run there
    assert main(["run", str(case), "--out", str(reference), "--resume", "--overwrite"]) == 2


def test_readers_warn_on_an_incomplete_run(uninterrupted, tmp_path, capsys):
    from taichi_dem.io.run_folder import RunFolder

    _, reference = uninterrupted
    assert RunFolder(reference).status == "complete"
    assert capsys.readouterr().err == ""
    meta = json.loads((reference / "run.json").read_text())
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "run.json").write_text(json.dumps({**meta, "status": "interrupted", "message": "stopped by SIGTERM"}))
    assert RunFolder(copy).status == "interrupted"
    assert "incomplete run (interrupted: stopped by SIGTERM)" in capsys.readouterr().err
    live = {**meta, "status": "running", "writer": {**meta["writer"], "pid": os.getpid()}}
    (copy / "run.json").write_text(json.dumps(live))
    assert RunFolder(copy, warn=False).status == "running"  # this process is alive


def test_a_resume_keeps_the_team_of_its_checkpoint_where_the_case_leaves_it_to_the_idle_cores(tmp_path, monkeypatch):
    import taichi_dem
    from taichi_dem import checkpoint, simulation
    from taichi_dem.commands import run as run_command

    sim = taichi_dem.Simulation(taichi_dem.load_case(generated_case(counts=(20, 4))))
    assert checkpoint.written_workers(tmp_path) == 0  # none written yet
    checkpoint.write(tmp_path, sim.engine, {"workers": 2})
    assert checkpoint.written_workers(tmp_path) == 2
    checkpoint.write(tmp_path, sim.engine, {})  # a checkpoint from before teams
    assert checkpoint.written_workers(tmp_path) == 1
    sim.close()

    built = []

    class Built:
        def __init__(self, case, **kwargs):
            self.case = case
            built.append(kwargs["workers"])

        def run(self, out, **kwargs):
            return out

    monkeypatch.setattr(simulation, "Simulation", Built)
    monkeypatch.setattr(checkpoint, "written_workers", lambda folder: 2)
    quiet = {"output": {"renders": False, "plots": False}}
    for workers, resume, expected in ((0, True, 2), (0, False, 0), (1, True, 0)):
        case = taichi_dem.load_case({**generated_case(counts=(20, 4)), **quiet, "execution": {"workers": workers}})
        run_command.run_case(case, tmp_path, resume=resume)
        assert built[-1] == expected, (workers, resume)


def signal_once_run_json_is_first_written(monkeypatch) -> None:
    """SIGTERM this process the moment a run's status writer has first written run.json."""
    from taichi_dem.io import writers

    written = writers.RunStatusWriter.__init__

    def write_then_signal(self, *args, **kwargs):
        written(self, *args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(writers.RunStatusWriter, "__init__", write_then_signal)


def interrupted_tiny_run(out: Path) -> dict:
    """Run a tiny case into ``out``, which a signal stops; its run.json."""
    from taichi_dem.errors import Interrupted

    sim = taichi_dem.Simulation(taichi_dem.load_case(generated_case(counts=(20, 4))))
    try:
        with pytest.raises(Interrupted, match="SIGTERM while preparing the bed"):
            sim.run(out, progress=False)
    finally:
        sim.close()
    return json.loads((out / "run.json").read_text())


def test_a_signal_just_after_run_json_is_first_written_still_marks_the_run_interrupted(tmp_path, monkeypatch):
    """The handlers are in place before run.json first says "running" (as when a
    scheduler kills a run the moment its folder appears), so no stop leaves it saying so."""
    signal_once_run_json_is_first_written(monkeypatch)
    before = signal.getsignal(signal.SIGTERM)
    meta = interrupted_tiny_run(tmp_path / "run")
    assert meta["status"] == "interrupted" and meta["signal"] == "SIGTERM"
    assert signal.getsignal(signal.SIGTERM) is before  # the handlers were put back


def test_a_second_signal_while_the_first_stop_is_marked_leaves_the_run_marked_interrupted(tmp_path, monkeypatch):
    """A batch task's run gets its parent's death signal and, a moment later, its
    watchdog's SIGTERM; the second must not cut short the write of "interrupted"."""
    from taichi_dem.io import writers

    signal_once_run_json_is_first_written(monkeypatch)
    finished = writers.RunStatusWriter.finish

    def signal_again_then_finish(self, status, **fields):
        if status == "interrupted":
            os.kill(os.getpid(), signal.SIGTERM)
        finished(self, status, **fields)

    monkeypatch.setattr(writers.RunStatusWriter, "finish", signal_again_then_finish)
    assert interrupted_tiny_run(tmp_path / "run")["status"] == "interrupted"


def test_a_checkpoint_of_the_older_formats_restores_every_field(tmp_path):
    """Format 1 (lists at their full capacity) and format 2 as written before the
    shared sizes (per-sphere rows for the case's spheres, lists of the case's capacity)
    both restore into the padded engine, field for field."""
    from taichi_dem import checkpoint

    sim = taichi_dem.Simulation(taichi_dem.load_case(generated_case(counts=(40, 6))))
    sim.step(40)
    engine = sim.engine
    expected = {name: field.to_numpy() for name, field in checkpoint.device_fields(engine).items()}
    checkpoint.write(tmp_path, engine, {"note": "test"})
    arrays, host = checkpoint.read(tmp_path)
    assert host["format"] == checkpoint.FORMAT
    counts = arrays[checkpoint.LIST_COUNT]
    assert len(counts) == engine.state.count < engine.state.slots  # the spare slots are not stored
    full_capacity = {name: checkpoint._expand(arrays[name + checkpoint.LISTED], counts,
                                              np.zeros((len(counts), engine.capacity)))
                     for name in checkpoint.LISTS}
    format_1 = {k: v for k, v in arrays.items() if not k.endswith(checkpoint.LISTED)} | full_capacity
    for stored in (arrays, format_1):
        engine.forget_spheres()
        checkpoint.restore(engine, stored)
        for name, field in checkpoint.device_fields(engine).items():
            got, want = field.to_numpy(), expected[name]
            if checkpoint._per_sphere(field, engine.state):  # the spare slots are never read
                got, want = got[:engine.state.count], want[:engine.state.count]
            if name in checkpoint.LISTS:  # nor the entries past a list's count
                listed = checkpoint._listed(counts, got.shape[1])
                got, want = got[listed], want[listed]
            np.testing.assert_array_equal(got, want, err_msg=name)
    sim.close()


def test_resume_refuses_a_checkpoint_of_another_grid_layout(tmp_path):
    """The automatic layout is the code's choice, not the case's: a checkpoint names
    the layout it was written on, and a run that would resume it on another refuses,
    naming the option that picks one, rather than going on not bit for bit."""
    from taichi_dem import checkpoint
    from taichi_dem.errors import UserError

    case = taichi_dem.load_case(generated_case(counts=(40, 6), soak=0.2, output=0.1,
                                               execution={"workers": 1}))
    sim = taichi_dem.Simulation(case)
    sim.prepare()
    assert sim.engine.grid_layout == "dense"
    checkpoint.write(tmp_path, sim.engine, {**sim.checkpoint_host_state(), "grid_layout": "hashed"})
    with pytest.raises(UserError, match=r"grid_layout hashed, this run has dense.*contact\.grid"):
        sim._resume_from(tmp_path)
    checkpoint.write(tmp_path, sim.engine, sim.checkpoint_host_state())
    sim._resume_from(tmp_path)  # its own layout: resumed
    sim.close()
