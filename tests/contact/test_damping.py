"""Damping slot (contact/damping.py) against LIGGGHTS's restitution damping
(SPEC.md section 1): beta = ln e / sqrt(ln^2 e + pi^2),
gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 Y* sqrt(R* d),
gamma_t = -2 sqrt(5/6) beta sqrt(S_t m*), S_t = 8 G* sqrt(R* d)."""
import math

import pytest
import taichi as ti

from taichi_dem.contact.damping import damping_prefactors, restitution_beta


def test_beta_from_restitution():
    assert restitution_beta(1.0) == 0.0
    e = 0.5
    assert restitution_beta(e) == pytest.approx(math.log(e) / math.sqrt(math.log(e) ** 2 + math.pi ** 2), rel=1e-15)
    assert -1.0 < restitution_beta(0.01) < restitution_beta(0.5) < 0.0


@pytest.mark.parametrize("restitution", [0.2, 0.5, 0.95])
def test_damping_coefficients_equal_the_liggghts_expressions(restitution):
    from taichi_dem.contact import damping

    @ti.kernel
    def coefficients(c_n: ti.f64, c_t: ti.f64, root: ti.f64, mass: ti.f64) -> ti.types.vector(2, ti.f64):
        g_n, g_t = damping.damping_coefficients(c_n, c_t, root, mass)
        return ti.Vector([g_n, g_t])

    youngs, shear, radius_eff, overlap, mass_eff = 3.3e4, 1.1e4, 1e-3, 2e-5, 2.7e-5
    root = math.sqrt(radius_eff * overlap)
    c_n, c_t = damping_prefactors(restitution, youngs, shear)
    gamma_n, gamma_t = coefficients(c_n, c_t, root, mass_eff)
    beta = restitution_beta(restitution)
    s_n, s_t = 2.0 * youngs * root, 8.0 * shear * root
    assert gamma_n == pytest.approx(-2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(s_n * mass_eff), rel=1e-13)
    assert gamma_t == pytest.approx(-2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(s_t * mass_eff), rel=1e-13)
    assert gamma_n > 0 and gamma_t > 0
