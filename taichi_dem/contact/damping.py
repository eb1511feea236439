"""Damping slot: viscous damping from the coefficient of restitution (LIGGGHTS)."""
import math

import taichi as ti


def restitution_beta(restitution: float) -> float:
    """beta = ln(e) / sqrt(ln(e)^2 + pi^2) (dimensionless, <= 0; 0 for e = 1)."""
    log_e = math.log(restitution)
    return log_e / math.sqrt(log_e ** 2 + math.pi ** 2)


@ti.func
def damping_coefficient(beta, stiffness, mass_eff):
    """gamma = -2 sqrt(5/6) beta sqrt(S m*) (kg/s), for S = S_n or S_t."""
    return -2.0 * ti.sqrt(5.0 / 6.0) * beta * ti.sqrt(stiffness * mass_eff)
