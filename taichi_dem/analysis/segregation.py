"""The segregation index S, from contact counts by species pair.

    S = C_cc / (C_cc + C_cf) + C_ff / (C_ff + C_cf)

C_cc, C_cf, C_ff: numbers of coarse-coarse, coarse-fine and fine-fine contacts
(dimensionless).  S = 2 when no fine sphere touches a coarse one (fully segregated),
S = 0 when every contact joins unlike spheres (an ordered alternation).  A random
mixture does not give 0: with x_c, x_f the species' shares of contact ends,
C_cc : C_cf : C_ff = x_c^2 : 2 x_c x_f : x_f^2, hence
S_random = x_c / (1 + x_f) + x_f / (1 + x_c)  (2/3 for equal shares).  S depends on the
number ratio of the species, so it does not compare beds of different size ratio.

Edge case: a term whose denominator is zero (no contact of that species at all) is
undefined and S is NaN.
"""
from __future__ import annotations

import math

import numpy as np

from .contacts import clean_contacts, contact_counts, find_contacts


def segregation_index_from_counts(c_cc: int, c_cf: int, c_ff: int) -> float:
    """S from the three contact counts; NaN when C_cc + C_cf = 0 or C_ff + C_cf = 0."""
    if c_cc + c_cf == 0 or c_ff + c_cf == 0:
        return math.nan
    return c_cc / (c_cc + c_cf) + c_ff / (c_ff + c_cf)


def segregation_index(x, radius, species, fine: int, coarse: int, contacts=None) -> float:
    """S of a snapshot.  ``fine`` and ``coarse`` are species indices; contacts with any
    other species are ignored.  ``contacts`` (M, 2) sphere-index pairs, or None to find
    the touching pairs (``|x_i - x_j| < r_i + r_j``)."""
    pairs = find_contacts(x, radius) if contacts is None else clean_contacts(contacts, len(species))
    c_ff, c_fc, c_cc = contact_counts(np.asarray(species), pairs, fine, coarse)
    return segregation_index_from_counts(c_cc, c_fc, c_ff)
