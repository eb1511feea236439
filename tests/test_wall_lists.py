"""contact.skip_far_walls: each list build marks the walls a sphere is near, and a step
checks only those.  Exact up to round-off: the two paths compile to different code
(Taichi's fast math lets LLVM contract and reorder differently), so they part by a few
ulps per step, where one missed wall contact would change a velocity by about g dt
(4e-3 m/s) at once."""
import numpy as np
import pytest

import taichi_dem
from builders import SAP, WALL, explicit_case, generated_case, sphere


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
    out["near"] = sim.engine.grid.wall_near.to_numpy()[np.argsort(sim.engine.state.ids())]
    sim.close()
    return out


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
    near = sim.engine.grid.wall_near.to_numpy()[np.argsort(sim.engine.state.ids())]
    names = ["x-", "x+", "y-", "y+", "z-", "z+"]
    listed = [{names[s] for s in range(6) if near[k] >> s & 1} for k in range(3)]
    assert listed == [{"z-"}, set(), {"x-"}]
