"""`reproduce` draws a group's figures as soon as every run of that group has ended,
while other groups' runs go on (commands/reproduce.py, GroupFigures); a drawing that
fails then never stops the runs: it is drawn again after them, where a failure is
the call's error."""
from pathlib import Path
from types import SimpleNamespace

import pytest

import taichi_dem.study.figures as figures
import taichi_dem.study.results as results
from taichi_dem.commands.reproduce import GroupFigures

# two groups sharing the run "shared" (as kinetics shares mixed_sr2's)
JOBS = {"first": [SimpleNamespace(key="a"), SimpleNamespace(key="shared")],
        "second": [SimpleNamespace(key="shared"), SimpleNamespace(key="b"), SimpleNamespace(key="c")]}


@pytest.fixture
def drawing(monkeypatch):
    """Record each drawing; a group named in ``failing`` raises as many times as given."""
    log = {"drawn": [], "failing": {}}

    def load_group(group, specs, jobs):
        return SimpleNamespace(group=group)

    def group_figures(result, out_dir):
        if log["failing"].get(result.group, 0) > 0:
            log["failing"][result.group] -= 1
            raise RuntimeError(f"{result.group} cannot be drawn")
        log["drawn"].append(result.group)
        return [Path(out_dir) / "S.png"]

    monkeypatch.setattr(results, "load_group", load_group)
    monkeypatch.setattr(figures, "group_figures", group_figures)
    return log


def test_a_group_is_drawn_when_its_last_run_ends(drawing, tmp_path, capsys):
    drawn = GroupFigures(["first", "second"], {"first": [], "second": []}, JOBS, tmp_path)
    drawn.run_ended("b")
    drawn.run_ended("a")
    assert drawing["drawn"] == []
    drawn.run_ended("shared")  # the last of first's runs; second still waits for c
    assert drawing["drawn"] == ["first"]
    assert f"figure {tmp_path / 'figures' / 'first' / 'S.png'}" in capsys.readouterr().out
    drawn.run_ended("c")
    assert drawing["drawn"] == ["first", "second"]
    found, paths = drawn.finish()
    assert drawing["drawn"] == ["first", "second"]  # nothing drawn twice
    assert [r.group for r in found] == ["first", "second"]
    assert paths["second"] == [tmp_path / "figures" / "second" / "S.png"]


def test_a_failed_drawing_waits_for_the_end_of_the_runs(drawing, tmp_path, capsys):
    drawing["failing"]["first"] = 1
    drawn = GroupFigures(["first", "second"], {"first": [], "second": []}, JOBS, tmp_path)
    for key in ("a", "shared", "b", "c"):
        drawn.run_ended(key)  # first fails here: reported, not raised
    assert drawing["drawn"] == ["second"]
    assert "the first figures failed (first cannot be drawn); drawing them again after the runs" in \
        capsys.readouterr().err
    found, _ = drawn.finish()
    assert drawing["drawn"] == ["second", "first"]
    assert [r.group for r in found] == ["first", "second"]


def test_a_drawing_that_fails_again_after_the_runs_is_the_calls_error(drawing, tmp_path):
    drawing["failing"]["second"] = 2
    drawn = GroupFigures(["first", "second"], {"first": [], "second": []}, JOBS, tmp_path)
    for key in ("a", "shared", "b", "c"):
        drawn.run_ended(key)
    with pytest.raises(RuntimeError, match="second cannot be drawn"):
        drawn.finish()
