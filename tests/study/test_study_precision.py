"""The study's runs take the study's precision (f32 unless `reproduce --precision`
says otherwise) as an override of each run, so that every run folder records it."""
import argparse
import json

import pytest

from taichi_dem.commands.reproduce import _command_args
from taichi_dem.study import matrix
from taichi_dem.study.report import run_precisions
from taichi_dem.study.results import CaseResult, GroupResult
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
        assert job.expected_case()["execution"]["precision"] == "f64"
    with pytest.raises(ValueError, match="precision 'f16'"):
        jobs(tmp_path, precision="f16")


def test_quick_overrides_come_first_and_keep_the_precision(tmp_path):
    for job in jobs(tmp_path, quick=matrix.QuickSettings(count_divisor=4, soak=2)):
        case = job.expected_case()
        assert case["execution"]["precision"] == "f32" and case["time"]["soak"] == 2


def test_the_command_line_records_a_precision_other_than_the_study_s():
    args = argparse.Namespace(group=None, seeds=3, jobs=None, scheduler=None, quick=False, out=None,
                              report=True, precision="f32")
    assert "--precision" not in _command_args(args)
    args.precision = "f64"
    assert _command_args(args)[-3:-1] == ["--precision", "f64"]


def test_the_report_names_the_runs_precision(tmp_path):
    folders = []
    for k, precision in enumerate(["f32", "f32", "f64"]):
        folder = tmp_path / f"run{k}"
        folder.mkdir()
        (folder / "run.json").write_text(json.dumps({"engine": {"precision": precision}}))
        folders.append(folder)
    spec = matrix.case_named("mixed_sr2")

    def group(fs):
        return [GroupResult("g", [CaseResult(spec, list(range(len(fs))), None, {}, {}, [], fs)])]

    assert run_precisions(group(folders[:2])) == "f32"
    assert run_precisions(group(folders)) == "2 runs in f32, 1 run in f64"
