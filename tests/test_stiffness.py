"""The bed's frequency bound (stiffness.py) against closed forms, and the step that
follows the swelling bed no faster than its stiffest sphere softens."""
import dataclasses
import math

import numpy as np
import pytest

import taichi_dem
from builders import SAP, WALL, explicit_case, generated_case, mass_of, sphere
from taichi_dem.contact.model import effective_youngs
from taichi_dem.config import Material
from taichi_dem.stiffness import StiffnessProbe

R = 2e-3


def snapshot(x, radius=R):
    x = np.asarray(x, float)
    r = np.full(len(x), radius)
    return {"x": x, "radius": r, "mass": np.full(len(x), mass_of(radius, SAP["density"])),
            "species": np.zeros(len(x), dtype=np.int32)}


def probe(walls=()):
    return StiffnessProbe(taichi_dem.load_case(explicit_case([sphere((0, 0, 0))], material=SAP, walls=walls,
                                                             box=0.05)))


def sap_youngs(other=SAP):
    return effective_youngs(Material(**SAP), Material(**other))


def test_two_spheres_bound_is_the_pair_frequency_times_root_two():
    overlap = 1e-4
    snap = snapshot([(0, 0, 0), (2 * R - overlap, 0, 0)])
    # S = 2 Y* sqrt(R* d), R* = R/2; Gershgorin row: 2 S / m
    s = 2 * sap_youngs() * math.sqrt(R / 2 * overlap)
    assert probe().frequency_bound(snap, np.array([[0, 1]])) == pytest.approx(math.sqrt(2 * s / snap["mass"][0]),
                                                                             rel=1e-12)


def test_a_sphere_pressed_into_the_floor_counts_the_wall_once():
    overlap = 2e-4
    snap = snapshot([(0, 0, -0.05 + R - overlap)])
    s = 2 * sap_youngs(WALL) * math.sqrt(R * overlap)  # a flat wall: R* = R
    bound = probe(walls=("z-",)).frequency_bound(snap, np.zeros((0, 2), dtype=int))
    assert bound == pytest.approx(math.sqrt(s / snap["mass"][0]), rel=1e-12)
    assert probe().frequency_bound(snap, np.zeros((0, 2), dtype=int)) == 0.0  # no walls, no contacts


def test_more_and_deeper_contacts_raise_the_bound():
    line = [(k * (2 * R - 1e-4), 0, 0) for k in range(3)]
    pairs = np.array([[0, 1], [1, 2]])
    two = probe().frequency_bound(snapshot(line[:2]), pairs[:1])
    three = probe().frequency_bound(snapshot(line), pairs)
    assert three == pytest.approx(two * math.sqrt(2), rel=1e-12)  # the middle sphere has two springs
    deeper = [(k * (2 * R - 4e-4), 0, 0) for k in range(2)]
    assert probe().frequency_bound(snapshot(deeper), pairs[:1]) == pytest.approx(two * 4 ** 0.25, rel=1e-12)


def swelling_bed(limit):
    """A tiny settled bed swelling fast: its spheres double in radius in 1.5 s while
    the bed deepens and presses its lower spheres harder."""
    case = generated_case(soak=1.5, output=0.25, time={"soak": 1.5, "output_interval": 0.25, "follow_rayleigh": True,
                                                         "follow_limit": limit})
    for s in case["species"]:
        s["swelling"] = {"law": "exponential", "rate": 0.5, "diameter_ratio": 3.0}
    return taichi_dem.load_case(case)


def test_following_step_is_held_to_the_stiffness_ratio(tmp_path):
    case = swelling_bed("stiffness")
    sim = taichi_dem.Simulation(case)
    dt0 = sim.dt
    sim.run(tmp_path / "run", progress=False)
    start, now = sim.stiffness
    growth = case.rayleigh_time(sim.time) / case.rayleigh_time(0.0)
    # the spheres grow 2x in radius but the bed's stiffest sphere softens far less
    assert growth > 2.0
    assert 1.0 < start / now < 0.8 * growth, (start / now, growth)
    # the next interval's step: the dry step times the softening, not the growth
    assert sim.current_time_step() == pytest.approx(dt0 * start / now, rel=1e-12)
    assert dt0 < sim.dt <= dt0 * start / now * 1.05  # the last interval's, from the sample before


def test_the_rule_without_a_run():
    """current_time_step's arithmetic, on a Simulation that has not stepped (no compile)."""
    sim = taichi_dem.Simulation(swelling_bed(1.2))
    dt0, growth = sim.dt, sim.case.rayleigh_time(1.0) / sim.case.rayleigh_time(0.0)
    sim.time = 1.0
    assert sim.current_time_step() == pytest.approx(1.2 * dt0, rel=1e-12)  # a numeric limit caps the growth
    sim = taichi_dem.Simulation(swelling_bed("stiffness"))
    sim.time = 1.0
    sim.stiffness = (3000.0, 2000.0)
    assert sim.current_time_step() == pytest.approx(1.5 * dt0, rel=1e-12)
    sim.stiffness = (3000.0, 1.0)  # softened more than T_R grew: T_R rules
    assert sim.current_time_step() == pytest.approx(growth * dt0, rel=1e-12)
    sim.stiffness = (3000.0, 6000.0)  # stiffer than at the start (a bed pressed under a lid): the dry step
    assert sim.current_time_step() == dt0
    sim.stiffness = (0.0, 2000.0)  # no contacts at the start: nothing to follow but T_R
    assert sim.current_time_step() == pytest.approx(growth * dt0, rel=1e-12)
    sim.case = dataclasses.replace(sim.case, time=dataclasses.replace(sim.case.time, follow_rayleigh=False))
    sim.dt = dt0
    assert sim.current_time_step() == dt0
