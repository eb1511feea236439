"""Closed forms the whole package shares, written once, with no Taichi: the swelling
law, the mass rules and the Rayleigh time.

The swelling and mass formulas are plain arithmetic on their arguments, so the same
function serves numbers and numpy arrays on the host (the case file, the study, the
analysis) and, wrapped by ``ti.func``, the device (swelling.py): one definition.
"""
from __future__ import annotations

import math

import numpy as np

WATER_DENSITY = 1000.0  # kg/m^3, for the water_uptake mass rule

SWELLING_LAWS = ("exponential", "none")

# Mass rules as m = alpha m0 V/V0 + (1 - alpha) m0 + beta r0^3 (V/V0 - 1):
# - constant_density: m = m0 V/V0, as a LIGGGHTS radius update does (alpha 1, beta 0);
# - constant_mass: m = m0 (alpha 0, beta 0);
# - water_uptake: m = m0 + rho_water (V - V0), the absorbed volume at water's density.
# (Each rule's terms that vanish are exact zeros, so every rule rounds as its own
# formula does.)
MASS_RULE_COEFFICIENTS = {
    "constant_density": (1.0, 0.0),
    "constant_mass": (0.0, 0.0),
    "water_uptake": (0.0, WATER_DENSITY * 4.0 / 3.0 * math.pi),
}
MASS_RULES = tuple(MASS_RULE_COEFFICIENTS)


def growth_from_decay(decay, diameter_ratio_cubed_minus_one):
    """V / V0 = 1 + (Dbar^3 - 1)(1 - exp(-k t)), given decay = exp(-k t)."""
    return 1.0 + diameter_ratio_cubed_minus_one * (1.0 - decay)


def radius_factor(t, rate, diameter_ratio):
    """r / r0 = (V / V0)^(1/3) after soaking time t (s) at rate k (1/s), final diameter
    ratio Dbar."""
    growth = growth_from_decay(np.exp(-rate * np.asarray(t, dtype=float)), diameter_ratio ** 3 - 1.0)
    return growth ** (1.0 / 3.0) if np.ndim(growth) else float(growth) ** (1.0 / 3.0)


def grown_mass(dry_mass, dry_radius, growth, alpha, beta):
    """Mass (kg) at volume growth V/V0 under a mass rule's (alpha, beta)
    (MASS_RULE_COEFFICIENTS): alpha m0 V/V0 + (1 - alpha) m0 + beta r0^3 (V/V0 - 1)."""
    return (alpha * dry_mass * growth + (1.0 - alpha) * dry_mass
            + beta * dry_radius * dry_radius * dry_radius * (growth - 1.0))


def mass_for(dry_mass, dry_radius, radius, rule: str):
    """Mass (kg) of a sphere grown from dry_radius to radius under a named mass rule."""
    if rule not in MASS_RULE_COEFFICIENTS:
        raise ValueError(f"mass rule must be one of {', '.join(MASS_RULES)}, got '{rule}'")
    growth = (radius / dry_radius) ** 3
    return grown_mass(dry_mass, dry_radius, growth, *MASS_RULE_COEFFICIENTS[rule])


def rayleigh_time(radius: float, material) -> float:
    """Rayleigh time (s) of a sphere of radius (m) of a material (density, Young's
    modulus, Poisson ratio): pi r sqrt(rho/G) / (0.1631 nu + 0.8766), with shear
    modulus G = E / (2 (1 + nu))."""
    shear = material.youngs_modulus / (2 * (1 + material.poisson_ratio))
    return math.pi * radius * math.sqrt(material.density / shear) / (0.1631 * material.poisson_ratio + 0.8766)


def hertz_tangent_stiffness(youngs_eff, radius_eff, overlap):
    """dF_n / d(overlap) of the Hertz force F_n = 4/3 Y* sqrt(R*) d^(3/2): 2 Y* sqrt(R* d)
    (N/m; LIGGGHTS' S_n).  Works on numpy arrays."""
    return 2.0 * youngs_eff * np.sqrt(radius_eff * overlap)
