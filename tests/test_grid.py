"""Neighbour search: grid lists equal brute force; history survives rebuilds; overflow
is reported, never truncated; a NaN position does not crash the grid."""
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import taichi_dem
from builders import STIFF, SAP, brute_force_pairs, explicit_case, slots_by_id, sphere
from taichi_dem.errors import CapacityError


def polydisperse_case(count, size_ratio, seed, swelling=None, capacity=0, layout="auto", skin_fraction=1.5):
    from taichi_dem.packing import random_positions

    rng = np.random.default_rng(seed)
    r_min = 1e-3
    radii = r_min * (1 + (size_ratio - 1) * rng.random(count))
    # a random non-overlapping packing at solid fraction 0.25: many listed pairs
    side = (np.sum(4 / 3 * np.pi * radii ** 3) / 0.25) ** (1 / 3)
    x = random_positions(radii, [-side / 2] * 3, [side / 2] * 3, rng)
    box = side
    # one species per sphere size band keeps the case small: 4 species
    edges = np.linspace(r_min, r_min * size_ratio, 5)
    band = np.clip(np.searchsorted(edges, radii) - 1, 0, 3)
    species = [{"name": f"s{k}", "material": "m", "radius": float(edges[k] if size_ratio > 1 else r_min),
                "swelling": swelling or {"law": "none"}} for k in range(4)]
    parts = [sphere(p, species=f"s{b}") for p, b in zip(x, band)]
    # a wide skin lists many pairs across cell boundaries; a narrow one leaves most
    # spheres far from their cells' faces, whose neighbouring cells the listing skips
    contact = {"skin_fraction": skin_fraction, "neighbour_capacity": capacity, "grid": layout}
    case = explicit_case(parts, material=SAP, species=species, box=box, contact=contact)
    return taichi_dem.load_case(case)


def listed_pairs(sim):
    pairs, _ = sim.engine.pairs()
    return set(map(tuple, pairs.tolist()))


@pytest.mark.parametrize("layout", ["dense", "hashed"])
@pytest.mark.parametrize("size_ratio", [1.0, 2.0, 4.0])
def test_grid_pairs_equal_brute_force(size_ratio, layout):
    case = polydisperse_case(500, size_ratio, seed=int(size_ratio * 10), layout=layout)
    sim = taichi_dem.Simulation(case)
    assert sim.engine.grid_layout == layout
    p = sim.particles()
    skin = sim.engine.grid.skin[None]
    assert listed_pairs(sim) == brute_force_pairs(p["x"], p["radius"], skin)
    assert len(listed_pairs(sim)) > 100


@pytest.mark.parametrize("size_ratio", [1.0, 4.0])
def test_dense_lists_skip_only_cells_beyond_reach(size_ratio):
    """A narrow skin in a bed of coarse-sized cells: a fine sphere reaches past few of
    its cell's faces, and the lists still hold every pair brute force finds."""
    case = polydisperse_case(800, size_ratio, seed=3, layout="dense", skin_fraction=0.05)
    sim = taichi_dem.Simulation(case)
    rng = np.random.default_rng(4)
    for shuffle in range(3):  # the packing as made, then the spheres moved by up to a cell
        if shuffle:
            x = sim.engine.state.x.to_numpy()
            x += rng.uniform(-1, 1, x.shape) * sim.engine.grid.cell_size[None]
            sim.engine.state.x.from_numpy(x)
            sim.engine.compute_loads()
        p = sim.particles()
        assert listed_pairs(sim) == brute_force_pairs(p["x"], p["radius"], sim.engine.grid.skin[None])


@pytest.mark.parametrize("layout", ["dense", "hashed"])
def test_grid_pairs_equal_brute_force_after_swelling(layout):
    swelling = {"law": "exponential", "rate": 5.0, "diameter_ratio": 2.0}
    case = polydisperse_case(300, 4.0, seed=7, swelling=swelling, layout=layout)
    sim = taichi_dem.Simulation(case)
    r0 = sim.particles()["radius"].copy()
    sim.step(400)
    p = sim.particles()
    assert np.all(p["radius"] > 1.05 * r0)  # the bed grew
    assert sim.engine.grid.rebuild_count[None] > 1  # growth used up the skin
    sim.engine.compute_loads()  # a fresh build at the current state
    assert listed_pairs(sim) == brute_force_pairs(p["x"], p["radius"], sim.engine.grid.skin[None])


def test_spheres_outside_a_dense_grid_still_find_each_other():
    # an open-topped box: two touching spheres far above it are clamped into the top
    # cells and must still be listed
    parts = [sphere((0, 0, 0.05)), sphere((0, 0, 0.07)), sphere((0, 0, -0.09))]
    case = explicit_case(parts, box=0.1, walls=["z-"], contact={"grid": "dense"})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    assert (0, 1) not in listed_pairs(sim)
    x = sim.engine.state.x.to_numpy()
    slot = slots_by_id(sim.engine)
    x[slot[0]] = (0.0, 0.0, 0.5)
    x[slot[1]] = (0.0, 0.0, 0.5 + 3.9e-3)
    sim.engine.state.x.from_numpy(x)
    sim.engine.compute_loads()
    assert (0, 1) in listed_pairs(sim)


def test_overflowing_neighbour_list_raises_with_the_option_to_raise():
    case = polydisperse_case(500, 4.0, seed=1, capacity=1)
    with pytest.raises(CapacityError, match="contact.neighbour_capacity"):
        taichi_dem.Simulation(case)


def sticking_pair():
    material = dict(STIFF, friction=1.0, restitution=0.9)
    r = 2e-3
    # sphere 1 lands on sphere 0 with a tangential slip: the contact lasts ~90 steps
    parts = [sphere((0, 0, 0)), sphere((0, 0, 2.0001 * r), v=(2e-3, 0, -0.1))]
    case = explicit_case(parts, material=material, time={"step": 5e-6})
    return taichi_dem.Simulation(taichi_dem.load_case(case))


def springs_by_pair(sim):
    pairs, springs = sim.engine.pairs()
    return {tuple(p): s.copy() for p, s in zip(pairs.tolist(), springs)}


def test_contact_history_is_carried_across_a_rebuild():
    sim = sticking_pair()
    sim.step(40)
    before = springs_by_pair(sim)
    assert np.linalg.norm(before[(0, 1)]) > 0
    rebuilds = sim.engine.grid.rebuild_count[None]
    sim.engine.spheres_moved()  # force the next step to rebuild
    sim.engine.compute_loads()
    assert sim.engine.grid.rebuild_count[None] == rebuilds + 1
    after = springs_by_pair(sim)
    np.testing.assert_array_equal(after[(0, 1)], before[(0, 1)])


def test_spring_is_zeroed_when_the_pair_separates():
    sim = sticking_pair()
    sim.step(40)
    assert np.linalg.norm(springs_by_pair(sim)[(0, 1)]) > 0
    sim.step(260)  # the contact has ended; the pair is still within the skin
    p = sim.particles()
    assert np.linalg.norm(p["x"][1] - p["x"][0]) > p["radius"].sum()
    springs = springs_by_pair(sim)
    assert (0, 1) in springs
    np.testing.assert_array_equal(springs[(0, 1)], 0.0)


def test_nan_position_does_not_crash_the_grid_in_debug_mode(tmp_path):
    script = textwrap.dedent(f"""
        import sys; sys.path.insert(0, {str(tmp_path.parent)!r})
        import numpy as np
        from taichi_dem.runtime import ensure_taichi
        ensure_taichi("cpu", debug=True)
        sys.path.insert(0, {str(__import__('pathlib').Path(__file__).parent)!r})
        import taichi_dem
        from builders import explicit_case, sphere
        sim = taichi_dem.Simulation(taichi_dem.load_case(explicit_case(
            [sphere((0, 0, 0)), sphere((0.01, 0, 0))], walls=["z-"])))
        x = sim.engine.state.x.to_numpy(); x[0] = np.nan
        sim.engine.state.x.from_numpy(x)
        try:  # the step's list build meets the NaN before the runaway check halts the launch
            sim.step(5)
        except taichi_dem.StabilityError as exc:
            print("GUARD:", exc)
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "GUARD:" in result.stdout and "sphere id 1 has a non-finite or runaway position" in result.stdout
