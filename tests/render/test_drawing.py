"""The run's renders and plots drawn on two processes (render/drawing.py): the same
files as drawn in one, a dead second process or one that never got its imports falls
back to this one, a failure is a warning."""
from __future__ import annotations

import functools
import os
import signal
import time

import pytest

from taichi_dem.render import drawing

EXPECTED = {"images/initial.png", "images/final.png", "images/initial_final.png", "plots/indices.png",
            "plots/indices.pdf", "plots/bed.png", "plots/diagnostics.png"}


@pytest.fixture(autouse=True)
def no_starved_second_process_yet(monkeypatch):
    """Each test starts as a fresh process: no second process seen starved."""
    monkeypatch.setattr(drawing.Drawer, "starved_here", False)


def written(run) -> set[str]:
    return {str(p.relative_to(run)) for p in run.rglob("*") if p.suffix in (".png", ".pdf")}


def test_two_processes_draw_what_one_draws(bed_run, tmp_path):
    with drawing.Drawer(renders=True, plots=True) as drawer:
        assert drawer.pool is not None
        drawer.imported.result()  # an idle core gave it its imports
        drawer.draw(bed_run)
        assert drawer.drew_on == 2
    two = written(bed_run)
    assert EXPECTED <= two
    for p in bed_run.rglob("*.png"):
        p.unlink()
    for p in bed_run.rglob("*.pdf"):
        p.unlink()
    with drawing.Drawer(renders=True, plots=True, second_process=False) as drawer:
        assert drawer.pool is None
        drawer.draw(bed_run)
    assert written(bed_run) == two


def test_a_killed_drawing_process_leaves_the_drawing_to_this_one(bed_run):
    with drawing.Drawer(renders=True, plots=True) as drawer:
        drawer.pool.submit(os.getpid).result()  # the process is up
        for pid in list(drawer.pool._processes):
            os.kill(pid, signal.SIGKILL)
        drawer.draw(bed_run)
    assert EXPECTED <= written(bed_run)
    assert not drawing.Drawer.starved_here  # dead, not starved: a later run tries again


def test_a_second_process_still_importing_at_the_end_is_stopped_and_its_share_drawn_here(bed_run):
    """Every core busy with other work: the second process never got its imports.  A
    preparation that never ends in time stands for them here."""
    with drawing.Drawer(renders=True, plots=True, prepare=functools.partial(time.sleep, 600)) as drawer:
        processes = list(drawer.pool._processes.values())
        drawer.draw(bed_run)
        assert drawer.drew_on == 1
        assert drawer.pool is None
    assert processes and not any(p.is_alive() for p in processes)
    assert EXPECTED <= written(bed_run)
    # and this process starts no second process for its later runs
    assert drawing.Drawer.starved_here
    with drawing.Drawer(renders=True, plots=True) as later:
        assert later.pool is None
        later.draw(bed_run)
        assert later.drew_on == 1


def test_a_long_run_does_not_wait_for_a_starved_second_process(bed_run, monkeypatch):
    """A second process that had several times its imports' cost (a long soak) and is
    still importing was starved: this process draws its share at once, no waiting."""
    waits = []
    monkeypatch.setattr(drawing.concurrent.futures, "wait", lambda *a, **k: waits.append(a))
    with drawing.Drawer(renders=True, plots=True, prepare=functools.partial(time.sleep, 600)) as drawer:
        drawer.started -= drawing.STARVED_AFTER_S  # the run soaked that long
        drawer.draw(bed_run)
        assert drawer.drew_on == 1
    assert waits == []
    assert drawing.Drawer.starved_here
    assert EXPECTED <= written(bed_run)


def test_a_run_that_fails_stops_a_second_process_still_importing():
    with pytest.raises(RuntimeError, match="the run failed"):
        with drawing.Drawer(renders=True, plots=True, prepare=functools.partial(time.sleep, 600)) as drawer:
            processes = list(drawer.pool._processes.values())
            raise RuntimeError("the run failed")
    assert processes and not any(p.is_alive() for p in processes)


def test_a_failed_drawing_is_a_warning(not_a_run, capsys):
    with drawing.Drawer(renders=True, plots=True) as drawer:
        drawer.draw(not_a_run)  # neither renders nor plots can read this folder
    err = capsys.readouterr().err
    assert "warning: render_defaults failed" in err or "warning: plot_run failed" in err
