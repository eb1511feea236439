import math

import numpy as np
import pytest
from scipy import stats

from taichi_dem.analysis import (index_change_percent, replicate_summary, second_half,
                                 student_t_test, welch_t_test)


def test_index_change():
    assert index_change_percent([2.0, 1.0, 1.5]) == pytest.approx(25.0)
    assert index_change_percent([math.nan, 0.5, 1.0, math.nan]) == pytest.approx(100.0)
    assert math.isnan(index_change_percent([0.0, 1.0]))
    assert math.isnan(index_change_percent([math.nan]))


def test_second_half():
    t = np.arange(0, 11, dtype=float)
    v = t * 10
    v[7] = math.nan
    assert second_half(t, v).tolist() == [50, 60, 80, 90, 100]


def test_student_by_hand():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    b = np.array([3.0, 4.0, 5.0, 6.0, 7.0])
    sp2 = ((4 - 1) * a.var(ddof=1) + (5 - 1) * b.var(ddof=1)) / 7
    t = (a.mean() - b.mean()) / math.sqrt(sp2 * (1 / 4 + 1 / 5))
    p = 2 * stats.t.sf(abs(t), 7)
    res = student_t_test(np.append(a, math.nan), b)
    assert res.statistic == pytest.approx(t)
    assert res.pvalue == pytest.approx(p)
    assert res.dof == 7 and res.n_a == 4


def test_welch_by_hand():
    a = np.array([1.0, 2.0, 3.0, 4.0])
    b = np.array([3.0, 5.0, 9.0, 11.0, 13.0, 20.0])
    va, vb = a.var(ddof=1) / 4, b.var(ddof=1) / 6
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    dof = (va + vb) ** 2 / (va ** 2 / 3 + vb ** 2 / 5)
    res = welch_t_test(a, b)
    assert res.statistic == pytest.approx(t)
    assert res.dof == pytest.approx(dof)
    assert res.pvalue == pytest.approx(2 * stats.t.sf(abs(t), dof))


def test_small_and_constant_samples():
    assert math.isnan(student_t_test([1.0], [1.0, 2.0]).pvalue)
    assert student_t_test([1.0, 1.0], [1.0, 1.0]).pvalue == 1.0
    assert student_t_test([1.0, 1.0], [2.0, 2.0]).pvalue == 0.0


def test_replicate_summary():
    s = replicate_summary([1.0, 2.0, 3.0, math.nan])
    assert s.mean == 2.0 and s.std == 1.0 and s.count == 3
    half = stats.t.ppf(0.975, 2) / math.sqrt(3)
    assert s.ci_low == pytest.approx(2 - half) and s.ci_high == pytest.approx(2 + half)
    one = replicate_summary([4.0])
    assert one.mean == 4.0 and math.isnan(one.std) and math.isnan(one.ci_low)
    assert replicate_summary([]).count == 0


def test_one_sample_t_test_against_the_hand_formula():
    from taichi_dem.analysis.statistics import one_sample_t_test

    d = np.array([0.3, 0.5, 0.4, np.nan])
    t = one_sample_t_test(d)
    a = d[:3]
    expected = a.mean() / (a.std(ddof=1) / np.sqrt(3))
    assert t.statistic == pytest.approx(expected) and t.dof == 2 and t.n_a == 3
    assert t.pvalue == pytest.approx(2 * stats.t.sf(expected, 2))
    assert one_sample_t_test([0.2, 0.2]).pvalue == 0.0
    assert one_sample_t_test([0.0, 0.0]).pvalue == 1.0
    assert math.isnan(one_sample_t_test([1.0]).pvalue)


def test_rank_correlation_of_a_monotone_and_a_flat_sample():
    from taichi_dem.analysis.statistics import rank_correlation

    x = [1, 1, 2, 2, 3, 3]
    r = rank_correlation(x, [0.1, 0.2, 0.5, 0.4, 0.9, 0.8])
    assert r.rho > 0.8 and r.pvalue < 0.05 and r.count == 6
    assert math.isnan(rank_correlation(x, [1.0] * 6).rho)
    assert math.isnan(rank_correlation([1, 2], [3, 4]).rho)
