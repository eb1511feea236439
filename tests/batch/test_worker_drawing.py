"""A batch whose runs fill their host's cores leaves each run's renders and plots to the
run's worker (batch/task.py, ``draw_in_worker``): the run's process draws nothing, the
worker draws the pictures the run's own process would have drawn, into the staged
folder before it is moved into place, and a picture that fails there is a warning in
the run's console log, the run complete."""
import io
import shutil
from pathlib import Path

import pytest

from taichi_dem.batch import task

CASE = Path(__file__).resolve().parents[2] / "cases" / "demo.toml"
TINY = ["species.fine.count=30", "species.coarse.count=6", "time.soak=0.5", "seed=3", "execution.workers=1",
        "output.renders=true", "output.plots=true"]
PICTURES = {"images/initial.png", "images/final.png", "images/initial_final.png", "plots/indices.png",
            "plots/indices.pdf", "plots/bed.png", "plots/bed.pdf", "plots/diagnostics.png", "plots/diagnostics.pdf"}


def pictures(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.suffix in (".png", ".pdf")}


def request(out: Path, key: str, in_worker: bool) -> dict:
    return {"key": key, "case_path": str(CASE), "overrides": TINY, "folder": str(out / key),
            "staging": str(out / task.STAGING_NAME), "log": str(out / "logs" / f"{key}.log"), "threads": 1,
            "arch": "cpu", "draw_in_worker": in_worker}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The tiny case run as a task twice in this process (standing for a worker): drawn
    by the run's process, and left to the worker; what the staged folder held when the
    worker began drawing."""
    out = tmp_path_factory.mktemp("drawing")
    before = {}
    real = task.draw_in_worker

    def spy(req, staged, log):
        before["pictures"] = pictures(staged)
        before["moved"] = Path(req["folder"]).exists()
        real(req, staged, log)

    results = {"process": task.run_task(request(out, "process", False))}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(task, "draw_in_worker", spy)
        results["worker"] = task.run_task(request(out, "worker", True))
    return out, results, before


def test_the_worker_draws_what_the_runs_own_process_draws(runs):
    out, results, _ = runs
    assert [r["state"] for r in results.values()] == ["complete", "complete"]
    assert pictures(out / "process") == pictures(out / "worker") == PICTURES
    for name in PICTURES:
        a, b = (out / key / name for key in ("process", "worker"))
        if name.endswith(".png"):
            assert a.read_bytes() == b.read_bytes(), name
        else:  # a PDF names the time it was written
            assert a.stat().st_size == b.stat().st_size, name


def test_the_runs_process_leaves_the_drawing_to_the_worker(runs, tmp_path):
    out, _, before = runs
    assert before == {"pictures": set(), "moved": False}  # drawn in the staged folder, then moved
    for key, in_worker in (("worker", True), ("process", False)):
        assert task.server_request(request(out, key, in_worker), tmp_path, False, tmp_path / "log")["draw"] is not in_worker
        assert ("--no-drawing" in task.child_command(request(out, key, in_worker), tmp_path)) is in_worker
    assert not (out / task.STAGING_NAME).exists() or not any((out / task.STAGING_NAME).iterdir())


def test_a_picture_that_fails_in_the_worker_is_a_warning_in_the_runs_log(runs, tmp_path, monkeypatch):
    import taichi_dem.render.plots as plots

    out, _, _ = runs
    folder = tmp_path / "run"
    shutil.copytree(out / "worker", folder)
    for name in PICTURES:
        (folder / name).unlink()

    def broken(*args, **kwargs):
        raise RuntimeError("no charts today")

    monkeypatch.setattr(plots, "plot_run", broken)
    log = io.StringIO()
    task.draw_in_worker(request(out, "worker", True), folder, log)
    assert "taichi-dem: warning: plot_run failed: no charts today" in log.getvalue()
    assert pictures(folder) == {name for name in PICTURES if name.startswith("images/")}


def test_a_drawing_that_fails_in_the_worker_still_moves_the_run_into_place(tmp_path, monkeypatch):
    """Not only a picture: the whole drawing failing (here its Drawer) leaves the run
    complete and in place, without pictures, the failure a warning in its log; the
    task does not fail (Dask would run the whole run again)."""
    import taichi_dem.commands.run as run_command

    def broken(*args, **kwargs):
        raise RuntimeError("no drawing today")

    monkeypatch.setattr(run_command, "drawer_for", broken)
    result = task.run_task(request(tmp_path, "broken", True))
    assert result["state"] == "complete", result
    assert (tmp_path / "broken" / "run.json").is_file()
    assert pictures(tmp_path / "broken") == set()
    log = (tmp_path / "logs" / "broken.log").read_text()
    assert "taichi-dem: warning: drawing in the worker failed: RuntimeError: no drawing today" in log
    assert "drawing in the worker failed" in result["message"]  # the batch's summary says it too
