"""The contact model a case asks for: Hertz normal + restitution damping + tangential
spring with Coulomb cap, with per-species-pair parameters tabulated once at set-up.

Parameters per pair of species (a, b) and per species against the walls:
Y* = 1 / ((1 - nu_a^2)/E_a + (1 - nu_b^2)/E_b),
G* = 1 / (2 (2 - nu_a)(1 + nu_a)/E_a + 2 (2 - nu_b)(1 + nu_b)/E_b),
beta from the pair's restitution, mu the pair's friction (docs/physics.md).
"""

import numpy as np
import taichi as ti

from ..config import Case, Material
from ..runtime import host_real
from . import damping, geometry, normal, tangential


def effective_youngs(a: Material, b: Material) -> float:
    return 1.0 / ((1 - a.poisson_ratio ** 2) / a.youngs_modulus + (1 - b.poisson_ratio ** 2) / b.youngs_modulus)


def effective_shear(a: Material, b: Material) -> float:
    return 1.0 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.youngs_modulus
                  + 2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.youngs_modulus)


COEFFICIENTS = ("youngs", "shear", "damping_normal", "damping_tangential", "friction")


def pair_coefficients(case: Case, material_a: str, material_b: str) -> dict[str, float]:
    """Y*, G*, the two damping prefactors and mu for a pair of materials."""
    ma, mb = case.materials[material_a], case.materials[material_b]
    youngs, shear = effective_youngs(ma, mb), effective_shear(ma, mb)
    c_n, c_t = damping.damping_prefactors(case.pair_property(material_a, material_b, "restitution"), youngs, shear)
    return {"youngs": youngs, "shear": shear, "damping_normal": c_n, "damping_tangential": c_t,
            "friction": case.pair_property(material_a, material_b, "friction")}


def parameter_tables(case: Case) -> dict[str, np.ndarray]:
    """numpy tables: pair_<coefficient> of shape (S, S) and wall_<coefficient> of
    shape (S,), S species (COEFFICIENTS)."""
    n = len(case.species)
    out = {f"pair_{k}": np.zeros((n, n)) for k in COEFFICIENTS}
    out.update({f"wall_{k}": np.zeros(n) for k in COEFFICIENTS})
    has_wall = case.box.wall_material in case.materials
    for a, sa in enumerate(case.species):
        for b, sb in enumerate(case.species):
            for k, v in pair_coefficients(case, sa.material, sb.material).items():
                out[f"pair_{k}"][a, b] = v
        if has_wall:
            for k, v in pair_coefficients(case, sa.material, case.box.wall_material).items():
                out[f"wall_{k}"][a] = v
    return out


@ti.data_oriented
class ContactModel:
    """Hertz-Mindlin with tangential history; compile-time options from the case:
    ``tangential`` ("history" or "increment") and ``clip_normal_force``.

    A contact's parameters travel as one record (``Pair``): the two radii, the
    effective radius R* and mass m*, and the material pair's Y*, G*, damping
    prefactors and mu, from the tables above (a wall: R* = r, m* = m)."""

    def __init__(self, case: Case, alloc):
        self.store_force, self.clip_normal, tables = self.shape_for(case)
        self.configure(case)
        for name, shape in tables:
            setattr(self, name, alloc.field(float, shape))
        # Made here, after ti.init, so that ``float`` is the run's precision.
        self.Pair = ti.types.struct(radius_i=float, radius_j=float, radius_eff=float, mass_eff=float,
                                    youngs=float, shear=float, damping_normal=float, damping_tangential=float,
                                    friction=float)

    @staticmethod
    def shape_for(case: Case) -> tuple:
        """What the kernels hold of a case's contact model (engine.Engine.take_case):
        the options and the tables' shapes."""
        tables = tuple((name, values.shape) for name, values in parameter_tables(case).items())
        return case.contact.tangential == "increment", case.contact.clip_normal_force, tables

    def configure(self, case: Case) -> None:
        """The case's tables, written by initialise."""
        self._tables = parameter_tables(case)

    def initialise(self) -> None:
        for name, values in self._tables.items():
            getattr(self, name).from_numpy(values.astype(host_real()))

    @ti.func
    def sphere_pair(self, si, sj, radius_i, radius_j, mass_i, mass_j):
        """The record of a contact between spheres of species si and sj."""
        radius_eff, mass_eff = geometry.effective_pair(radius_i, radius_j, mass_i, mass_j)
        return self.Pair(radius_i=radius_i, radius_j=radius_j, radius_eff=radius_eff,
                         mass_eff=mass_eff, youngs=self.pair_youngs[si, sj],
                         shear=self.pair_shear[si, sj], damping_normal=self.pair_damping_normal[si, sj],
                         damping_tangential=self.pair_damping_tangential[si, sj],
                         friction=self.pair_friction[si, sj])

    @ti.func
    def sphere_wall(self, s, radius, mass):
        """The record of a contact between a sphere of species s and a wall."""
        return self.Pair(radius_i=radius, radius_j=radius, radius_eff=radius, mass_eff=mass,
                         youngs=self.wall_youngs[s], shear=self.wall_shear[s],
                         damping_normal=self.wall_damping_normal[s],
                         damping_tangential=self.wall_damping_tangential[s], friction=self.wall_friction[s])

    @ti.func
    def force(self, overlap, normal_dir, relative_velocity, omega_i, omega_j, pair, spring, dt):
        """Force on sphere i (N), the lever arms (c_i, c_j) and the advanced spring.

        F_n = k_n d n - gamma_n v_n n (n from j to i, v_n = (v_i - v_j).n); F_t from the
        tangential slot, capped at mu |F_n|.  Torques (by the caller): -c n x F_t."""
        contact_root = ti.sqrt(pair.radius_eff * overlap)
        k_n, k_t = normal.hertz_stiffnesses(pair.youngs, pair.shear, contact_root)
        gamma_n, gamma_t = damping.damping_coefficients(pair.damping_normal, pair.damping_tangential,
                                                        contact_root, pair.mass_eff)
        arm_i = geometry.lever_arm(pair.radius_i, overlap)
        arm_j = geometry.lever_arm(pair.radius_j, overlap)
        normal_magnitude = normal.normal_force(k_n, overlap, gamma_n, relative_velocity.dot(normal_dir))
        if ti.static(self.clip_normal):
            normal_magnitude = ti.max(normal_magnitude, 0.0)
        v_t = geometry.tangential_velocity(relative_velocity, omega_i, omega_j, arm_i, arm_j, normal_dir)
        f_t, new_spring = tangential.tangential_force(
            spring, v_t, normal_dir, k_t, gamma_t, pair.friction * ti.abs(normal_magnitude), dt, self.store_force)
        return normal_magnitude * normal_dir + f_t, f_t, arm_i, arm_j, new_spring
