"""Damping slot: viscous damping from the coefficient of restitution (LIGGGHTS).

gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 Y* sqrt(R* d);
gamma_t = -2 sqrt(5/6) beta sqrt(S_t m*), S_t = 8 G* sqrt(R* d).
Both share sqrt(sqrt(R* d) m*), so each is a per-pair prefactor (tabulated once by
``damping_prefactors``) times that one root.
"""
import math

import taichi as ti


def restitution_beta(restitution: float) -> float:
    """beta = ln(e) / sqrt(ln(e)^2 + pi^2) (dimensionless, <= 0; 0 for e = 1)."""
    log_e = math.log(restitution)
    return log_e / math.sqrt(log_e ** 2 + math.pi ** 2)


def damping_prefactors(restitution: float, youngs_eff: float, shear_eff: float) -> tuple[float, float]:
    """(c_n, c_t) with gamma_n = c_n sqrt(sqrt(R* d) m*) and gamma_t = c_t sqrt(sqrt(R* d) m*):
    c_n = -2 sqrt(5/6) beta sqrt(2 Y*),  c_t = -2 sqrt(5/6) beta sqrt(8 G*)."""
    beta = restitution_beta(restitution)
    scale = -2.0 * math.sqrt(5.0 / 6.0) * beta
    return scale * math.sqrt(2.0 * youngs_eff), scale * math.sqrt(8.0 * shear_eff)


@ti.func
def damping_coefficients(prefactor_n, prefactor_t, contact_root, mass_eff):
    """(gamma_n, gamma_t) in kg/s from the pair's prefactors, sqrt(R* d) and m*."""
    root = ti.sqrt(contact_root * mass_eff)
    return prefactor_n * root, prefactor_t * root
