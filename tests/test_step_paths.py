"""The paths of the one step list (step.py, engine.py) against each other: the fused
launcher on one worker, the fused launcher on a team of two workers, and the parallel
launcher.

A swelling bed of 300 spheres (two sizes, six walls, gravity) is soaked on each path,
on a dense grid (renumbered in cell order at every build) and on a hashed grid with
host-side spatial sorting, and compared with the fused path on one worker sphere by
sphere (positions, velocities, spins) and pair by pair (listed pairs and springs).

Until the first contacts the paths are bit-identical (checked at 10 steps).  After
that they differ by round-off only: the launchers compile the same phases into
different kernels (one loop over many steps against one kernel per run of phases),
and Taichi compiles with fast math, so the compiler may contract and order the
floating-point operations of the contact law differently in each; on more threads,
and on a GPU, the parallel pair loop's atomic additions also sum in the order the
threads reach them; on a team, a sphere takes the loads of its pairs listed by
another worker after its own (partner_loads.py).  Contacts amplify the last-bit differences.  Measured on this bed,
after 300 steps: positions 0.8-1.9e-11 radii, velocities 2-5e-11 of the largest
speed, spins 1.4e-11 of the largest spin, springs 2e-9 of the largest spring, the same
pairs listed and the same 97 rebuilds; the differences grow about 100x per 300 steps
(4e-9 radii at 1,000 steps).  The bounds below sit 50-100x above the measured values.
A planted fault in either launcher (an extra half kick, a kick merged twice or not at
all) moves velocities by g dt / 2 per step, orders of magnitude beyond the bounds.
"""
import numpy as np
import pytest

import taichi_dem
from builders import SAP, WALL
from taichi_dem.runtime import cpu_threads
from taichi_dem.packing import random_positions

SPHERES = 300
STEPS = 300


PATHS = {"fused": ("fused", 1), "team": ("fused", 2), "parallel": ("parallel", 1)}


def swelling_bed(mode: str, grid: str, workers: int = 1) -> dict:
    rng = np.random.default_rng(5)
    radius = np.where(np.arange(SPHERES) % 5 == 0, 3e-3, 2e-3)
    x = random_positions(radius, [0, 0, 0], [0.04, 0.04, 0.06], rng)
    particles = [{"species": "coarse" if r > 2.5e-3 else "fine", "x": p.tolist()} for p, r in zip(x, radius)]
    swelling = {"law": "exponential", "rate": 2.0, "diameter_ratio": 1.5}
    return {"name": "paths", "box": {"lower": [0, 0, 0], "upper": [0.04, 0.04, 0.1]},
            "gravity": [0, 0, -9.81], "materials": {"sap": SAP, "wall": WALL},
            "species": [{"name": "fine", "material": "sap", "radius": 2e-3, "swelling": swelling},
                        {"name": "coarse", "material": "sap", "radius": 3e-3, "swelling": swelling}],
            "preparation": {"method": "explicit", "particles": particles},
            "time": {"soak": 1.0}, "output": {"renders": False, "plots": False},
            "contact": {"grid": grid},
            "execution": {"mode": mode, "workers": workers, "spatial_sort": "on" if grid == "hashed" else "auto",
                          "sort_interval": 50}}


def state_of(sim) -> dict:
    out = dict(sim.particles())
    pairs, springs = sim.engine.pairs()
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    out["pairs"], out["springs"] = pairs[order], springs[order]
    out["rebuilds"] = int(sim.engine.grid.rebuild_count[None])
    return out


@pytest.fixture(scope="module", params=["dense", "hashed"])
def both_paths(request):
    """Each path's state at 10 and at 300 steps; "team" runs on min(2, the pool's
    threads) workers (one on a one-core machine, where its tests skip)."""
    sims = {}
    for path, (mode, workers) in PATHS.items():
        sims[path] = taichi_dem.Simulation(taichi_dem.load_case(swelling_bed(mode, request.param, workers)))
        engine = sims[path].engine
        assert engine.mode == mode and engine.grid_layout == request.param
        assert engine.workers == min(workers, cpu_threads())
    early = {}
    for mode, sim in sims.items():
        sim.step(10)
        early[mode] = state_of(sim)
        sim.step(STEPS - 10)
    late = {mode: state_of(sim) for mode, sim in sims.items()}
    late["team"]["handed_over"] = handed_over(sims["team"].engine)
    for sim in sims.values():
        sim.close()
    return early, late


@pytest.mark.parametrize("path", ["team", "parallel"])
def test_the_paths_are_bit_identical_before_the_first_contacts(both_paths, path):
    skip_a_team_of_one(path)
    early, _ = both_paths
    fused, parallel = early["fused"], early[path]
    for key in ("x", "v", "omega", "radius", "mass"):
        np.testing.assert_array_equal(fused[key], parallel[key], err_msg=key)


@pytest.mark.parametrize("path", ["team", "parallel"])
def test_the_paths_agree_to_round_off_through_contacts_rebuilds_and_renumbering(both_paths, path):
    skip_a_team_of_one(path)
    _, late = both_paths
    fused, parallel = late["fused"], late[path]
    assert fused["rebuilds"] == parallel["rebuilds"] > 20  # the swelling used the skin up many times
    assert len(fused["pairs"]) > 1000 and len(taichi_dem_contacts(fused)) > 300
    np.testing.assert_array_equal(fused["radius"], parallel["radius"])
    np.testing.assert_array_equal(fused["pairs"], parallel["pairs"])
    r = 2e-3
    assert np.abs(fused["x"] - parallel["x"]).max() < 1e-9 * r
    assert np.abs(fused["v"] - parallel["v"]).max() < 1e-9 * np.abs(fused["v"]).max()
    assert np.abs(fused["omega"] - parallel["omega"]).max() < 1e-9 * np.abs(fused["omega"]).max()
    assert np.abs(fused["springs"] - parallel["springs"]).max() < 1e-7 * np.abs(fused["springs"]).max()


def test_the_same_case_run_again_is_the_same_run_bit_for_bit(both_paths, request):
    """What lets a study run a case once for every group that shows it
    (study/matrix.py, CaseSpec.same_run_as): a second engine on the same case, in the
    same process, ends the soak where the first did, to the last bit."""
    _, late = both_paths
    grid = request.node.callspec.params["both_paths"]
    sim = taichi_dem.Simulation(taichi_dem.load_case(swelling_bed("fused", grid, 1)))
    sim.step(10)  # as the first did: on the hashed grid the host sorts between launches
    sim.step(STEPS - 10)
    again = state_of(sim)
    sim.close()
    assert again["rebuilds"] == late["fused"]["rebuilds"] > 20
    for key in ("x", "v", "omega", "radius", "mass", "pairs", "springs"):
        np.testing.assert_array_equal(again[key], late["fused"][key], err_msg=key)


def handed_over(engine) -> dict:
    """What a team's partner loads hold after a launch, and how many listed pairs join
    the two workers' slots."""
    pairs, _ = engine.grid.pairs()
    half = int(engine.stepper.bounds.to_numpy()[1]) if engine.workers > 1 else 0
    loads = engine.partner_loads
    held = max(np.abs(loads.force.to_numpy()).max(), np.abs(loads.torque.to_numpy()).max()) if engine.workers > 1 else 0
    return {"held": held, "joining": int(np.sum((pairs[:, 0] < half) & (pairs[:, 1] >= half)))}


def test_a_team_hands_the_loads_of_pairs_across_its_workers_over_within_the_step(both_paths):
    skip_a_team_of_one("team")
    _, late = both_paths
    assert late["team"]["handed_over"]["joining"] > 10  # pairs the workers share were listed
    assert late["team"]["handed_over"]["held"] == 0.0  # and every load they held was collected


def skip_a_team_of_one(path: str) -> None:
    if path == "team" and cpu_threads() < 2:
        pytest.skip("a team needs two threads in Taichi's pool")


def taichi_dem_contacts(state: dict) -> np.ndarray:
    """Listed pairs that overlap in ``state``."""
    p = state["pairs"]
    d = np.linalg.norm(state["x"][p[:, 0]] - state["x"][p[:, 1]], axis=1)
    return p[d < state["radius"][p[:, 0]] + state["radius"][p[:, 1]]]


def test_the_step_order_is_the_documented_one():
    """engine.py's docstring states the step; the list the launchers run is it."""
    import re

    from taichi_dem import engine as engine_module
    from taichi_dem.step import Group

    from taichi_dem.engine import Engine

    case = taichi_dem.load_case(swelling_bed("fused", "dense"))
    engine = Engine(case, case.particle_count())  # the list, without compiling a launch
    names = [item.name for item in engine.step_phases()]
    documented = re.search(r"The step, in order:\n(.*?)\n(?:and|\n)", engine_module.__doc__, re.S).group(1)
    assert names == [w for w in re.split(r"[\s\->]+", documented) if w]
    rebuild = next(item for item in engine.step_phases() if isinstance(item, Group))
    assert rebuild.name == "rebuild_if_due" and [p.name for p in rebuild.phases][-2:] == ["list_near_walls",
                                                                                         "finish_build"]
    engine.close()
