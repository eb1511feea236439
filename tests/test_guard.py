"""The stability guard fires on runaways, names what failed and keeps what was written."""
import json

import pytest

import taichi_dem
from builders import SAP, WALL, explicit_case, sphere
from taichi_dem.config import Material
from taichi_dem.physics import rayleigh_time


def dropped_sphere(step=None, allow=False):
    time = {"soak": 0.3, "output_interval": 0.05, "allow_above_rayleigh": allow}
    if step is not None:
        time["step"] = step
    case = explicit_case([sphere((0, 0, -0.045), v=(0, 0, -2.0))], material=SAP, walls=["z-"], box=0.05,
                         gravity=(0, 0, -9.81), time=time)
    return taichi_dem.load_case(case)


def test_unstable_time_step_is_refused_at_load():
    with pytest.raises(taichi_dem.CaseError, match="Rayleigh time"):
        dropped_sphere(step=1e-2)


def test_guard_fires_on_an_unstable_time_step_and_keeps_the_outputs(tmp_path):
    tr = rayleigh_time(2e-3, Material(**SAP))
    case = dropped_sphere(step=5 * tr, allow=True)
    sim = taichi_dem.Simulation(case)
    with pytest.raises(taichi_dem.StabilityError) as info:
        sim.run(tmp_path / "run", progress=False)
    message = str(info.value)
    assert "left the box" in message or "overlap" in message or "kinetic energy" in message
    assert "Rayleigh time" in message and "auto" in message
    meta = json.loads((tmp_path / "run" / "run.json").read_text())
    assert meta["status"] == "failed" and meta["message"] == message
    assert (tmp_path / "run" / "particles.pvd").is_file()  # the frames before the failure stay
    assert (tmp_path / "run" / "frames" / "particles_000000.vtp").is_file()


def test_guard_stays_quiet_on_the_same_drop_at_a_stable_step(tmp_path):
    sim = taichi_dem.Simulation(dropped_sphere())
    out = sim.run(tmp_path / "run", progress=False)
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert sim.particles()["x"][0, 2] > -0.05  # it bounced on the floor


def test_the_advice_blames_a_step_beyond_the_measured_boundary_even_at_the_cases_own_fraction():
    """time.rayleigh_fraction = 0.9 runs at its own fraction, yet 0.9 T_R is past the
    measured boundary (0.4-0.5 T_R): the advice names the time step, not the bed."""
    from taichi_dem.guard import StabilityGuard

    tr = rayleigh_time(2e-3, Material(**SAP))
    for fraction, blames_step in ((0.9, True), (0.5, True), (0.2, False)):
        case = dropped_sphere()
        case = taichi_dem.load_case(case.to_dict() | {"time": dict(case.to_dict()["time"], rayleigh_fraction=fraction)})
        sim = taichi_dem.Simulation(case)
        guard = StabilityGuard(case, sim.particles())
        advice = guard.advice(fraction * tr, tr)
        sim.close()
        assert advice.startswith("likely cause: time step") == blames_step, (fraction, advice)
        if fraction > 0.4:  # the fix is not the setting the case already uses
            assert f"lower time.rayleigh_fraction from {fraction:g} to 0.4" in advice


def test_a_sphere_through_a_wall_stops_the_launch_the_step_it_happens(mode):
    """The device's runaway check (runaway.py): a sphere fired through the floor
    halts a long launch at that step, on both paths, with the guard's message."""
    r, speed, dt = 2e-3, 1000.0, 1e-5  # 10 mm per step: through the floor in the first step
    case = explicit_case([sphere((0.0, 0.0, -0.1 + 2 * r), (0.0, 0.0, -speed))], material=SAP, wall_material=WALL,
                         walls=["z-"], time={"step": dt, "allow_above_rayleigh": True},
                         execution={"mode": mode, "steps_per_launch": 5000})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    with pytest.raises(taichi_dem.StabilityError, match=r"soaking time .* sphere id 1 left the box .* on the device"):
        sim.step(5000)
    assert sim.engine.stepper.steps_done[None] <= 2  # not the 5000 steps of the launch
    sim.close()
