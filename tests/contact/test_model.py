"""The assembled contact law (contact/model.py): one step of a sphere pair's force,
torque lever arms and spring against LIGGGHTS "hertz" + "tangential history" computed
by hand from SPEC.md section 1, sticking and sliding, and the wall record (R* = r,
m* = m)."""
import math

import numpy as np
import pytest
import taichi as ti

import taichi_dem
from builders import SAP, WALL, explicit_case, sphere
from taichi_dem.contact.damping import restitution_beta
from taichi_dem.contact.model import effective_shear, effective_youngs
from taichi_dem.config import Material

DT = 1e-4
VEC3 = ti.types.vector(3, ti.f64)


def liggghts_pair(r_i, r_j, m_i, m_j, overlap, n, v_rel, w_i, w_j, material, wall=None):
    """Force on i, the lever arms and the new spring after one step from a zero spring."""
    a = Material(**material)
    b = Material(**(wall or material))
    y, g = effective_youngs(a, b), effective_shear(a, b)
    r_eff = r_i if wall else r_i * r_j / (r_i + r_j)
    m_eff = m_i if wall else m_i * m_j / (m_i + m_j)
    e = 0.5 * (material["restitution"] + (wall or material)["restitution"])
    mu = 0.5 * (material["friction"] + (wall or material)["friction"])
    root = math.sqrt(r_eff * overlap)
    s_n, s_t = 2 * y * root, 8 * g * root
    beta = restitution_beta(e)
    gamma_n = -2 * math.sqrt(5 / 6) * beta * math.sqrt(s_n * m_eff)
    gamma_t = -2 * math.sqrt(5 / 6) * beta * math.sqrt(s_t * m_eff)
    k_n, k_t = 4 / 3 * y * root, s_t
    f_n = k_n * overlap - gamma_n * v_rel.dot(n)
    arm_i, arm_j = r_i - overlap / 2, r_j - overlap / 2
    v_t = v_rel - v_rel.dot(n) * n - np.cross(arm_i * w_i + arm_j * w_j, n)
    xi = v_t * DT
    elastic = -k_t * xi
    f_t = elastic - gamma_t * v_t
    if np.linalg.norm(elastic) > mu * abs(f_n):
        f_t = elastic * mu * abs(f_n) / np.linalg.norm(elastic)
        xi = -f_t / k_t
    return f_n * n + f_t, arm_i, arm_j, xi


def contact_model(material, wall=None):
    from taichi_dem.contact.model import ContactModel
    from taichi_dem.fields import FieldAllocator

    case = taichi_dem.load_case(explicit_case([sphere((0, 0, 0))], material=material, wall_material=wall or WALL))
    alloc = FieldAllocator()
    model = ContactModel(case, alloc)
    alloc.finalize()
    model.initialise()
    return model, alloc


@pytest.mark.parametrize("tangential_speed", [1e-3, 2.0])  # sticking, then sliding
def test_pair_force_equals_liggghts_hertz_with_tangential_history(tangential_speed):
    model, alloc = contact_model(SAP)
    r_i, r_j, m_i, m_j, overlap = 2e-3, 3e-3, 5.4e-5, 1.8e-4, 8e-5
    n = np.array([0.6, 0.0, 0.8])
    v_rel = np.array([tangential_speed, 0.01, -0.05])
    w_i, w_j = np.array([0.0, 3.0, 1.0]), np.array([-2.0, 0.0, 0.5])

    @ti.kernel
    def one_step(n: VEC3, v: VEC3, wi: VEC3, wj: VEC3) -> ti.types.vector(11, ti.f64):
        pair = model.sphere_pair(0, 0, r_i, r_j, m_i, m_j)
        force, f_t, arm_i, arm_j, spring = model.force(overlap, n, v, wi, wj, pair, ti.Vector([0.0, 0.0, 0.0]), DT)
        return ti.Vector([force[0], force[1], force[2], arm_i, arm_j, spring[0], spring[1], spring[2],
                          f_t[0], f_t[1], f_t[2]])

    out = np.array(one_step(n, v_rel, w_i, w_j))
    force, arm_i, arm_j, xi = liggghts_pair(r_i, r_j, m_i, m_j, overlap, n, v_rel, w_i, w_j, SAP)
    np.testing.assert_allclose(out[:3], force, rtol=1e-12)
    assert (out[3], out[4]) == pytest.approx((arm_i, arm_j), rel=1e-14)
    np.testing.assert_allclose(out[5:8], xi, rtol=1e-12, atol=1e-18)
    alloc.destroy()


def test_wall_record_uses_the_sphere_as_effective_radius_and_mass():
    model, alloc = contact_model(SAP, WALL)
    r, m, overlap = 2e-3, 5.4e-5, 4e-5
    n = np.array([0.0, 0.0, 1.0])
    v = np.array([0.02, 0.0, -0.3])

    @ti.kernel
    def one_step(n: VEC3, v: VEC3) -> VEC3:
        pair = model.sphere_wall(0, r, m)
        force, f_t, arm_i, arm_j, spring = model.force(overlap, n, v, ti.Vector([0.0, 0.0, 0.0]),
                                                       ti.Vector([0.0, 0.0, 0.0]), pair,
                                                       ti.Vector([0.0, 0.0, 0.0]), DT)
        return force

    expected, *_ = liggghts_pair(r, r, m, m, overlap, n, v, np.zeros(3), np.zeros(3), SAP, wall=WALL)
    np.testing.assert_allclose(np.array(one_step(n, v)), expected, rtol=1e-12)
    alloc.destroy()
