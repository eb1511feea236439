"""Bed preparation: seeded generation without overlap, settling to rest, layering."""
import numpy as np
import pytest

import taichi_dem
from builders import generated_case
from taichi_dem.packing import random_positions, rest_energy_scale, translational_kinetic_energy


def test_random_positions_do_not_overlap_and_stay_inside():
    rng = np.random.default_rng(0)
    radii = np.concatenate([np.full(200, 1e-3), np.full(20, 3e-3)])
    x = random_positions(radii, [0, 0, 0], [0.03, 0.03, 0.03], rng)
    d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(x))
    assert np.all(d >= radii[:, None] + radii[None, :] - 1e-15)
    assert np.all(x - radii[:, None] >= 0) and np.all(x + radii[:, None] <= 0.03)


def brute_force_positions(radii, lower, upper, rng, existing_x, existing_r):
    """Random sequential addition as random_positions defines it (largest first, a
    uniform draw per attempt, rejected on overlap), each draw tested against every
    placed sphere at once with numpy instead of through a cell grid."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    placed_x, placed_r = [np.asarray(existing_x, float).reshape(-1, 3)], [np.asarray(existing_r, float)]
    out = np.zeros((len(radii), 3))
    for idx in np.argsort(-radii, kind="stable"):
        r = radii[idx]
        lo, hi = lower + r, upper - r
        while True:
            p = lo + rng.random(3) * (hi - lo)
            x, radius = np.concatenate(placed_x), np.concatenate(placed_r)
            d = p - x
            if not np.any(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2] < (r + radius) ** 2):
                break
        placed_x.append(p[None])
        placed_r.append(np.array([r]))
        out[idx] = p
    return out


def test_random_positions_are_the_brute_force_draws_bit_for_bit():
    """The cell grid finds every sphere a draw could overlap, and the draws and
    overlap tests are the definition's (the same bed for a seed): beside spheres
    already placed, two sizes, the largest filling a cell's reach."""
    radii = np.random.default_rng(5).permutation(np.concatenate([np.full(300, 1e-3), np.full(40, 2.5e-3)]))
    existing_x = random_positions(np.full(20, 3e-3), [0, 0, 0], [0.03, 0.03, 0.02], np.random.default_rng(6))
    args = (radii, [0, 0, 0.004], [0.03, 0.03, 0.04])
    ours, reference = np.random.default_rng(7), np.random.default_rng(7)
    x = random_positions(*args, ours, existing_x=existing_x, existing_r=np.full(20, 3e-3))
    np.testing.assert_array_equal(x, brute_force_positions(*args, reference, existing_x, np.full(20, 3e-3)))
    assert ours.random() == reference.random()  # as many draws taken


@pytest.mark.slow  # two preparations of a bed; determinism is also checked bitwise in tests/batch and test_checkpoint
def test_same_seed_same_bed_and_bed_at_rest():
    case = taichi_dem.load_case(generated_case())
    a, b = taichi_dem.Simulation(case), taichi_dem.Simulation(case)
    a.prepare()
    b.prepare()
    pa, pb = a.particles(), b.particles()
    np.testing.assert_array_equal(pa["x"], pb["x"])
    np.testing.assert_array_equal(pa["species"], pb["species"])
    assert a.time == 0.0
    snap = a.engine.state.snapshot()
    assert translational_kinetic_energy(snap) < case.preparation.rest_kinetic_energy_ratio * rest_energy_scale(
        snap["mass"], snap["radius"], case.gravity)
    assert pa["x"][:, 2].max() < 0.05  # it fell to the floor
    other = taichi_dem.Simulation(taichi_dem.load_case(generated_case(), overrides=["seed=99"]))
    other.prepare()
    assert not np.array_equal(other.particles()["x"], pa["x"])


def test_layered_bed_puts_the_fines_on_top():
    case = taichi_dem.load_case(generated_case(counts=(80, 24), method="layered"))
    sim = taichi_dem.Simulation(case)
    sim.prepare()
    p = sim.particles()
    fine_z = p["x"][p["species"] == 0, 2]
    coarse_z = p["x"][p["species"] == 1, 2]
    assert np.median(fine_z) > coarse_z.max()
    assert fine_z.min() > np.median(coarse_z)


def test_mixed_bed_interleaves_the_species():
    sim = taichi_dem.Simulation(taichi_dem.load_case(generated_case(counts=(80, 12))))
    sim.prepare()
    p = sim.particles()
    coarse_z = p["x"][p["species"] == 1, 2]
    fine_z = p["x"][p["species"] == 0, 2]
    assert coarse_z.min() < np.median(fine_z) < coarse_z.max()


def test_settling_that_cannot_finish_names_the_options():
    case = taichi_dem.load_case(generated_case(), overrides=["preparation.max_time=0.02", "preparation.min_time=0"])
    with pytest.raises(taichi_dem.UserError, match="preparation.max_time"):
        taichi_dem.Simulation(case).prepare()


def test_preparing_again_starts_from_an_empty_bed():
    # the second preparation must not inherit the first bed's lists or springs (slots
    # beyond the new active count would otherwise still hold pairs)
    sim = taichi_dem.Simulation(taichi_dem.load_case(generated_case(counts=(80, 24), method="layered")))
    sim.prepare()
    sim.prepare()
    sim.step(20)
    p = sim.particles()
    pairs, springs = sim.engine.pairs()
    assert len(p["id"]) == 104 and pairs.max() < 104 and len(pairs) > 0
    contacts = sim.engine.contacts(p)
    d = np.linalg.norm(p["x"][contacts[:, 0]] - p["x"][contacts[:, 1]], axis=1)
    assert np.all(d < p["radius"][contacts[:, 0]] + p["radius"][contacts[:, 1]])


def test_a_saved_bed_loads_back_exactly(tmp_path):
    case = taichi_dem.load_case(generated_case(counts=(40, 8)))
    sim = taichi_dem.Simulation(case)
    sim.prepare()
    sim.save_bed(tmp_path / "bed.csv")
    before = sim.particles()
    again = taichi_dem.Simulation(taichi_dem.load_case(case.to_dict(), overrides=[
        "preparation.method=explicit", f"preparation.file={tmp_path / 'bed.csv'}"]))
    after = again.particles()
    for key in ("species", "x", "v", "omega", "radius"):
        np.testing.assert_array_equal(after[key], before[key])
