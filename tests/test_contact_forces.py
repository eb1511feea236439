"""contact_forces.ContactForces: the normal force of given pairs through the run's
contact model, against the Hertz law with restitution damping worked by hand."""
import math

import numpy as np
import pytest

from builders import STIFF, explicit_case, mass_of, sphere

RADIUS = 2e-3


@pytest.fixture(scope="module")
def forces():
    from taichi_dem.config import load_case
    from taichi_dem.simulation import Simulation

    sim = Simulation(load_case(explicit_case([sphere((0.0, 0.0, 0.0)), sphere((0.0, 0.0, 0.01))], radius=RADIUS)))
    from taichi_dem.contact_forces import ContactForces

    yield ContactForces(sim.engine.contact)
    sim.close()


def snapshot_of(gap_z, v_z=0.0):
    """Two equal spheres of the STIFF material, the second gap_z above the first,
    approaching at v_z (the second moving down), plus one far away."""
    mass = mass_of(RADIUS, STIFF["density"])
    return {"x": np.array([[0, 0, 0], [0, 0, gap_z], [0.05, 0.05, 0.05]], float),
            "v": np.array([[0, 0, 0], [0, 0, -v_z], [0, 0, 0]], float), "omega": np.zeros((3, 3)),
            "radius": np.full(3, RADIUS), "mass": np.full(3, mass), "species": np.zeros(3, np.int32)}


def hertz_by_hand(overlap, approach_speed):
    youngs = STIFF["youngs_modulus"] / (2 * (1 - STIFF["poisson_ratio"] ** 2))
    r_eff, m_eff = RADIUS / 2, mass_of(RADIUS, STIFF["density"]) / 2
    root = math.sqrt(r_eff * overlap)
    log_e = math.log(STIFF["restitution"])
    beta = log_e / math.sqrt(log_e ** 2 + math.pi ** 2)
    gamma_n = -2 * math.sqrt(5 / 6) * beta * math.sqrt(2 * youngs * root * m_eff)
    # v_n = (v_i - v_j).n with n from j to i: pair (1, 0), n = +z, v_1 - v_0 = -approach_speed.
    return 4 / 3 * youngs * root * overlap - gamma_n * (-approach_speed)


def test_an_elastic_overlap_gives_the_hertz_force(forces):
    overlap = 4e-5
    result = forces.evaluate(snapshot_of(2 * RADIUS - overlap), np.array([[1, 0]]))
    assert result["overlap"] == pytest.approx([overlap], rel=1e-9)
    assert result["normal_force"] == pytest.approx([hertz_by_hand(overlap, 0.0)], rel=1e-9)


def test_a_closing_pair_adds_the_restitution_damping_and_pairs_apart_give_zero(forces):
    overlap, speed = 2e-5, 0.05
    result = forces.evaluate(snapshot_of(2 * RADIUS - overlap, speed), np.array([[1, 0], [0, 2]]))
    assert result["normal_force"][0] == pytest.approx(hertz_by_hand(overlap, speed), rel=1e-9)
    assert result["normal_force"][0] > hertz_by_hand(overlap, 0.0)  # damping resists the approach
    assert result["overlap"][1] == 0.0 and result["normal_force"][1] == 0.0
    assert len(forces.evaluate(snapshot_of(0.01), np.zeros((0, 2), int))["normal_force"]) == 0
