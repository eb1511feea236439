"""Long checks (``pytest -m slow``): the study's SR 2 bed end to end, and the GPU arch."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_sr2_bed_prepares_and_swells_20_s_without_the_guard_firing(tmp_path):
    from taichi_dem.cli import main
    from taichi_dem.io.run_folder import read_csv
    from taichi_dem.io.vtk_series import read_frame, read_pvd

    out = tmp_path / "sr2"
    assert main(["run", str(ROOT / "cases" / "mixed_sr2.toml"), "--out", str(out), "--no-progress"]) == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["frames"] == 41
    frames = read_pvd(out / "particles.pvd")
    assert frames[-1][0] == pytest.approx(20.0, abs=1e-3)
    assert len(read_frame(frames[-1][1])["radius"]) == 2247
    diag = read_csv(out / "diagnostics.csv")
    assert diag["mean_overlap_ratio"][-1] < 0.5 and diag["max_overlap_ratio"][-1] < 1.5


@pytest.mark.gpu
def test_same_code_runs_on_a_gpu_arch(tmp_path):
    script = (
        "import taichi_dem, sys\n"
        f"case = taichi_dem.load_case({str(ROOT / 'cases' / 'demo.toml')!r}, overrides=['time.soak=0.5'])\n"
        "sim = taichi_dem.Simulation(case, arch='gpu')\n"
        f"sim.run({str(tmp_path / 'gpu')!r}, progress=False)\n"
        "print('MODE', sim.engine.mode, sim.time)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "MODE parallel" in done.stdout
