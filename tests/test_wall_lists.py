"""contact.skip_far_walls: each list build marks the walls a sphere is near, and a step
checks only those.  Exact up to round-off: the two paths compile to different code
(Taichi's fast math lets LLVM contract and reorder differently), so they part by a few
ulps per step, where one missed wall contact would change a velocity by about g dt
(4e-3 m/s) at once."""
import math

import numpy as np
import pytest

import taichi_dem
from builders import SAP, STIFF, WALL, explicit_case, generated_case, mass_of, slots_by_id, sphere


@pytest.fixture(scope="module")
def settled_bed(tmp_path_factory):
    sim = taichi_dem.Simulation(taichi_dem.load_case(generated_case(counts=(60, 10))))
    sim.prepare()
    path = tmp_path_factory.mktemp("walls") / "bed.csv"
    sim.save_bed(path)
    sim.close()
    return path


def soak(bed, skip: bool, mode: str, steps: int = 50) -> dict:
    case = generated_case(counts=(60, 10), contact={"skip_far_walls": skip}, execution={"mode": mode})
    case["preparation"] = {"method": "explicit", "file": str(bed)}
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    sim.step(steps)
    out = dict(sim.particles())
    out["near"] = sim.engine.walls.near.to_numpy()[np.argsort(sim.engine.state.ids())]
    sim.close()
    return out


@pytest.mark.slow  # settles a bed first; the wall lists are tested fast by the tests below
@pytest.mark.parametrize("mode", ["fused", "parallel"])
def test_skipping_far_walls_changes_nothing_but_round_off(settled_bed, mode):
    listed, every = soak(settled_bed, True, mode), soak(settled_bed, False, mode)
    assert (listed["x"][:, 2] - listed["radius"] < 1e-4).any()  # the bed rests on the floor
    np.testing.assert_allclose(listed["x"], every["x"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(listed["v"], every["v"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(listed["omega"], every["omega"], rtol=0, atol=1e-9)
    # and it does skip: most spheres of the settled bed are near no side wall
    side_bits = 0b001111  # x-, x+, y-, y+ (wall slots 0-3)
    assert (listed["near"] & side_bits == 0).mean() > 0.3
    assert (every["near"] == listed["near"]).all()  # the marks are kept either way


def test_a_sphere_lists_only_the_walls_within_reach():
    r = 2e-3
    particles = [sphere((0.0, 0.0, -0.1 + 1.5 * r)),  # resting near the floor (z-)
                 sphere((0.0, 0.0, 0.0)),              # in the middle of the box
                 sphere((-0.1 + 1.2 * r, 0.05, 0.05))]  # near x-
    case = explicit_case(particles, material=SAP, wall_material=WALL, walls=["x-", "x+", "y-", "y+", "z-"])
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    sim.step(1)
    near = sim.engine.walls.near.to_numpy()[np.argsort(sim.engine.state.ids())]
    names = ["x-", "x+", "y-", "y+", "z-", "z+"]
    listed = [{names[s] for s in range(6) if near[k] >> s & 1} for k in range(3)]
    assert listed == [{"z-"}, set(), {"x-"}]


def soak_pair(skip: bool, particles, steps: int, swap_after=None, grid="hashed") -> dict:
    """Spheres without gravity in a box with a floor; optionally a host renumbering
    (slots swapped) after ``swap_after`` steps, between two list builds."""
    case = explicit_case(particles, material=SAP, wall_material=WALL, walls=["z-"],
                         contact={"skip_far_walls": skip, "grid": grid})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    if swap_after is not None:
        sim.step(swap_after)
        sim.engine.renumber(np.array([1, 0]))
        steps -= swap_after
    sim.step(steps)
    p = sim.particles()
    sim.close()
    return p


def test_a_sphere_flying_into_a_wall_between_builds_bounces_the_same():
    """It starts three skins (0.4 r each) off the floor at 0.3 m/s: lists are rebuilt on
    the way, and the floor must be listed by the time it arrives."""
    r = 2e-3
    particles = [sphere((0, 0, -0.1 + r + 3 * 0.4 * r), v=(0, 0, -0.3))]
    listed, every = soak_pair(True, particles, 4000), soak_pair(False, particles, 4000)
    assert every["v"][0, 2] > 0  # it bounced
    np.testing.assert_allclose(listed["v"], every["v"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("grid", ["hashed", "dense"])
def test_a_host_renumbering_moves_the_wall_marks_with_the_spheres(grid):
    """Slot 0 nears the floor, slot 1 floats mid-box; after the slots are swapped on the
    host the floor must stay listed for the sphere that nears it."""
    r = 2e-3
    particles = [sphere((0, 0, -0.1 + 1.05 * r), v=(0, 0, -0.01)), sphere((0.05, 0.05, 0.0))]
    listed = soak_pair(True, particles, 400, swap_after=10, grid=grid)
    every = soak_pair(False, particles, 400, swap_after=10, grid=grid)
    assert every["v"][0, 2] > 0  # it bounced
    np.testing.assert_allclose(listed["v"], every["v"], rtol=0, atol=1e-9)


@pytest.mark.parametrize("mode", ["fused", "parallel"])
@pytest.mark.parametrize("skip", [True, False])
def test_the_loads_before_the_first_step_are_the_resting_contacts_hertz_forces(skip, mode):
    """An explicit bed is loaded, its lists built and its loads taken (compute_loads)
    before the first step: a sphere resting on the floor and a second one resting on
    it get their weights plus the Hertz forces of both overlaps, worked by hand, and
    nothing moves: not a position, not a velocity, not the step count."""
    r, floor, wall_overlap, pair_overlap, g = 2e-3, -0.1, 2e-5, 3e-5, 9.81
    low = floor + r - wall_overlap
    parts = [sphere((0.0, 0.0, low)), sphere((0.0, 0.0, low + 2 * r - pair_overlap)), sphere((0.05, 0.05, 0.0))]
    case = explicit_case(parts, radius=r, gravity=(0.0, 0.0, -g), walls=["z-"],
                         contact={"skip_far_walls": skip}, execution={"mode": mode})
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    engine = sim.engine
    slot = slots_by_id(engine)
    loaded = engine.state.force.to_numpy()  # the loads the bed's loading took
    before = {name: getattr(engine.state, name).to_numpy() for name in ("x", "v", "omega")}
    steps = int(engine.stepper.steps_done[None])
    engine.compute_loads()  # again, from the state as loaded: the same loads
    force = engine.state.force.to_numpy()
    np.testing.assert_array_equal(force, loaded)
    for name, values in before.items():
        np.testing.assert_array_equal(getattr(engine.state, name).to_numpy(), values)
    assert int(engine.stepper.steps_done[None]) == steps

    def youngs(a, b):
        return 1.0 / ((1 - a["poisson_ratio"] ** 2) / a["youngs_modulus"] + (1 - b["poisson_ratio"] ** 2)
                      / b["youngs_modulus"])

    weight = mass_of(r, STIFF["density"]) * g
    on_floor = 4 / 3 * youngs(STIFF, WALL) * math.sqrt(r * wall_overlap) * wall_overlap
    on_pair = 4 / 3 * youngs(STIFF, STIFF) * math.sqrt(r / 2 * pair_overlap) * pair_overlap
    np.testing.assert_allclose(force[slot[0]], [0.0, 0.0, on_floor - on_pair - weight], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(force[slot[1]], [0.0, 0.0, on_pair - weight], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(force[slot[2]], [0.0, 0.0, -weight], rtol=1e-12)
    # the far sphere set down on the floor from outside: its loads come from fresh
    # lists, the walls' included, not from the lists of where it was
    x = engine.state.x.to_numpy()
    x[slot[2]] = (0.05, 0.05, low)
    engine.state.x.from_numpy(x)
    engine.compute_loads()
    np.testing.assert_allclose(engine.state.force.to_numpy()[slot[2]], [0.0, 0.0, on_floor - weight], rtol=1e-9)
    sim.close()


def test_a_sphere_placed_beyond_a_wall_is_named_when_the_loads_are_taken():
    """compute_loads runs the step's runaway check: a sphere set beyond the floor from
    outside stops it, with a message about the placement, not about the time step."""
    from taichi_dem.errors import StabilityError

    parts = [sphere((0.0, 0.0, 0.0)), sphere((0.02, 0.0, 0.0))]
    sim = taichi_dem.Simulation(taichi_dem.load_case(explicit_case(parts, walls=["z-"])))
    engine = sim.engine
    slot = slots_by_id(engine)
    x = engine.state.x.to_numpy()
    x[slot[1]] = (0.02, 0.0, -0.2)  # the floor is at z = -0.1
    engine.state.x.from_numpy(x)
    with pytest.raises(StabilityError, match="sphere id 2 left the box") as raised:
        engine.compute_loads()
    message = str(raised.value)
    assert "before its first step" in message and "placed so from outside" in message
    assert "time step" not in message
    sim.close()
