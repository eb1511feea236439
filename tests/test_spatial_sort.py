"""Spatial sorting (Engine.spatial_sort): spheres renumbered in cell order keep their
ids, their state, their neighbour pairs and their tangential springs; a sorted run is
the unsorted run up to the order of floating-point sums."""
import numpy as np
import pytest

import taichi_dem
from builders import STIFF, brute_force_pairs, explicit_case, generated_case, sphere
from test_grid import polydisperse_case


def with_sorting(case, mode, interval=1000, grid=None):
    extra = [f"contact.grid={grid}"] if grid else []
    return taichi_dem.load_case(case.to_dict(), overrides=[f"execution.spatial_sort={mode}",
                                                           f"execution.sort_interval={interval}"] + extra)


def swelling_bed():
    """A hashed grid: it keeps slot order between host sorts (a dense grid renumbers
    the spheres at every build, tested below)."""
    swelling = {"law": "exponential", "rate": 5.0, "diameter_ratio": 2.0}
    return polydisperse_case(300, 4.0, seed=7, swelling=swelling, layout="hashed")


@pytest.mark.parametrize("renumbering", ["host sort", "dense builds"])
@pytest.mark.parametrize("mode", ["fused", "parallel"])
def test_sorted_run_equals_unsorted_run(mode, renumbering):
    base = taichi_dem.load_case(swelling_bed().to_dict(), overrides=[f"execution.mode={mode}"])
    plain = taichi_dem.Simulation(with_sorting(base, "off"))
    if renumbering == "host sort":
        sorted_ = taichi_dem.Simulation(with_sorting(base, "on", interval=25))
    else:
        sorted_ = taichi_dem.Simulation(with_sorting(base, "off", grid="dense"))
        assert sorted_.engine.grid.renumbers and not plain.engine.grid.renumbers
    plain.step(300)
    sorted_.step(300)
    assert not np.array_equal(sorted_.engine.state.ids(), np.arange(300))  # slots were renumbered
    a, b = plain.particles(), sorted_.particles()
    np.testing.assert_array_equal(a["id"], b["id"])
    np.testing.assert_array_equal(a["species"], b["species"])
    scale = np.abs(a["x"] - a["x"][0]).max()
    assert np.abs(a["x"] - b["x"]).max() < 1e-9 * scale
    assert np.abs(a["v"] - b["v"]).max() < 1e-7 * np.abs(a["v"]).max()
    np.testing.assert_allclose(b["radius"], a["radius"], rtol=1e-14)
    pa, sa = plain.engine.pairs()
    pb, sb = sorted_.engine.pairs()
    order_a, order_b = np.lexsort(pa.T[::-1]), np.lexsort(pb.T[::-1])
    np.testing.assert_array_equal(pa[order_a], pb[order_b])
    np.testing.assert_allclose(sb[order_b], sa[order_a], atol=1e-9 * np.abs(sa).max())


def test_pairs_survive_a_sort_and_a_rebuild_from_sorted_slots_equals_brute_force():
    sim = taichi_dem.Simulation(with_sorting(swelling_bed(), "on"))
    sim.step(50)
    listed = lambda: set(map(tuple, sim.engine.pairs()[0].tolist()))
    before = listed()
    sim.engine.spatial_sort()
    assert not np.array_equal(sim.engine.state.ids(), np.arange(300))
    assert listed() == before  # the same pairs, renumbered
    sim.engine.compute_loads()  # a fresh build from the sorted slots
    p = sim.particles()
    assert listed() == brute_force_pairs(p["x"], p["radius"], sim.engine.grid.skin[None])
    contacts = sim.engine.contacts(p)
    d = np.linalg.norm(p["x"][contacts[:, 0]] - p["x"][contacts[:, 1]], axis=1)
    assert len(contacts) > 0 and np.all(d < p["radius"][contacts[:, 0]] + p["radius"][contacts[:, 1]])


def test_a_sort_that_flips_a_sticking_pair_keeps_its_spring():
    # sphere 0 lands on sphere 1 with a slip; swapping their slots stores the pair the
    # other way round, so its spring must change sign
    material = dict(STIFF, friction=1.0, restitution=0.9)
    r = 2e-3
    parts = [sphere((0, 0, 2.0001 * r), v=(2e-3, 0, -0.1)), sphere((0, 0, 0))]
    case = taichi_dem.load_case(explicit_case(parts, material=material, time={"step": 5e-6}))
    plain, flipped = taichi_dem.Simulation(with_sorting(case, "off")), taichi_dem.Simulation(with_sorting(case, "off"))
    plain.step(40)
    flipped.step(40)
    before = flipped.engine.pairs()[1][0].copy()
    assert np.linalg.norm(before) > 0
    flipped.engine.renumber(np.array([1, 0]))
    assert flipped.engine.state.ids().tolist() == [1, 0]
    np.testing.assert_array_equal(flipped.engine.pairs()[1][0], before)
    np.testing.assert_array_equal(-flipped.engine.grid.pairs()[1][0], before)  # stored as seen from slot 0 = id 1
    plain.step(200)  # through the rest of the contact and beyond
    flipped.step(200)
    a, b = plain.particles(), flipped.particles()
    for key in ("x", "v", "omega"):
        np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-15)


def test_layered_preparation_keeps_ids_by_layer_with_sorting():
    case = taichi_dem.load_case(generated_case(counts=(80, 24), method="layered"),
                                overrides=["execution.spatial_sort=on", "execution.sort_interval=50"])
    sim = taichi_dem.Simulation(case)
    sim.prepare()
    assert not np.array_equal(sim.engine.state.ids(), np.arange(104))
    p = sim.particles()
    # order = coarse (bottom) then fine: ids 0-23 are the first layer's 24 coarse
    coarse = case.species_index("coarse")
    assert np.all(p["species"][:24] == coarse) and np.all(p["species"][24:] != coarse)
    assert p["x"][:24, 2].mean() < p["x"][24:, 2].mean()


def test_auto_sorts_only_large_beds():
    from taichi_dem.engine import sorting_on

    case = swelling_bed()
    assert not sorting_on(case, 300)
    assert sorting_on(case, case.execution.sort_above)
    assert sorting_on(with_sorting(case, "on"), 300)
    assert not sorting_on(with_sorting(case, "off"), 10 ** 7)


def test_dense_builds_carry_a_flipped_sticking_pair_spring():
    # sphere 0 lands on sphere 1 with a slip: a dense build puts the lower sphere, id 1,
    # in the first slot; mid-contact the slots are swapped back, so the next build flips
    # the stored pair and must negate its spring. With a build forced every 10 steps
    # through the contact, the run must equal the hashed grid's.
    material = dict(STIFF, friction=1.0, restitution=0.9)
    r = 2e-3
    parts = [sphere((0, 0, 2.0001 * r), v=(2e-3, 0, -0.1)), sphere((0, 0, 0))]
    runs = {}
    for grid in ("hashed", "dense"):
        case = taichi_dem.load_case(explicit_case(parts, material=material, time={"step": 5e-6},
                                                  contact={"grid": grid}))
        sim = taichi_dem.Simulation(case)
        assert sim.engine.grid.renumbers == (grid == "dense")
        for k in range(30):
            if grid == "dense" and k == 4:  # mid-contact: swap the slots on the host, so that
                sim.engine.renumber(np.array([1, 0]))  # the next build must flip the pair back
                assert sim.engine.state.ids().tolist() == [0, 1]
            sim.engine.spheres_moved()  # rebuild at the next step
            sim.step(10)
        if grid == "dense":
            assert sim.engine.state.ids().tolist() == [1, 0]
        runs[grid] = sim.particles()
    assert np.abs(runs["hashed"]["omega"]).max() > 0  # the slip spun the spheres
    for key in ("x", "v", "omega"):
        np.testing.assert_allclose(runs["dense"][key], runs["hashed"][key], rtol=1e-12, atol=1e-15)
