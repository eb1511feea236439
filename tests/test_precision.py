"""execution.precision: the engine in f32 (its own process, since Taichi fixes the
precision per process) against the Hertz closed forms and against the same impact in
f64 (this process)."""
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import taichi_dem
from builders import STIFF, explicit_case, generated_case, hertz_duration, hertz_peak_overlap, mass_of, sphere
from taichi_dem.config import Material
from taichi_dem.contact.model import effective_youngs
from taichi_dem.errors import UserError

R = 2e-3
V = 0.5


def pair_impact_case(precision: str) -> tuple[dict, float, float]:
    """Two spheres meeting head on at V (elastic), dt = contact time / 400."""
    material = dict(STIFF, restitution=1.0)
    m = mass_of(R, material["density"])
    y = effective_youngs(Material(**material), Material(**material))
    duration = hertz_duration(m / 2, R / 2, y, V)
    particles = [sphere((-1.0001 * R, 0, 0), (V / 2, 0, 0)), sphere((1.0001 * R, 0, 0), (-V / 2, 0, 0))]
    case = explicit_case(particles, material=material, time={"step": duration / 400},
                         execution={"precision": precision})
    return case, duration, hertz_peak_overlap(m / 2, R / 2, y, V)


def real_fields(engine) -> list:
    """The engine's real-valued fields: per-sphere state, lists' springs and skin
    bookkeeping, contact tables, swelling factors."""
    grid, contact = engine.grid, engine.contact
    fields = [getattr(engine.state, n) for n in ("x", "v", "omega", "force", "torque", "radius", "dry_radius",
                                                 "dry_mass", "mass", "inertia")]
    fields += [grid.springs, grid.new_springs, engine.walls.springs, grid.x_at_build, grid.r_at_build,
               grid.cell_size, grid.skin, grid.skin_used]
    fields += [getattr(contact, name) for name in contact._tables]
    fields += [engine.swelling.rate, engine.swelling.radius_factor, engine.swelling.volume_factor,
               engine.swelling.cube_minus_one, engine.swelling.mass_alpha, engine.swelling.mass_beta]
    return fields


def impact_record(case: dict, steps: int = 520) -> dict:
    """Steps in contact, peak overlap and separation speed of the pair impact."""
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    overlaps = []
    for _ in range(steps):
        sim.step(1)
        p = sim.particles()
        overlaps.append(2 * R - float(np.linalg.norm(p["x"][0] - p["x"][1])))
    p = sim.particles()
    out = {"touching_steps": int(sum(o > 0 for o in overlaps)), "peak": max(overlaps),
           "separation": float(p["v"][1, 0] - p["v"][0, 0]), "dtype": str(p["x"].dtype),
           "field_dtype": str(sim.engine.state.x.dtype), "dt": sim.dt,
           "real_dtypes": sorted({str(f.dtype) for f in real_fields(sim.engine)})}
    sim.close()
    return out


F32_SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, {tests!r})
    import numpy as np
    import taichi_dem
    import test_precision as tp
    import test_stability as ts

    case, duration, peak = tp.pair_impact_case("f32")
    out = {{"impact": tp.impact_record(case), "duration": duration, "peak": peak}}
    # Both sides of the measured time-step boundary (docs/stability.md), in f32.
    out["wall_rebound"] = {{str(f): float(ts.wall_impact(f, precision="f32")) for f in (0.2, 0.7)}}
    # A tiny generated bed, prepared and soaked through the run path, in f32.
    sim = taichi_dem.Simulation(taichi_dem.load_case(tp.tiny_bed("f32")))
    sim.run({folder!r}, progress=False)
    p = sim.particles()
    out["bed"] = {{"finite": bool(np.isfinite(p["x"]).all()), "time": sim.time,
                  "inside": bool((p["x"][:, 2] > 0).all())}}
    print(json.dumps(out))
""")


def tiny_bed(precision: str) -> dict:
    case = generated_case(counts=(40, 6), soak=0.1, output=0.05, execution={"precision": precision})
    case["output"]["vtk"] = False
    return case


@pytest.fixture(scope="module")
def f32_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("f32") / "run"
    script = F32_SCRIPT.format(tests=str(Path(__file__).parent), folder=str(folder))
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1]), folder


def test_f32_impact_matches_hertz_closed_forms(f32_run):
    out, _ = f32_run
    impact = out["impact"]
    assert impact["field_dtype"] == "f32"
    assert impact["real_dtypes"] == ["f32"]  # every real field follows the precision
    assert impact["dtype"] == "float64"  # snapshots are float64 whatever the fields hold
    assert impact["touching_steps"] * impact["dt"] == pytest.approx(out["duration"], rel=0.01)
    assert impact["peak"] == pytest.approx(out["peak"], rel=0.01)
    assert impact["separation"] == pytest.approx(V, rel=1e-3)


def test_f32_impact_agrees_with_f64(f32_run):
    """Same impact, both precisions.  What f32 loses is position resolution: a sphere
    2 mm from the origin sits on a grid of 2.3e-10 m, against 2e-7 m of travel per step,
    so each step's drift is rounded by up to 1e-3 of itself, and over the 400 steps in
    contact that can shift the trajectory by up to about 1e-3 of the 5.5e-5 m peak
    overlap.  The two must agree to that bound (measured: 1.1e-4 on the rebound)."""
    case, _, _ = pair_impact_case("f64")
    f64 = impact_record(case)
    f32 = f32_run[0]["impact"]
    assert f64["field_dtype"] == "f64" and f64["real_dtypes"] == ["f64"]
    assert abs(f32["touching_steps"] - f64["touching_steps"]) <= 1
    assert f32["peak"] == pytest.approx(f64["peak"], rel=1e-3)
    assert f32["separation"] == pytest.approx(f64["separation"], rel=1e-3)


def test_f32_keeps_the_time_step_boundary_of_f64(f32_run):
    """The stability map finds the same boundary in both precisions: at 0.2 T_R a
    0.1 m/s wall impact rebounds within 2 % of e v; at 0.7 T_R it gains energy."""
    rebound = f32_run[0]["wall_rebound"]
    assert rebound["0.2"] == pytest.approx(0.5, rel=0.02)
    assert rebound["0.7"] > 1.0


def test_f32_bed_runs_the_whole_case(f32_run):
    out, folder = f32_run
    assert out["bed"]["finite"] and out["bed"]["inside"]
    assert out["bed"]["time"] == pytest.approx(0.1, abs=1e-3)  # the last whole step before the soak's end
    rows = (folder / "indices.csv").read_text().splitlines()
    assert len(rows) >= 3  # header, t = 0 and the output times
    assert json.loads((folder / "run.json").read_text())["engine"]["precision"] == "f32"


def test_one_precision_per_process_is_a_clear_error():
    case, _, _ = pair_impact_case("f32")  # this process runs f64
    with pytest.raises(RuntimeError, match="precision 'f64'.*cannot switch to 'f32'.*new process"):
        taichi_dem.Simulation(taichi_dem.load_case(case))


def test_unknown_precision_names_the_choices():
    case, _, _ = pair_impact_case("f16")
    with pytest.raises(UserError, match="execution.precision.*f64.*f32"):
        taichi_dem.load_case(case)


def test_f32_far_from_the_origin_is_refused_with_the_fix():
    case, _, _ = pair_impact_case("f32")
    case["box"] = {"lower": [0.0, 0.0, 0.0], "upper": [0.1, 0.1, 40.0]}  # ulp 3.8e-6 m at 40 m
    with pytest.raises(UserError, match=r"precision = \"f32\".*40 m.*3.8e-06 m.*execution.precision = \"f64\""
                                        r".*within 8 m"):
        taichi_dem.load_case(case)
    case["box"] = {"lower": [-0.1, -0.1, -0.1], "upper": [0.1, 0.1, 3.9]}  # ulp 2.4e-7 m: 1.2e-4 radii
    taichi_dem.load_case(case)
