"""Centres of mass, bed height and the relative percolation velocity.

    Cm_s    = sum_{i in s} m_i z_i / sum_{i in s} m_i      (m), per species s
    H       = P-th percentile of (z_i + r_i) - z_floor     (m), P = 99 by default
    D_p     = (Cm_f - Cm_c) - (Cm_f0 - Cm_c0)              (m)
    v_p     = D_p / t                                      (m/s)
    v_b     = (H - H0) / t                                 (m/s)
    vbar_p  = v_p / v_b                                    (dimensionless)

t is the time since the reference snapshot (the first at t >= 0, normally the start
of soaking, so t is the soaking time); the subscript 0 marks reference values.

Bed height: the sphere tops z + r, not the single highest (one sphere bouncing off
the bed would set it), but the 99th percentile (numpy's linear interpolation) over all
spheres: fewer than 1% of the spheres flying above the bed do not move it.  For a bed of
uniform density the tops spread evenly over its depth, so H lies about 1% of the depth
below the highest tops; the bias is a fixed fraction and cancels nearly out of
vbar_p = D_p / (H - H0).  Measured from the box floor (lower z of the box), or from
z = 0 without a box.

Edge cases (NaN): a species with no sphere or no mass has no centre of mass; at t = 0
v_p and v_b are 0/0; v_b = 0 (a bed that has not risen) leaves vbar_p undefined.
Sign (a rising bed, v_b > 0): negative vbar_p means the fines' centre of mass falls
relative to the coarse one (a mixed bed segregating).  Positive: it rises; in a layered bed (fines on top) the
swelling bed stretches the distance between the two centres faster than percolation
closes it, and stronger percolation gives a smaller positive value.
"""
from __future__ import annotations

import math

import numpy as np

BED_HEIGHT_PERCENTILE = 99.0


def centre_of_mass_z(x, mass, species, which: int) -> float:
    """Mass-weighted mean z (m) of the spheres of species index ``which``; NaN if none."""
    species = np.asarray(species)
    sel = species == which
    m = np.asarray(mass, dtype=np.float64)[sel]
    if m.size == 0 or m.sum() <= 0:
        return math.nan
    return float(np.dot(m, np.asarray(x, dtype=np.float64)[sel, 2]) / m.sum())


def bed_height(x, radius, floor: float = 0.0, percentile: float = BED_HEIGHT_PERCENTILE) -> float:
    """Bed height (m): the ``percentile``-th percentile of the sphere tops z + r, minus
    ``floor`` (the box's lower z).  NaN for an empty bed."""
    x = np.asarray(x, dtype=np.float64)
    if len(x) == 0:
        return math.nan
    tops = x[:, 2] + np.asarray(radius, dtype=np.float64)
    return float(np.percentile(tops, percentile)) - floor


def _ratio(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return math.nan
    return a / b


def percolation(cm_fine: float, cm_coarse: float, height: float, elapsed: float,
                cm_fine0: float, cm_coarse0: float, height0: float) -> dict:
    """``D_p``, ``v_p``, ``v_b``, ``vbar_p`` (module docstring) from the centres of mass
    and bed heights now and at the reference, ``elapsed`` s apart."""
    d_p = (cm_fine - cm_coarse) - (cm_fine0 - cm_coarse0)
    v_p = _ratio(d_p, elapsed)
    v_b = _ratio(height - height0, elapsed)
    return {"D_p": d_p, "v_p": v_p, "v_b": v_b, "vbar_p": _ratio(v_p, v_b)}
