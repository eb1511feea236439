"""Cross-check against LIGGGHTS 3.8 (the study's code): a head-on impact of two SAP
spheres run in both codes, same material, same time step, same start, must give the
same rebound velocity, peak overlap and contact duration.

Skipped where LIGGGHTS is not installed (Debian: ``apt-get install -y liggghts``).
LIGGGHTS side: benchmarks/liggghts/impact.in, one line per step.
"""
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import taichi_dem
from builders import SAP, explicit_case, hertz_duration, mass_of, sphere
from taichi_dem.config import Material
from taichi_dem.contact.model import effective_youngs

LIGGGHTS = shutil.which("liggghts") or shutil.which("lmp_auto")
IMPACT_IN = Path(__file__).resolve().parents[1] / "benchmarks" / "liggghts" / "impact.in"
R = 2e-3
GAP = 1.0001 * R

pytestmark = pytest.mark.skipif(LIGGGHTS is None, reason="LIGGGHTS is not installed (apt-get install -y liggghts)")


def impact_setup(v):
    m = mass_of(R, SAP["density"])
    y = effective_youngs(Material(**SAP), Material(**SAP))
    duration = hertz_duration(m / 2, R / 2, y, v)
    dt = duration / 400
    steps = 600
    return dt, steps


def run_liggghts(tmp_path, v, dt, steps):
    out = tmp_path / "impact.txt"
    cmd = [LIGGGHTS, "-in", str(IMPACT_IN), "-log", "none", "-screen", "none", "-nocite"]
    values = {"r": R, "gap": GAP, "v": v, "dt": dt, "steps": steps, "E": SAP["youngs_modulus"],
              "nu": SAP["poisson_ratio"], "rho": SAP["density"], "e": SAP["restitution"], "mu": SAP["friction"],
              "out": out}
    for k, val in values.items():
        cmd += ["-var", k, repr(val) if isinstance(val, float) else str(val)]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    data = np.loadtxt(out, comments="#")
    assert data.shape == (steps, 3)
    return data[:, 0], data[:, 2] - data[:, 1]


def run_ours(v, dt, steps):
    particles = [sphere((-GAP, 0, 0), (v / 2, 0, 0)), sphere((GAP, 0, 0), (-v / 2, 0, 0))]
    case = explicit_case(particles, material=dict(SAP), radius=R, box=0.05, time={"step": dt})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    overlap, separation = [], []
    for _ in range(steps):
        sim.step(1)
        p = sim.particles()
        overlap.append(2 * R - np.linalg.norm(p["x"][1] - p["x"][0]))
        separation.append(p["v"][1, 0] - p["v"][0, 0])
    return np.array(overlap), np.array(separation)


@pytest.mark.parametrize("v", [0.1, 1.0])
def test_head_on_sap_impact_matches_liggghts(tmp_path, v):
    dt, steps = impact_setup(v)
    lig_overlap, lig_sep = run_liggghts(tmp_path, v, dt, steps)
    our_overlap, our_sep = run_ours(v, dt, steps)
    # both separated by the end
    assert lig_overlap[-1] < 0 and our_overlap[-1] < 0
    # rebound (separation) velocity: within 1% of each other, and both near e v
    assert our_sep[-1] == pytest.approx(lig_sep[-1], rel=0.01)
    assert lig_sep[-1] == pytest.approx(SAP["restitution"] * v, rel=0.02)
    # peak overlap within 1%
    assert our_overlap.max() == pytest.approx(lig_overlap.max(), rel=0.01)
    # contact duration (steps with overlap > 0) within 1% (+1 step)
    lig_steps, our_steps = int((lig_overlap > 0).sum()), int((our_overlap > 0).sum())
    assert abs(our_steps - lig_steps) <= max(1, math.ceil(0.01 * lig_steps))
    # Same law, same Verlet order: the histories agree to round-off (measured 5e-15 of
    # the peak on LIGGGHTS 3.8 / Debian); 1e-6 leaves room for compiler reordering.
    assert np.max(np.abs(our_overlap - lig_overlap)) < 1e-6 * lig_overlap.max()
