"""Swelling: each sphere's radius from the soaking time, and the mass rule.

r(t) = r0 (1 + (Dbar^3 - 1)(1 - exp(-k t)))^(1/3), evaluated from t (no drift), per
species (its own k and Dbar; law "none" keeps r0).  Mass rules:
- constant_density (default): m = m0 (r/r0)^3, as a LIGGGHTS radius update does;
- constant_mass: m = m0;
- water_uptake: m = m0 + rho_water (V - V0), absorbed volume at water's density.
The moment of inertia follows: I = 2/5 m r^2.
"""

import math

import numpy as np
import taichi as ti

from .config import MASS_RULES, WATER_DENSITY, Case
from .integrator import sphere_inertia

LAW_NONE, LAW_EXPONENTIAL = 0, 1


def radius_factor(t, rate, diameter_ratio):
    """r / r0 after soaking time t (s) for rate k (1/s) and final diameter ratio Dbar."""
    return (1.0 + (diameter_ratio ** 3 - 1.0) * (1.0 - np.exp(-rate * np.asarray(t)))) ** (1.0 / 3.0)


def mass_for(dry_mass, dry_radius, radius, rule: str):
    """Mass (kg) of a sphere grown from dry_radius to radius under a mass rule."""
    growth = (np.asarray(radius) / np.asarray(dry_radius)) ** 3
    if rule == "constant_density":
        return dry_mass * growth
    if rule == "constant_mass":
        return dry_mass * np.ones_like(growth)
    if rule == "water_uptake":
        return dry_mass + WATER_DENSITY * 4.0 / 3.0 * math.pi * np.asarray(dry_radius) ** 3 * (growth - 1.0)
    raise ValueError(f"mass rule must be one of {MASS_RULES}")


@ti.data_oriented
class SwellingLaw:
    """Per-species swelling parameters on the device."""

    def __init__(self, case: Case, alloc):
        n = len(case.species)
        self.case = case
        self.law = alloc.field(ti.i32, n)
        self.rate = alloc.field(float, n)
        self.cube_minus_one = alloc.field(float, n)
        self.mass_rule = alloc.field(ti.i32, n)
        self.volume_factor = alloc.field(float, n)  # V/V0 and r/r0 at the current step
        self.radius_factor = alloc.field(float, n)
        self.active = any(s.swelling.law != "none" for s in case.species)

    def initialise(self) -> None:
        for k, s in enumerate(self.case.species):
            self.law[k] = LAW_EXPONENTIAL if s.swelling.law == "exponential" else LAW_NONE
            self.rate[k] = s.swelling.rate
            self.cube_minus_one[k] = s.swelling.diameter_ratio ** 3 - 1.0
            self.mass_rule[k] = MASS_RULES.index(s.swelling.mass_rule)

    @ti.func
    def update(self, soak_time):
        """Each species' growth at the soaking time (s): V/V0 = 1 + (Dbar^3 - 1)(1 - exp(-k t))
        and r/r0 = (V/V0)^(1/3).  Once per step, so a sphere's growth is a product
        (an exp and a pow per sphere per step cost 10 % of the SR 2 bed's step)."""
        for s in range(self.law.shape[0]):
            growth = 1.0
            if self.law[s] == LAW_EXPONENTIAL:
                growth = 1.0 + self.cube_minus_one[s] * (1.0 - ti.exp(-self.rate[s] * soak_time))
            self.volume_factor[s] = growth
            self.radius_factor[s] = ti.pow(growth, 1.0 / 3.0)

    @ti.func
    def grow(self, state: ti.template(), i):
        """Set radius, mass and inertia of sphere i from its species' growth (update)."""
        s = state.species[i]
        if self.law[s] == LAW_EXPONENTIAL:
            growth = self.volume_factor[s]
            r0 = state.dry_radius[i]
            r = r0 * self.radius_factor[s]
            m0 = state.dry_mass[i]
            m = m0
            if self.mass_rule[s] == 0:
                m = m0 * growth
            elif self.mass_rule[s] == 2:
                m = m0 + WATER_DENSITY * 4.0 / 3.0 * 3.141592653589793 * r0 * r0 * r0 * (growth - 1.0)
            state.radius[i] = r
            state.mass[i] = m
            state.inertia[i] = sphere_inertia(m, r)
