"""Normal slot (contact/normal.py) against the Hertz formulas of LIGGGHTS "hertz"
(SPEC.md section 1): k_n = 4/3 Y* sqrt(R* d), k_t = 8 G* sqrt(R* d),
F_n = k_n d - gamma_n v_n."""
import math

import pytest
import taichi as ti


def test_hertz_stiffnesses_follow_the_contact_radius():
    from taichi_dem.contact import normal

    @ti.kernel
    def stiffnesses(youngs: ti.f64, shear: ti.f64, root: ti.f64) -> ti.types.vector(2, ti.f64):
        k_n, k_t = normal.hertz_stiffnesses(youngs, shear, root)
        return ti.Vector([k_n, k_t])

    youngs, shear, radius_eff, overlap = 3.3e4, 1.1e4, 1e-3, 2e-5
    root = math.sqrt(radius_eff * overlap)
    k_n, k_t = stiffnesses(youngs, shear, root)
    assert k_n == pytest.approx(4.0 / 3.0 * youngs * root, rel=1e-14)
    assert k_t == pytest.approx(8.0 * shear * root, rel=1e-14)


@pytest.mark.parametrize("normal_velocity", [-0.3, 0.0, 0.2])
def test_normal_force_is_spring_minus_dashpot(normal_velocity):
    from taichi_dem.contact import normal

    @ti.kernel
    def force(k_n: ti.f64, overlap: ti.f64, gamma_n: ti.f64, v_n: ti.f64) -> ti.f64:
        return normal.normal_force(k_n, overlap, gamma_n, v_n)

    k_n, overlap, gamma_n = 250.0, 1e-4, 0.04
    # closing (v_n < 0) adds to the repulsion, opening takes from it
    assert force(k_n, overlap, gamma_n, normal_velocity) == pytest.approx(
        k_n * overlap - gamma_n * normal_velocity, rel=1e-14)
