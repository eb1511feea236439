import math

import numpy as np
import pytest

from analysis_beds import lattice, layered_bed, sphere_mass
from taichi_dem.analysis import (Box, SamplingCells, govender_cell_indices, govender_index,
                                 lacey_index)

SPACING = 0.002
BOX = Box((0.0, 0.0, 0.0), (10 * SPACING, 10 * SPACING, 1.0))


def slab_bed(species_per_slab, r=0.001):
    """One 10 x 10 lattice layer per slab (slab thickness = SPACING, one layer each);
    ``species_per_slab[k]``: the species of the 100 spheres of slab k (array or int)."""
    xs, ss = [], []
    for k, sp in enumerate(species_per_slab):
        layer = lattice(10, 10, 1, SPACING, origin=(0.0, 0.0, k * SPACING))
        xs.append(layer)
        ss.append(np.broadcast_to(sp, (len(layer),)))
    x = np.vstack(xs)
    radius = np.full(len(x), r)
    return x, radius, sphere_mass(radius), np.concatenate(ss).astype(int)


def slabs():
    return SamplingCells(SPACING, "slab", BOX)


def test_slab_cells_by_centre_and_volume():
    x = np.array([[0.001, 0.001, 0.0001], [0.01, 0.01, 0.0019], [0.005, 0.005, 0.0021]])
    cells = slabs().assign(x, np.full(3, 0.001))
    assert cells.labels.tolist() == [0, 0, 1]
    assert cells.counts.tolist() == [2, 1]
    assert cells.volumes == pytest.approx([0.02 * 0.02 * SPACING] * 2)


def test_cube_cells_are_clipped_by_the_box():
    box = Box((0.0, 0.0, 0.0), (0.025, 0.02, 0.02))
    x = np.array([[0.001, 0.001, 0.001], [0.021, 0.001, 0.001], [0.022, 0.0015, 0.002]])
    cells = SamplingCells(0.01, "cube", box).assign(x, np.full(3, 0.0005))
    assert cells.counts.tolist() == [1, 2]
    assert cells.volumes == pytest.approx([1e-6, 0.5e-6])


def test_separated_layers_give_zero():
    x, r, m, s = slab_bed([1] * 5 + [0] * 5)
    cells = slabs().assign(x, r)
    m1 = lacey_index(cells, m, s, r, fine=0)
    m2 = govender_index(cells, m, s, 2)
    assert m1.value == pytest.approx(0.0, abs=1e-12) and m1.cell_count == 10
    assert m2.value == 0.0 and m2.cell_count == 10


def test_layered_bed_of_two_sizes_is_nearly_zero():
    bed = layered_bed()
    cells = SamplingCells(0.0015, "slab", Box.around(bed["x"], bed["radius"])).assign(bed["x"], bed["radius"])
    m1 = lacey_index(cells, bed["mass"], bed["species"], bed["radius"], fine=0)
    m2 = govender_index(cells, bed["mass"], bed["species"], 2)
    # every cell is pure: s^2 = f (1 - phi_m)^2 + (1 - f) phi_m^2, f = share of fine cells,
    # so M1 is near 0 (exactly 0 only when f = phi_m)
    fine_cells = len(np.unique(cells.labels[bed["species"] == 0]))
    f = fine_cells / m1.cell_count
    phi_m = bed["mass"][bed["species"] == 0].sum() / bed["mass"].sum()
    s0 = phi_m * (1 - phi_m)
    s2 = f * (1 - phi_m) ** 2 + (1 - f) * phi_m ** 2
    area = np.prod(np.subtract(Box.around(bed["x"], bed["radius"]).upper, Box.around(bed["x"], bed["radius"]).lower)[:2])
    n_p = area * 0.0015 / (4 / 3 * math.pi * 0.001 ** 3)
    assert m1.value == pytest.approx((s0 - s2) / (s0 - s0 / n_p))
    assert abs(m1.value) < 0.1
    assert m2.value == 0.0


def test_random_interleaving_of_equal_spheres_is_nearly_one():
    rng = np.random.default_rng(11)
    x = lattice(20, 20, 30, SPACING)
    r = np.full(len(x), 0.001)
    m = sphere_mass(r)
    s = rng.integers(0, 2, len(x))
    box = Box((0.0, 0.0, 0.0), (20 * SPACING, 20 * SPACING, 1.0))
    cells = SamplingCells(SPACING, "slab", box).assign(x, r)
    m1 = lacey_index(cells, m, s, r, fine=0)
    m2 = govender_index(cells, m, s, 2)
    assert m1.cell_count == 30
    assert m1.value == pytest.approx(1.0, abs=0.02)
    assert m2.value > 0.9


def test_one_species_missing_from_some_cells_by_hand():
    half = np.array([0, 1] * 50)
    # slabs 0, 1 only fines; slabs 2, 3 half and half; slab 4 holds 5 spheres (excluded)
    x, r, m, s = slab_bed([0, 0, half, half])
    top = lattice(5, 1, 1, SPACING, origin=(0.0, 0.0, 4 * SPACING))
    x = np.vstack([x, top])
    r = np.full(len(x), 0.001)
    m = sphere_mass(r)
    s = np.concatenate([s, [1] * 5])
    cells = slabs().assign(x, r)
    # by hand: fines 300 of 405 equal spheres
    phi_m = 300 / 405
    phi = np.array([1.0, 1.0, 0.5, 0.5])
    s2 = np.mean((phi - phi_m) ** 2)
    s0 = phi_m * (1 - phi_m)
    n_p = (0.02 * 0.02 * SPACING) / (4 / 3 * math.pi * 0.001 ** 3)
    m1 = lacey_index(cells, m, s, r, fine=0)
    assert m1.cell_count == 4
    assert m1.value == pytest.approx((s0 - s2) / (s0 - s0 / n_p), rel=1e-12)
    # M2: pure cells 0; mixed cells q_f = 0.5 / phi_m, q_c = 0.5 / (1 - phi_m)
    q = np.array([0.5 / phi_m, 0.5 / (1 - phi_m)])
    mixed = q.sum() / q.max() - 1
    per_cell, keep = govender_cell_indices(cells, m, s, 2)
    assert keep.tolist() == [True, True, True, True, False]
    assert per_cell[:4] == pytest.approx([0, 0, mixed, mixed])
    m2 = govender_index(cells, m, s, 2)
    assert m2.value == pytest.approx(mixed / 2) and m2.cell_count == 4


def test_govender_reduces_to_original_for_equal_fractions():
    rng = np.random.default_rng(5)
    x, r, m, s = slab_bed([rng.integers(0, 2, 100) for _ in range(4)] + [0, 1])
    # make the bed's overall fractions exactly equal
    s[-200:-100] = 0
    s[-100:] = 1
    n0, n1 = np.count_nonzero(s == 0), np.count_nonzero(s == 1)
    fix = np.flatnonzero(s == (0 if n0 > n1 else 1))[: abs(n0 - n1) // 2]
    s[fix] = 1 - s[fix]
    assert np.count_nonzero(s == 0) == np.count_nonzero(s == 1)
    cells = slabs().assign(x, r)
    per_cell, keep = govender_cell_indices(cells, m, s, 2)
    for k in range(len(cells.counts)):
        pf = np.mean(s[cells.labels == k] == 0)
        pc = 1 - pf
        assert per_cell[k] == pytest.approx(pf / max(pf, pc) + pc / max(pf, pc) - 1)


def test_three_species():
    a, b = np.array([0, 1, 2, 2] * 25), np.array([0, 1] * 50)
    x, r, m, s = slab_bed([0, 1, 2, a, b])
    # overall: species 0: 100+25+50 = 175, 1: 175, 2: 150 of 500 spheres
    cells = slabs().assign(x, r)
    per_cell, keep = govender_cell_indices(cells, m, s, 3)
    overall = np.array([175, 175, 150]) / 500
    q3 = np.array([0.25, 0.25, 0.5]) / overall
    q4 = np.array([0.5, 0.5, 0.0]) / overall
    want = [0, 0, 0, (q3.sum() / q3.max() - 1) / 2, (q4.sum() / q4.max() - 1) / 2]
    assert per_cell == pytest.approx(want)
    # perfectly proportional cells give 1
    x2, r2, m2_, s2 = slab_bed([np.array([0, 1, 2, 2] * 25)] * 3)
    assert govender_index(slabs().assign(x2, r2), m2_, s2, 3).value == pytest.approx(1.0)
    # Lacey with three species: fines (0) against all others
    m1 = lacey_index(cells, m, s, r, fine=0)
    phi = np.array([1, 0, 0, 0.25, 0.5])
    phi_m = 175 / 500
    s0 = phi_m * (1 - phi_m)
    n_p = (0.02 * 0.02 * SPACING) / (4 / 3 * math.pi * 0.001 ** 3)
    assert m1.value == pytest.approx((s0 - np.mean((phi - phi_m) ** 2)) / (s0 - s0 / n_p))


def test_undefined_cases_are_nan_with_cell_counts():
    x, r, m, s = slab_bed([0, 0])
    cells = slabs().assign(x, r)
    assert math.isnan(lacey_index(cells, m, s, r, fine=0).value)  # only fines
    assert math.isnan(lacey_index(cells, m, s, r, fine=1).value)  # no fines
    assert math.isnan(govender_index(cells, m, s, 2).value)  # one species
    few = slabs().assign(x[:10], r[:10])
    v = lacey_index(few, m[:10], np.array([0, 1] * 5), r[:10], fine=0)
    assert math.isnan(v.value) and v.cell_count == 0  # 10 spheres is not more than 10
