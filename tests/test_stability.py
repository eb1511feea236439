"""Both sides of the measured time-step boundary (docs/stability.md)."""
import pytest

import taichi_dem
from builders import SAP, WALL, explicit_case, sphere
from taichi_dem.config import Material, rayleigh_time

R = 2e-3
TR = rayleigh_time(R, Material(**SAP))


def wall_impact(fraction, speed=0.1):
    case = explicit_case([sphere((0, 0, -0.05 + 1.0001 * R), v=(0, 0, -speed))], material=SAP, wall_material=WALL,
                         walls=["z-"], box=0.05, time={"step": fraction * TR, "allow_above_rayleigh": True})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    sim.step(int(0.06 / sim.dt))  # several contact times
    return sim.particles()["v"][0, 2] / speed


def test_default_fraction_of_the_rayleigh_time_is_accurate_for_slow_impacts():
    assert wall_impact(0.2) == pytest.approx(0.5, rel=0.02)


def test_above_the_boundary_an_impact_gains_energy():
    assert wall_impact(0.7) > 1.0  # rebounds faster than it came: energy created
