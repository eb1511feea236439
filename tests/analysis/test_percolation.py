import math

import numpy as np
import pytest

from analysis_beds import lattice, sphere_mass
from taichi_dem.analysis import bed_height, centre_of_mass_z, percolation


def test_centre_of_mass_is_mass_weighted():
    x = np.array([[0, 0, 1.0], [0, 0, 3.0], [0, 0, 10.0]])
    m = np.array([1.0, 3.0, 5.0])
    s = np.array([0, 0, 1])
    assert centre_of_mass_z(x, m, s, 0) == pytest.approx(2.5)
    assert centre_of_mass_z(x, m, s, 1) == 10.0
    assert math.isnan(centre_of_mass_z(x, m, s, 2))


def test_bed_height_is_99th_percentile_of_tops_above_floor():
    z = np.arange(1, 101, dtype=float)  # tops 1.5 .. 100.5
    x = np.zeros((100, 3))
    x[:, 2] = z
    r = np.full(100, 0.5)
    assert bed_height(x, r) == pytest.approx(1.5 + 0.99 * 99)
    assert bed_height(x, r, floor=1.5) == pytest.approx(0.99 * 99)
    # in a bed of 1000, a few spheres thrown high do not move it at all
    x = np.zeros((1000, 3))
    x[:, 2] = np.arange(1000.0)
    r = np.full(1000, 0.5)
    before = bed_height(x, r)
    x[-5:, 2] = 1e4
    assert bed_height(x, r) == before == pytest.approx(0.5 + 0.99 * 999)
    assert math.isnan(bed_height(np.zeros((0, 3)), np.zeros(0)))


def test_fines_shifted_down_give_that_distance():
    x0 = lattice(8, 8, 8, 0.002)
    r = np.full(len(x0), 0.001)
    m = sphere_mass(r)
    s = np.arange(len(x0)) % 2
    h0 = bed_height(x0, r)
    # the bed rises by 0.01 m; on top of that the fines move down 0.003 m
    x1 = x0.copy()
    x1[:, 2] += 0.01
    x1[s == 0, 2] -= 0.003
    cm = lambda x, k: centre_of_mass_z(x, m, s, k)
    out = percolation(cm(x1, 0), cm(x1, 1), bed_height(x1, r), 2.0, cm(x0, 0), cm(x0, 1), h0)
    assert out["D_p"] == pytest.approx(-0.003, abs=1e-15)
    assert out["v_p"] == pytest.approx(-0.0015, abs=1e-14)
    # the top layer is half coarse: the highest 1% of tops are coarse, so H rose 0.01
    assert bed_height(x1, r) - h0 == pytest.approx(0.01, abs=1e-15)
    assert out["v_b"] == pytest.approx(0.005, abs=1e-14)
    assert out["vbar_p"] == pytest.approx(-0.003 / (bed_height(x1, r) - h0))


def test_undefined_at_time_zero_and_without_expansion():
    out = percolation(1.0, 2.0, 5.0, 0.0, 1.0, 2.0, 5.0)
    assert out["D_p"] == 0.0
    assert math.isnan(out["v_p"]) and math.isnan(out["v_b"]) and math.isnan(out["vbar_p"])
    out = percolation(0.5, 2.0, 5.0, 1.0, 1.0, 2.0, 5.0)
    assert out["v_p"] == -0.5 and out["v_b"] == 0.0 and math.isnan(out["vbar_p"])
    out = percolation(math.nan, 2.0, 6.0, 1.0, 1.0, 2.0, 5.0)
    assert math.isnan(out["D_p"]) and math.isnan(out["vbar_p"]) and out["v_b"] == 1.0
