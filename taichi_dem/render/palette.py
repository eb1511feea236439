"""Colours shared by the renders, the HTML view and the plots.

Species are coloured with the Okabe-Ito palette (Okabe and Ito, "Color Universal
Design", 2002), which stays distinguishable under the common forms of colour
blindness.  The first two entries (blue and orange) are the pair the study's
two-species beds use: they differ in hue *and* in lightness, so they also separate in
greyscale print.
"""
from __future__ import annotations

# Okabe-Ito, ordered so that species 0 and 1 get the strongest pair.
OKABE_ITO_HEX = [
    "#0072B2",  # blue
    "#E69F00",  # orange
    "#009E73",  # bluish green
    "#CC79A7",  # reddish purple
    "#56B4E9",  # sky blue
    "#D55E00",  # vermillion
    "#F0E442",  # yellow
    "#000000",  # black
]

# Chart series (one colour per case or run), the same eight colours in the order that
# keeps the first ones furthest apart: each pair of the first seven differs by at least
# 15 CIELAB units (dE76) in normal vision and in simulated deuteranopia and protanopia
# (tests/render/test_figures.py); the pairs of one hue family (blue and sky blue, orange
# and vermillion) come only from the sixth series on.  Yellow, faint on white, is last.
SERIES_ORDER = (0, 1, 7, 2, 3, 5, 4, 6)  # indices into OKABE_ITO_HEX

BACKGROUND_RGB = (1.0, 1.0, 1.0)
OUTLINE_RGB = (0.25, 0.25, 0.25)
TEXT_RGB = (0.1, 0.1, 0.1)


def hex_to_rgb(code: str) -> tuple[float, float, float]:
    """'#RRGGBB' -> (r, g, b) in [0, 1]."""
    code = code.lstrip("#")
    return tuple(int(code[k:k + 2], 16) / 255.0 for k in (0, 2, 4))


def species_hex(index: int) -> str:
    """Colour of species ``index`` as '#RRGGBB' (the palette repeats past 8 species)."""
    return OKABE_ITO_HEX[int(index) % len(OKABE_ITO_HEX)]


def series_hex(index: int) -> str:
    """Colour of chart series ``index`` as '#RRGGBB' (repeats past 8 series: tell
    series apart by line style too)."""
    return OKABE_ITO_HEX[SERIES_ORDER[int(index) % len(SERIES_ORDER)]]


def species_rgb(index: int) -> tuple[float, float, float]:
    """Colour of species ``index`` as (r, g, b) in [0, 1]."""
    return hex_to_rgb(species_hex(index))


def species_rgb_table(count: int):
    """(count, 3) uint8 table of species colours, for indexing by a species array."""
    import numpy as np

    return np.array([[round(c * 255) for c in species_rgb(k)] for k in range(max(count, 1))],
                    dtype=np.uint8)
