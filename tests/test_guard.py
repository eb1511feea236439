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


# ---------------------------------------------------------------- without gravity
def lattice_case(step=None, rate=3.0):
    """64 SAP spheres touching in a 4 x 4 x 4 lattice at rest, g = 0, in a closed box
    twice their extent, swelling fast (k = 3 /s to a diameter ratio 1.5): they push
    each other apart and fly about the box."""
    r = 2e-3
    spheres = [sphere((-3 * r + 2 * r * i, -3 * r + 2 * r * j, -3 * r + 2 * r * k))
               for i in range(4) for j in range(4) for k in range(4)]
    species = [{"name": "a", "material": "m", "radius": r,
                "swelling": {"law": "exponential", "rate": rate, "diameter_ratio": 1.5}}]
    time = {"soak": 0.3, "output_interval": 0.05}
    if step is not None:
        time.update(step=step, allow_above_rayleigh=True)
    return taichi_dem.load_case(explicit_case(spheres, material=SAP, species=species, box=0.02, gravity=(0, 0, 0),
                                              walls=["x-", "x+", "y-", "y+", "z-", "z+"], time=time))


def test_the_elastic_capacity_is_the_work_of_the_hertz_force_at_the_overlap_limit():
    """8/15 Y* sqrt(R*) d^(5/2) per sphere equals the integral of 4/3 Y* sqrt(R*) x^(3/2)
    from 0 to d = MAX_OVERLAP_RATIO r, for R* = r / 2, Y* = Y / (2 (1 - nu^2))."""
    import numpy as np

    from taichi_dem.guard import MAX_OVERLAP_RATIO, elastic_capacity

    case = lattice_case()
    r = np.array([2e-3, 3e-3])
    y_eff = SAP["youngs_modulus"] / (2 * (1 - SAP["poisson_ratio"] ** 2))
    work = 0.0
    for radius in r:
        x = np.linspace(0.0, MAX_OVERLAP_RATIO * radius, 200001)
        force = 4.0 / 3.0 * y_eff * np.sqrt(radius / 2) * x ** 1.5
        work += float(np.sum((force[1:] + force[:-1]) / 2 * np.diff(x)))
    assert elastic_capacity({"radius": r, "species": np.array([0, 0])}, case) == pytest.approx(work, rel=1e-6)


def test_a_bed_at_rest_without_gravity_swells_to_the_end(tmp_path):
    """With g = 0 the energy budget once had no scale (10 x 1e-12 J) and this bed was
    stopped as "energy growing without bound" at its first output: its kinetic energy
    from swelling (about 2e-6 J) is far above that, and far below the elastic energy its
    contacts can hold (2e-4 J)."""
    from taichi_dem.guard import ENERGY_GROWTH
    from taichi_dem.io.run_folder import read_csv

    sim = taichi_dem.Simulation(lattice_case())
    out = sim.run(tmp_path / "run", progress=False)
    sim.close()
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    kinetic = read_csv(out / "diagnostics.csv")["kinetic_energy"]
    assert kinetic.max() > 1e3 * ENERGY_GROWTH * 1e-12  # what the scale-less budget stopped


def test_a_blow_up_without_gravity_is_still_caught_by_the_energy_check(tmp_path):
    """Two spheres meeting head-on at 0.5 m/s, g = 0, no walls, at dt = 2 Rayleigh
    times: the impact multiplies their kinetic energy about 3000-fold and they fly
    apart, no longer touching; only the energy check can see it."""
    tr = rayleigh_time(2e-3, Material(**SAP))
    case = explicit_case([sphere((-0.0021, 0, 0), v=(0.5, 0, 0)), sphere((0.0021, 0, 0), v=(-0.5, 0, 0))],
                         material=SAP, gravity=(0, 0, 0),
                         time={"soak": 0.5, "output_interval": 0.05, "step": 2 * tr, "allow_above_rayleigh": True})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    with pytest.raises(taichi_dem.StabilityError, match="energy is growing without bound"):
        sim.run(tmp_path / "run", progress=False)
    sim.close()
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "failed"
