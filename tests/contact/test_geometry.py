"""Contact geometry (contact/geometry.py) against hand calculation: overlap and normal
of sphere pairs and sphere-wall contacts, effective values, lever arms and the
tangential velocity at the contact point."""
import numpy as np
import pytest
import taichi as ti

from taichi_dem.contact import geometry

VEC3 = ti.types.vector(3, ti.f64)


@ti.kernel
def pair(offset: VEC3, reach: ti.f64) -> ti.types.vector(5, ti.f64):
    touching, overlap, n = geometry.sphere_overlap(offset, reach)
    return ti.Vector([ti.cast(touching, ti.f64), overlap, n[0], n[1], n[2]])


def test_overlapping_spheres_give_depth_and_unit_normal_from_j_to_i():
    offset = np.array([3e-3, -1e-3, 2e-3])  # x_i - x_j
    reach = 4e-3
    touching, overlap, *n = pair(offset, reach)
    distance = np.linalg.norm(offset)
    assert touching == 1.0
    assert overlap == pytest.approx(reach - distance, rel=1e-14)
    np.testing.assert_allclose(n, offset / distance, rtol=1e-14)


@pytest.mark.parametrize("offset", [[5e-3, 0.0, 0.0], [4e-3, 0.0, 0.0], [0.0, 0.0, 0.0]])
def test_apart_touching_edge_and_coincident_spheres_do_not_touch(offset):
    touching, overlap, *n = pair(np.array(offset), 4e-3)
    assert touching == 0.0 and overlap == 0.0 and n == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("axis,sign,plane", [(2, 1, -0.05), (0, -1, 0.1)])
def test_wall_overlap_and_inward_normal(axis, sign, plane):
    @ti.kernel
    def wall(x: VEC3, r: ti.f64) -> ti.types.vector(4, ti.f64):
        overlap, n = geometry.wall_overlap(x, r, ti.static(axis), ti.static(sign), ti.static(plane))
        return ti.Vector([overlap, n[0], n[1], n[2]])

    x = np.array([0.01, 0.02, 0.03])
    x[axis] = plane + sign * 1.5e-3  # centre 1.5 mm inside the wall's face
    overlap, *n = wall(x, 2e-3)
    assert overlap == pytest.approx(0.5e-3, rel=1e-9)
    expected = [0.0, 0.0, 0.0]
    expected[axis] = float(sign)
    assert n == expected


def test_effective_values_lever_arm_and_contact_point_velocity():
    @ti.kernel
    def kinematics(v: VEC3, wi: VEC3, wj: VEC3, n: VEC3) -> ti.types.vector(7, ti.f64):
        r_eff, m_eff = geometry.effective_pair(2e-3, 4e-3, 3e-5, 2.4e-4)
        arm_i = geometry.lever_arm(2e-3, 1e-4)
        arm_j = geometry.lever_arm(4e-3, 1e-4)
        v_t = geometry.tangential_velocity(v, wi, wj, arm_i, arm_j, n)
        return ti.Vector([r_eff, m_eff, arm_i, arm_j, v_t[0], v_t[1], v_t[2]])

    v = np.array([0.1, 0.2, -0.3])
    wi, wj = np.array([1.0, 0.0, 2.0]), np.array([0.0, -3.0, 0.5])
    n = np.array([0.0, 0.0, 1.0])
    r_eff, m_eff, arm_i, arm_j, *v_t = kinematics(v, wi, wj, n)
    assert r_eff == pytest.approx(2e-3 * 4e-3 / 6e-3, rel=1e-14)
    assert m_eff == pytest.approx(3e-5 * 2.4e-4 / 2.7e-4, rel=1e-14)
    assert (arm_i, arm_j) == pytest.approx((2e-3 - 0.5e-4, 4e-3 - 0.5e-4), rel=1e-14)
    expected = v - v.dot(n) * n - np.cross(arm_i * wi + arm_j * wj, n)
    np.testing.assert_allclose(v_t, expected, rtol=1e-13)
    assert abs(np.dot(v_t, n)) < 1e-18  # in the tangent plane
