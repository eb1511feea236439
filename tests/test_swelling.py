"""Swelling: radius from soaking time (the study's law) and the three mass rules."""
import math

import numpy as np
import pytest

import taichi_dem
from builders import SAP, explicit_case, mass_of, sphere
from taichi_dem.physics import mass_for, radius_factor


def test_radius_law_matches_the_study_growth_factors():
    # SPEC.md: in 20 s the radius grows about 2.45x (k = 0.003), 1.78x (0.001), 3.02x (0.006)
    for k, factor in [(0.003, 2.45), (0.001, 1.78), (0.006, 3.02)]:
        assert radius_factor(20.0, k, 6.18) == pytest.approx(factor, abs=0.01)
    assert radius_factor(1e6, 0.003, 6.18) == pytest.approx(6.18)


def test_engine_grows_radius_and_mass_by_rule():
    rules = ["constant_density", "constant_mass", "water_uptake"]
    species = [{"name": rule, "material": "m", "radius": 2e-3,
                "swelling": {"law": "exponential", "rate": 0.05, "diameter_ratio": 3.0, "mass_rule": rule}}
               for rule in rules]
    species.append({"name": "dry", "material": "m", "radius": 2e-3})
    parts = [sphere((0.02 * k, 0, 0), species=s["name"]) for k, s in enumerate(species)]
    case = taichi_dem.load_case(explicit_case(parts, material=SAP, species=species, box=0.2, time={"step": 2e-4}))
    sim = taichi_dem.Simulation(case)
    sim.step(5000)
    t = sim.time
    assert t == pytest.approx(1.0)
    p = sim.particles()
    r0 = 2e-3
    expected_r = r0 * (1 + (27 - 1) * (1 - math.exp(-0.05 * t))) ** (1 / 3)
    np.testing.assert_allclose(p["radius"][:3], expected_r, rtol=1e-12)
    assert p["radius"][3] == r0
    m0 = mass_of(r0, SAP["density"])
    growth = (expected_r / r0) ** 3
    np.testing.assert_allclose(p["mass"][0], m0 * growth, rtol=1e-12)
    np.testing.assert_allclose(p["mass"][1], m0, rtol=1e-12)
    np.testing.assert_allclose(p["mass"][2], m0 + 1000.0 * 4 / 3 * math.pi * r0 ** 3 * (growth - 1), rtol=1e-12)
    assert p["mass"][3] == pytest.approx(m0, rel=1e-12)
    for rule, m in zip(rules, p["mass"][:3]):
        assert mass_for(m0, r0, expected_r, rule) == pytest.approx(m, rel=1e-12)


def test_radius_is_evaluated_from_time_not_integrated():
    species = [{"name": "a", "material": "m", "radius": 1e-3,
                "swelling": {"law": "exponential", "rate": 0.2, "diameter_ratio": 6.18}}]
    case = taichi_dem.load_case(explicit_case([sphere((0, 0, 0))], material=SAP, species=species, box=0.2,
                                              time={"step": 1e-4}))
    a = taichi_dem.Simulation(case)
    b = taichi_dem.Simulation(case)
    for _ in range(10):
        a.step(100)
    b.step(1000)
    assert a.particles()["radius"][0] == b.particles()["radius"][0]


def test_time_step_can_follow_the_growing_rayleigh_time(tmp_path):
    species = [{"name": "a", "material": "m", "radius": 1e-3,
                "swelling": {"law": "exponential", "rate": 0.5, "diameter_ratio": 3.0}}]
    case = taichi_dem.load_case(explicit_case([sphere((0, 0, 0))], material=SAP, species=species, box=0.2,
                                              time={"soak": 2.0, "output_interval": 0.5, "follow_rayleigh": True,
                                                    "follow_limit": 1000.0}))
    sim = taichi_dem.Simulation(case)
    dt0 = sim.dt
    sim.run(tmp_path / "run", progress=False)
    # dt for the last interval follows the radius at its start (the step nearest 1.5 s)
    assert sim.dt == pytest.approx(dt0 * radius_factor(1.5, 0.5, 3.0), rel=1e-4)
    assert sim.dt > 1.5 * dt0
    assert sim.time == pytest.approx(2.0, abs=sim.dt)
