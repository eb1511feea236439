"""Swelling on the device: each sphere's radius from the soaking time, and its mass
by the species' mass rule.

The formulas are physics.py's (one definition for host and device):
r(t) = r0 (V/V0)^(1/3), V/V0 = 1 + (Dbar^3 - 1)(1 - exp(-k t)), evaluated from t (no
drift), per species (its own k and Dbar; law "none" keeps r0); the mass rule's
(alpha, beta) give m = alpha m0 V/V0 + (1 - alpha) m0 + beta r0^3 (V/V0 - 1).  The moment of inertia
follows: I = 2/5 m r^2.
"""
import taichi as ti

from . import physics
from .config import Case
from .integrator import sphere_inertia
from .physics import MASS_RULE_COEFFICIENTS

# physics.py's formulas, compiled for the device.
growth_from_decay = ti.func(physics.growth_from_decay)
grown_mass = ti.func(physics.grown_mass)


@ti.data_oriented
class SwellingLaw:
    """Per-species swelling parameters and the growth of the current step."""

    def __init__(self, case: Case, alloc):
        n, self.active = self.shape_for(case)
        self.configure(case)
        self.swells = alloc.field(ti.i32, n)  # 1 for the exponential law, 0 for "none"
        self.rate = alloc.field(float, n)
        self.cube_minus_one = alloc.field(float, n)
        self.mass_alpha = alloc.field(float, n)  # the mass rule's coefficients
        self.mass_beta = alloc.field(float, n)
        self.volume_factor = alloc.field(float, n)  # V/V0 and r/r0 at the current step
        self.radius_factor = alloc.field(float, n)

    @staticmethod
    def shape_for(case: Case) -> tuple:
        """What the kernels hold of a case's swelling (engine.Engine.take_case): the
        species count and whether any species swells."""
        return len(case.species), any(s.swelling.law != "none" for s in case.species)

    def configure(self, case: Case) -> None:
        """The case whose laws initialise writes."""
        self.case = case

    def initialise(self) -> None:
        for k, s in enumerate(self.case.species):
            self.swells[k] = int(s.swelling.law == "exponential")
            self.rate[k] = s.swelling.rate
            self.cube_minus_one[k] = s.swelling.diameter_ratio ** 3 - 1.0
            self.mass_alpha[k], self.mass_beta[k] = MASS_RULE_COEFFICIENTS[s.swelling.mass_rule]

    @ti.func
    def update(self, soak_time):
        """Each species' V/V0 and r/r0 at the soaking time (s).  Once per step, so that a
        sphere's growth is a product, not an exp and a pow per sphere."""
        for s in range(self.swells.shape[0]):
            growth = 1.0
            if self.swells[s]:
                growth = growth_from_decay(ti.exp(-self.rate[s] * soak_time), self.cube_minus_one[s])
            self.volume_factor[s] = growth
            self.radius_factor[s] = ti.pow(growth, 1.0 / 3.0)

    @ti.func
    def grow(self, state: ti.template(), i):
        """Radius, mass and inertia of sphere i from its species' growth (``update``)."""
        s = state.species[i]
        if self.swells[s]:
            r0 = state.dry_radius[i]
            r = r0 * self.radius_factor[s]
            m = grown_mass(state.dry_mass[i], r0, self.volume_factor[s], self.mass_alpha[s], self.mass_beta[s])
            state.radius[i] = r
            state.mass[i] = m
            state.inertia[i] = sphere_inertia(m, r)
