"""`taichi-dem reproduce` end to end on a tiny quick variant of one group, two seeds per
case on a LocalCluster of 2 workers: runs, skips complete runs on a second call, reruns
a stopped one, draws the figures and writes the report with per-seed statistics."""
import json
import re

import pytest

from taichi_dem.cli import main

GROUP = "kinetics"  # three runs and the t-tests between them
CASES = ("kinetics_k0.001", "kinetics_k0.003", "kinetics_k0.006")
# kinetics_k0.003 is the SR 2 mixed bed itself: the study runs it as mixed_sr2, once
RUNS = ("kinetics_k0.001", "mixed_sr2", "kinetics_k0.006")
TINY = ["--quick-divisor", "16", "--quick-soak", "1.5"]  # ~140 spheres, 1.5 s of soaking
SEEDS = (1, 2)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("reproduce")
    return root


def reproduce(root, capsys, *extra):
    code = main(["reproduce", "--group", GROUP, *TINY, "--seeds", str(len(SEEDS)), "--jobs", "2",
                 "--dashboard", ":0", "--out", str(root / "study"),
                 "--report", "--report-root", str(root), "--no-gallery", *extra])
    return code, capsys.readouterr().out


def test_reproduce_runs_draws_reports_then_skips_and_reruns(study, capsys):
    code, out = reproduce(study, capsys)
    assert code == 0, out
    runs = {(c, k): study / "study" / c / f"seed{k}" for c in RUNS for k in SEEDS}
    for (c, k), folder in runs.items():
        meta = json.loads((folder / "run.json").read_text())
        assert meta["status"] == "complete" and meta["engine"]["precision"] == "f32"  # the study's precision
        assert f"done {c}/seed{k}" in out
    assert f"progress: {len(runs)} done, 0 running, 0 failed, 0 waiting (of {len(runs)})" in out
    figures = study / "study" / "figures" / GROUP
    for name in ("indices.png", "index_change.png", "vbar_p.png", "S.png"):
        assert (figures / name).stat().st_size > 1000
        copied = study / "renders" / "study" / f"{GROUP}_{name}"
        assert 1000 < copied.stat().st_size < 200_000
    report = (study / "REPRODUCTION.md").read_text()
    assert "QUICK RUN" in report and "Swelling kinetics" in report
    assert "(CPU arch, fused mode, f32)" in report
    assert f"renders/study/{GROUP}_vbar_p.png" in report
    assert re.search(r"\| `kinetics_k0.001` vs `kinetics_k0.003` \| [0-9.e-]+ \|", report), report
    assert re.search(r"\| `kinetics_k0.001` \| 2 \| [0-9.e-]+ ± ", report), report  # mean ± std over seeds
    assert "Student's t-test on the per-seed mean vbar_p" in report
    assert re.search(r"k = 0.001 1/s: S [0-9.e-]+ → [0-9.e-]+ \(p = ", report), report  # paired test per case
    timings = json.loads((study / "study" / "timings.json").read_text())
    assert set(timings["runs"]) == {f"{c}/seed{k}" for c in RUNS for k in SEEDS}
    assert not (study / "study" / "kinetics_k0.003").exists()
    assert "`kinetics_k0.003` is the same simulation as `mixed_sr2`" in report
    assert all(f"| `{c}` | 2 |" in report for c in CASES)  # each case of the group has its numbers

    # second call: every run is complete, nothing reruns
    mtimes = {c: (f / "run.json").stat().st_mtime_ns for c, f in runs.items()}
    code, out = reproduce(study, capsys)
    assert code == 0
    assert all(f"skip {c}/seed{k}" in out for c in RUNS for k in SEEDS)
    assert "run  " not in out and "Dask:" not in out
    assert {c: (f / "run.json").stat().st_mtime_ns for c, f in runs.items()} == mtimes

    # a run that stopped is rerun from its start; the others stay
    meta_path = runs[("kinetics_k0.006", 1)] / "run.json"
    meta = json.loads(meta_path.read_text())
    meta["status"] = "running"
    meta_path.write_text(json.dumps(meta))
    code, out = reproduce(study, capsys)
    assert code == 0
    assert "rerun kinetics_k0.006/seed1 from its start" in out and "done kinetics_k0.006/seed1" in out
    assert "skip kinetics_k0.001/seed1" in out and "skip kinetics_k0.006/seed2" in out
    assert json.loads(meta_path.read_text())["status"] == "complete"


def test_reproduce_rejects_bad_arguments(tmp_path, capsys):
    assert main(["reproduce", "--seeds", "0", "--out", str(tmp_path)]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert main(["reproduce", "--group", GROUP, "--cases", str(tmp_path), "--out", str(tmp_path)]) == 2
    assert "matrix --write" in capsys.readouterr().err
