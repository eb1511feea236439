"""The contact model a case asks for: Hertz normal + restitution damping + tangential
spring with Coulomb cap, with per-species-pair parameters tabulated once at set-up.

Parameters per pair of species (a, b) and per species against the walls:
Y* = 1 / ((1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b),
G* = 1 / (2 (2 - nu_a)(1 + nu_a)/E_a + 2 (2 - nu_b)(1 + nu_b)/E_b),
beta from the pair's restitution, mu the pair's friction (SPEC.md section 1).
"""

import numpy as np
import taichi as ti

from ..config import Case, Material
from . import damping, geometry, normal, tangential


def effective_youngs(a: Material, b: Material) -> float:
    return 1.0 / ((1 - a.poisson_ratio ** 2) / a.youngs_modulus + (1 - b.poisson_ratio ** 2) / b.youngs_modulus)


def effective_shear(a: Material, b: Material) -> float:
    return 1.0 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.youngs_modulus
                  + 2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.youngs_modulus)


def parameter_tables(case: Case) -> dict[str, np.ndarray]:
    """numpy tables: pair_* of shape (S, S) and wall_* of shape (S,), S species."""
    n = len(case.species)
    out = {k: np.zeros((n, n)) for k in ("pair_youngs", "pair_shear", "pair_beta", "pair_friction")}
    out.update({k: np.zeros(n) for k in ("wall_youngs", "wall_shear", "wall_beta", "wall_friction")})
    wall = case.materials.get(case.box.wall_material)
    for a, sa in enumerate(case.species):
        ma = case.materials[sa.material]
        for b, sb in enumerate(case.species):
            mb = case.materials[sb.material]
            out["pair_youngs"][a, b] = effective_youngs(ma, mb)
            out["pair_shear"][a, b] = effective_shear(ma, mb)
            out["pair_beta"][a, b] = damping.restitution_beta(case.pair_property(sa.material, sb.material, "restitution"))
            out["pair_friction"][a, b] = case.pair_property(sa.material, sb.material, "friction")
        if wall is not None:
            out["wall_youngs"][a] = effective_youngs(ma, wall)
            out["wall_shear"][a] = effective_shear(ma, wall)
            out["wall_beta"][a] = damping.restitution_beta(case.pair_property(sa.material, case.box.wall_material, "restitution"))
            out["wall_friction"][a] = case.pair_property(sa.material, case.box.wall_material, "friction")
    return out


@ti.data_oriented
class ContactModel:
    """Hertz-Mindlin with tangential history; compile-time options from the case:
    ``tangential`` ("history" or "increment") and ``clip_normal_force``."""

    def __init__(self, case: Case):
        self.store_force = case.contact.tangential == "increment"
        self.clip_normal = case.contact.clip_normal_force
        tables = parameter_tables(case)
        n = len(case.species)
        self.pair_youngs = ti.field(ti.f64, shape=(n, n))
        self.pair_shear = ti.field(ti.f64, shape=(n, n))
        self.pair_beta = ti.field(ti.f64, shape=(n, n))
        self.pair_friction = ti.field(ti.f64, shape=(n, n))
        self.wall_youngs = ti.field(ti.f64, shape=n)
        self.wall_shear = ti.field(ti.f64, shape=n)
        self.wall_beta = ti.field(ti.f64, shape=n)
        self.wall_friction = ti.field(ti.f64, shape=n)
        for name, values in tables.items():
            getattr(self, name).from_numpy(values)

    @ti.func
    def force(self, overlap, normal_dir, relative_velocity, omega_i, omega_j, radius_i, radius_j,
              radius_eff, mass_eff, youngs, shear, beta, friction, spring, dt):
        """Force on sphere i (N), the lever arms (c_i, c_j) and the advanced spring.

        F_n = k_n d n - gamma_n v_n (n from j to i, v_n = (v_i - v_j).n); F_t from the
        tangential slot, capped at mu |F_n|.  Torques (by the caller): -c n x F_t."""
        k_n, s_n, k_t = normal.hertz_stiffnesses(youngs, shear, radius_eff, overlap)
        gamma_n = damping.damping_coefficient(beta, s_n, mass_eff)
        gamma_t = damping.damping_coefficient(beta, k_t, mass_eff)
        arm_i = geometry.lever_arm(radius_i, overlap)
        arm_j = geometry.lever_arm(radius_j, overlap)
        v_n = relative_velocity.dot(normal_dir)
        normal_magnitude = k_n * overlap - gamma_n * v_n
        if ti.static(self.clip_normal):
            normal_magnitude = ti.max(normal_magnitude, 0.0)
        v_t = geometry.tangential_velocity(relative_velocity, omega_i, omega_j, arm_i, arm_j, normal_dir)
        f_t, new_spring = tangential.tangential_force(
            spring, v_t, normal_dir, k_t, gamma_t, friction * ti.abs(normal_magnitude), dt, self.store_force)
        return normal_magnitude * normal_dir + f_t, f_t, arm_i, arm_j, new_spring
