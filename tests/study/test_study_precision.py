"""The study's runs take the study's precision (f32 unless `reproduce --precision`
says otherwise) as an override of each run, so that every run folder records it and a
run of the other precision is not taken for this call's."""
import argparse
import json

import pytest
import tomli_w

from taichi_dem.batch.runs import COMPLETE, OTHER_SETTINGS
from taichi_dem.cli import main
from taichi_dem.commands.reproduce import _command_args
from taichi_dem.study import matrix
from taichi_dem.study.runner import default_cases_dir, make_jobs


def jobs(tmp_path, **kw):
    specs = matrix.cases_by_group()["kinetics"]
    return make_jobs(specs, 2, tmp_path, default_cases_dir(), **kw)


def test_every_run_of_the_study_is_f32_by_default(tmp_path):
    made = jobs(tmp_path)
    assert matrix.STUDY_PRECISION == "f32"
    assert len(made) == 6
    for job in made:
        assert "execution.precision=f32" in job.all_overrides
        assert job.expected_case()["execution"]["precision"] == "f32"
        assert job.all_overrides[-1] == f"seed={job.seed}"


def test_another_precision_is_asked_for_and_a_wrong_one_refused(tmp_path):
    for job in jobs(tmp_path, precision="f64"):
        assert "execution.precision=f64" in job.all_overrides
        assert job.expected_case()["execution"]["precision"] == "f64"
    with pytest.raises(Exception, match="f16"):  # the case's own check of the entry
        jobs(tmp_path, precision="f16")[0].expected_case()


def test_the_quick_overrides_come_before_the_precision(tmp_path):
    for job in jobs(tmp_path, quick=matrix.QuickSettings(count_divisor=4, soak=2)):
        keys = [o.split("=", 1)[0] for o in job.all_overrides]
        assert keys[0] == "time.soak" and keys[-2:] == ["execution.precision", "seed"]
        case = job.expected_case()
        assert case["execution"]["precision"] == "f32" and case["time"]["soak"] == 2


def test_a_complete_run_of_the_other_precision_is_not_this_call_s(tmp_path):
    f64_job = jobs(tmp_path, precision="f64")[0]
    folder = f64_job.folder
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({"status": "complete"}))
    (folder / "indices.csv").write_text("t\n0\n")
    (folder / "case.toml").write_text(tomli_w.dumps(f64_job.expected_case()))
    assert f64_job.status() == COMPLETE
    f32_job = jobs(tmp_path)[0]
    assert f32_job.folder == folder
    assert f32_job.status() == OTHER_SETTINGS


def test_the_recorded_command_names_the_precision():
    args = argparse.Namespace(group=None, seeds=3, jobs=2, scheduler=None, quick=False, out=None,
                              report=True, precision="f32")
    assert _command_args(args) == ["--jobs", "2", "--precision", "f32", "--report"]
    args.precision = "f64"
    assert _command_args(args) == ["--jobs", "2", "--precision", "f64", "--report"]


def test_the_command_line_refuses_an_unknown_precision(tmp_path, capsys):
    assert main(["reproduce", "--precision", "f16", "--out", str(tmp_path)]) == 2
    assert "--precision" in capsys.readouterr().err
