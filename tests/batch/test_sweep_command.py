"""`taichi-dem sweep` end to end on a tiny bed: 2 grid points x 2 seeds on a LocalCluster
of 2 workers, the summary tables and charts, then a second call that skips them all."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from taichi_dem.cli import main
from taichi_dem.io.run_folder import read_csv

CASE = Path(__file__).resolve().parents[2] / "cases" / "demo.toml"
TINY = ["species.fine.count=30", "species.coarse.count=6", "output.renders=false", "output.plots=false"]


def sweep(out, *extra):
    argv = ["sweep", str(CASE), "--grid", "time.soak=0.3,0.5", "--seeds", "2", "--out", str(out), "--jobs", "2",
            "--dashboard", ":0"]
    for s in TINY:
        argv += ["--set", s]
    return main(argv + list(extra))


def last_finite(path: Path, column: str) -> float:
    values = np.asarray(read_csv(path)[column], float)
    return float(values[np.isfinite(values)][-1])


@pytest.mark.slow  # four runs on a cluster; the executor's cluster tests stay in the default suite
def test_sweep_runs_the_grid_and_summarises_it(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert sweep(out) == 0
    printed = capsys.readouterr().out
    assert "sweep: 4 runs (2 grid points x 2 seeds)" in printed
    assert "Dask: LocalCluster of 2 single-threaded worker processes" in printed
    assert "Dask dashboard: " in printed
    assert "progress: 4 done, 0 running, 0 failed, 0 waiting (of 4)" in printed
    folders = {(soak, seed): out / f"time.soak={soak}" / f"seed{seed}" for soak in ("0.3", "0.5") for seed in (1, 2)}
    for (soak, seed), folder in folders.items():
        meta = json.loads((folder / "run.json").read_text())
        assert meta["status"] == "complete" and meta["time"]["end"] == float(soak)
        assert f"done time.soak={soak}/seed{seed} in " in printed
    # seeds differ: the replicates are not copies of one run
    assert (folders[("0.5", 1)] / "indices.csv").read_text() != (folders[("0.5", 2)] / "indices.csv").read_text()

    with open(out / "summary.csv") as fh:
        rows = {r["point"]: r for r in csv.DictReader(fh)}
    assert set(rows) == {"time.soak=0.3", "time.soak=0.5"}
    for soak in ("0.3", "0.5"):
        row = rows[f"time.soak={soak}"]
        assert row["time.soak"] == soak and row["seeds"] == "2"
        ends = [last_finite(folders[(soak, seed)] / "indices.csv", "bed_height") for seed in (1, 2)]
        assert float(row["bed_height_end_mean"]) == pytest.approx(np.mean(ends), rel=1e-12)
        assert float(row["bed_height_end_std"]) == pytest.approx(np.std(ends, ddof=1), rel=1e-9)
        for q in ("S_end_mean", "M1_change_pct_std", "vbar_p_mean_mean", "C_fc_end_mean"):
            assert q in row
    with open(out / "summary_runs.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 4
    assert "[1] time.soak=0.3: 2 seed(s) complete" in printed and "bed_height_end" in printed
    for name in ("compare_S.png", "compare_M1.png", "compare_M2.png", "compare_vbar_p.png",
                 "compare_index_change.png"):
        assert (out / "plots" / name).stat().st_size > 1000
    described = json.loads((out / "sweep.json").read_text())
    assert described["grids"] == [{"key": "time.soak", "values": ["0.3", "0.5"]}] and described["seeds"] == 2

    mtimes = {k: (f / "run.json").stat().st_mtime_ns for k, f in folders.items()}
    assert sweep(out) == 0
    printed = capsys.readouterr().out
    assert printed.count("skip time.soak=") == 4 and "Dask:" not in printed
    assert {k: (f / "run.json").stat().st_mtime_ns for k, f in folders.items()} == mtimes
    assert "[2] time.soak=0.5: 2 seed(s) complete" in printed


def test_sweep_refuses_bad_arguments_before_running(tmp_path, capsys):
    assert main(["sweep", str(CASE), "--grid", "time.soak=1", "--set", "seed=3", "--out", str(tmp_path)]) == 2
    assert "--seeds" in capsys.readouterr().err
    assert main(["sweep", str(CASE), "--grid", "time.soak=1", "--jobs", "2", "--scheduler", "tcp://x:1",
                 "--out", str(tmp_path)]) == 2
    assert "--jobs sizes a LocalCluster" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "nothing.toml"), "--out", str(tmp_path)]) == 2
    assert not any(tmp_path.iterdir())
