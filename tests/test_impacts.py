"""Physics against closed forms: Hertz impacts, restitution, friction, rolling,
momentum, free fall (SPEC.md section 1), each on both execution paths (``mode``)."""
import math

import numpy as np
import pytest

import taichi_dem
from builders import STIFF, WALL, explicit_case, hertz_duration, hertz_peak_overlap, mass_of, sphere
from taichi_dem.contact.model import effective_youngs
from taichi_dem.config import Material

R = 2e-3
V = 0.5


def track(sim, steps, every=1):
    """Run ``steps`` steps, recording particles() after every ``every`` steps."""
    out = []
    for _ in range(steps // every):
        sim.step(every)
        out.append(sim.particles())
    return out


def pair_sim(restitution, friction=0.3, v=V, dt_fraction=None, offset=(0, 0), spin=(0, 0, 0), arch="cpu",
             mode="fused"):
    material = dict(STIFF, restitution=restitution, friction=friction)
    gap = 1.0001 * R
    particles = [sphere((-gap, 0, 0), (v / 2, 0, 0)), sphere((gap, offset[0], offset[1]), (-v / 2, 0, 0), spin)]
    m = mass_of(R, material["density"])
    y = effective_youngs(Material(**material), Material(**material))
    duration = hertz_duration(m / 2, R / 2, y, v)
    case = taichi_dem.load_case(explicit_case(particles, material=material, time={"step": dt_fraction or duration / 400},
                                              execution={"mode": mode}))
    return taichi_dem.Simulation(case, arch=arch), duration, hertz_peak_overlap(m / 2, R / 2, y, v)


def overlap_history(records):
    return np.array([2 * R - np.linalg.norm(p["x"][0] - p["x"][1]) for p in records])


def elastic_pair_impact(arch="cpu", mode="fused") -> dict:
    """The elastic pair impact, measured (time in contact, peak overlap, separation
    speed after it) beside Hertz's closed forms and the approach speed."""
    sim, duration, peak = pair_sim(restitution=1.0, arch=arch, mode=mode)
    records = track(sim, 520)
    overlap = overlap_history(records)
    return {"duration": float((overlap > 0).sum() * sim.dt), "peak_overlap": float(overlap.max()),
            "separation_speed": float(records[-1]["v"][1, 0] - records[-1]["v"][0, 0]),
            "hertz_duration": duration, "hertz_peak_overlap": peak, "approach_speed": V}


def check_elastic_impact(impact: dict) -> None:
    """Duration and peak overlap within 1 % of Hertz (and, for a pair, the separation
    speed within 0.1 % of the approach speed)."""
    assert impact["duration"] == pytest.approx(impact["hertz_duration"], rel=0.01)
    assert impact["peak_overlap"] == pytest.approx(impact["hertz_peak_overlap"], rel=0.01)
    if "separation_speed" in impact:
        assert impact["separation_speed"] == pytest.approx(impact["approach_speed"], rel=1e-3)


def test_elastic_pair_impact_matches_hertz_duration_and_peak_overlap(mode):
    check_elastic_impact(elastic_pair_impact(mode=mode))


@pytest.mark.parametrize("restitution", [0.2, 0.5, 0.8, 0.95])
def test_pair_rebound_speed_equals_restitution(restitution, mode):
    sim, duration, _ = pair_sim(restitution, mode=mode)
    sim.step(600)
    p = sim.particles()
    separation_speed = p["v"][1, 0] - p["v"][0, 0]
    assert separation_speed == pytest.approx(restitution * V, rel=0.01)


def wall_sim(restitution, v=(0.0, 0.0, -V), friction=0.3, omega=(0, 0, 0), gravity=(0, 0, 0), steps_per_contact=400,
             z0=None, clip=False, arch="cpu", mode="fused"):
    material = dict(STIFF, restitution=restitution, friction=friction)
    wall = dict(WALL, restitution=restitution, friction=friction)
    box = 0.05
    z = -box + (1.0001 * R if z0 is None else z0)
    y = effective_youngs(Material(**material), Material(**wall))
    m = mass_of(R, material["density"])
    speed = max(abs(v[2]), 1e-3)
    duration = hertz_duration(m, R, y, speed)
    case = explicit_case([sphere((0, 0, z), v, omega)], material=material, wall_material=wall, walls=["z-"],
                         box=box, gravity=gravity, time={"step": duration / steps_per_contact},
                         contact={"clip_normal_force": clip}, execution={"mode": mode})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case), arch=arch)
    return sim, duration, hertz_peak_overlap(m, R, y, speed), -box


def elastic_wall_impact(arch="cpu", mode="fused") -> dict:
    """The elastic wall impact, measured (time in contact, peak overlap) beside
    Hertz's closed forms."""
    sim, duration, peak, floor = wall_sim(1.0, arch=arch, mode=mode)
    records = track(sim, 520)
    overlap = np.array([R - (p["x"][0, 2] - floor) for p in records])
    return {"duration": float((overlap > 0).sum() * sim.dt), "peak_overlap": float(overlap.max()),
            "hertz_duration": duration, "hertz_peak_overlap": peak}


def test_elastic_wall_impact_matches_hertz(mode):
    check_elastic_impact(elastic_wall_impact(mode=mode))


@pytest.mark.parametrize("restitution", [0.3, 0.5, 0.9])
def test_wall_rebound_speed_equals_restitution(restitution, mode):
    sim, duration, _, _ = wall_sim(restitution, mode=mode)
    sim.step(600)
    assert sim.particles()["v"][0, 2] == pytest.approx(restitution * V, rel=0.01)


@pytest.mark.parametrize("restitution", [0.5, 1.0])
def test_oblique_wall_impact_slides_at_the_friction_limit_and_spins(restitution, mode):
    # vt > 7/2 mu (1+e) vn: the contact slides throughout, so the tangential impulse is
    # mu times the normal impulse.  The cap is mu |F_n|; with the default unclipped F_n
    # the tensile end of a damped contact adds to |F_n| (not to the normal impulse), so
    # this check clips F_n at zero, making mu |F_n| integrate to mu x normal impulse.
    mu, e, vn, vt = 0.3, restitution, V, 2.0
    sim, duration, _, _ = wall_sim(e, v=(vt, 0.0, -vn), friction=mu, clip=True, mode=mode)
    sim.step(700)
    p = sim.particles()
    normal_change = p["v"][0, 2] + vn
    assert normal_change > vn  # it rebounded
    tangential_change = vt - p["v"][0, 0]
    if restitution == 1.0:
        assert tangential_change == pytest.approx(mu * normal_change, rel=2e-3)
    else:
        # As in LIGGGHTS the cap applies to the elastic part only: in the few steps at
        # the ends of the contact where the spring is below the (small) cap, damping
        # -gamma_t v_t is added on top, so the impulse exceeds mu x normal impulse a little.
        assert mu * normal_change < tangential_change < 1.1 * mu * normal_change
    # Spin from the friction torque about the contact point: I dw = c F_t dt, c ~ r.
    expected_spin = 2.5 * tangential_change / R
    assert p["omega"][0, 1] == pytest.approx(expected_spin, rel=0.03)
    assert abs(p["omega"][0, 0]) < 1e-9 and abs(p["omega"][0, 2]) < 1e-9


def test_sphere_sliding_on_the_floor_ends_rolling_at_five_sevenths_speed(mode):
    v0, mu, g = 0.5, 0.3, 9.81
    sim, duration, _, _ = wall_sim(0.5, v=(v0, 0.0, 0.0), friction=mu, gravity=(0, 0, -g), z0=R,
                                   steps_per_contact=60, mode=mode)
    roll_time = 2 * v0 / (7 * mu * g)
    sim.step(int(3 * roll_time / sim.dt))
    p = sim.particles()
    assert p["v"][0, 0] == pytest.approx(5 / 7 * v0, rel=0.01)
    # Rolling: contact point at rest, w_y r = v_x.
    assert p["omega"][0, 1] * R == pytest.approx(p["v"][0, 0], rel=0.01)


def test_pair_impact_conserves_linear_and_angular_momentum(mode):
    sim, duration, _ = pair_sim(0.5, friction=0.4, offset=(0.8 * R, 0.3 * R), spin=(50.0, -20.0, 10.0), mode=mode)
    before = sim.particles()

    def momenta(p):
        m = p["mass"][:, None]
        linear = (m * p["v"]).sum(axis=0)
        inertia = 0.4 * p["mass"][:, None] * p["radius"][:, None] ** 2
        angular = (np.cross(p["x"], m * p["v"]) + inertia * p["omega"]).sum(axis=0)
        return linear, angular

    l0, a0 = momenta(before)
    sim.step(600)
    after = sim.particles()
    assert np.linalg.norm(after["omega"]) > 0  # the contact did exert torque
    l1, a1 = momenta(after)
    scale_l = np.abs(before["mass"][:, None] * before["v"]).sum()
    assert np.allclose(l1, l0, atol=1e-12 * scale_l)
    scale_a = np.linalg.norm(np.cross(before["x"], before["mass"][:, None] * before["v"])).sum() + np.abs(a0).sum()
    assert np.allclose(a1, a0, atol=1e-6 * scale_a)


def test_free_fall_is_exact_under_velocity_verlet(mode):
    g = 9.81
    case = explicit_case([sphere((0, 0, 0.0), (0.1, 0, 0.3))], gravity=(0, 0, -g), box=10.0, time={"step": 1e-4},
                         execution={"mode": mode})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    sim.step(4000)
    t = sim.time
    p = sim.particles()
    assert t == pytest.approx(0.4)
    assert p["x"][0, 2] == pytest.approx(0.3 * t - 0.5 * g * t * t, abs=1e-12)
    assert p["x"][0, 0] == pytest.approx(0.1 * t, abs=1e-12)
    assert p["v"][0, 2] == pytest.approx(0.3 - g * t, abs=1e-12)
