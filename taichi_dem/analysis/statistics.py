"""Index change over a run, significance tests between runs, replicate summaries.

    X% = |X_final - X_0| / X_0 * 100

over the first and last finite values of a series (NaN when X_0 = 0 or fewer than one
finite value).  Two runs' vbar_p samples are compared with a two-sample Student t-test
(pooled variance, as the study does) and with Welch's test (unequal variances, the
safer choice); NaN samples are dropped.  Replicate seeds of one case are summarised by
mean, sample standard deviation (ddof = 1) and the 95% confidence interval of the mean
from Student's t distribution; whether a change is real across seeds is a one-sample
t-test on the per-seed changes (the paired t-test), and a trend across cases Spearman's
rank correlation over the per-seed values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def finite(values) -> np.ndarray:
    """The finite entries of ``values`` as a float array."""
    a = np.asarray(values, dtype=np.float64).reshape(-1)
    return a[np.isfinite(a)]


def index_change_percent(series) -> float:
    """X% = |X_final - X_0| / X_0 * 100 over the first and last finite values; NaN when
    the series has no finite value or X_0 = 0."""
    a = finite(series)
    if a.size == 0 or a[0] == 0:
        return math.nan
    return float(abs(a[-1] - a[0]) / abs(a[0]) * 100.0)


def second_half(t, values) -> np.ndarray:
    """Finite ``values`` whose time is at or after the middle of the run's time span."""
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(t)
    if not ok.any():
        return np.zeros(0)
    middle = 0.5 * (t[ok].min() + t[ok].max())
    return finite(v[ok & (t >= middle)])


def _stats():
    """scipy.stats, imported on first use (it costs about a second at start-up, and a
    run never needs it)."""
    from scipy import stats

    return stats


@dataclass(frozen=True)
class TTest:
    """A two-sample t-test: ``statistic``, two-sided ``pvalue``, degrees of freedom and
    the sample sizes.  NaN when a sample has fewer than two values."""

    statistic: float
    pvalue: float
    dof: float
    n_a: int
    n_b: int
    equal_var: bool


def t_test(a, b, equal_var: bool = True) -> TTest:
    """Two-sample t-test of ``a`` against ``b`` (NaN dropped): Student's with
    ``equal_var=True``, Welch's otherwise."""
    a, b = finite(a), finite(b)
    if a.size < 2 or b.size < 2:
        return TTest(math.nan, math.nan, math.nan, a.size, b.size, equal_var)
    if equal_var:
        dof = a.size + b.size - 2.0
    else:
        va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
        denom = va ** 2 / (a.size - 1) + vb ** 2 / (b.size - 1)
        dof = (va + vb) ** 2 / denom if denom > 0 else math.nan
    if a.var() == 0 and b.var() == 0:
        # Constant samples: identical means are indistinguishable, different ones certain.
        same = bool(a[0] == b[0])
        return TTest(0.0 if same else math.copysign(math.inf, a[0] - b[0]),
                     1.0 if same else 0.0, dof, a.size, b.size, equal_var)
    result = _stats().ttest_ind(a, b, equal_var=equal_var)
    return TTest(float(result.statistic), float(result.pvalue), float(dof), a.size, b.size, equal_var)


def student_t_test(a, b) -> TTest:
    return t_test(a, b, equal_var=True)


def welch_t_test(a, b) -> TTest:
    return t_test(a, b, equal_var=False)


@dataclass(frozen=True)
class Summary:
    """Mean, sample standard deviation, 95% confidence interval of the mean, count."""

    mean: float
    std: float
    ci_low: float
    ci_high: float
    count: int


def replicate_summary(values, confidence: float = 0.95) -> Summary:
    """Summary of one quantity over replicate runs (NaN dropped).  One value: std and
    interval NaN; none: everything NaN."""
    a = finite(values)
    n = a.size
    if n == 0:
        return Summary(math.nan, math.nan, math.nan, math.nan, 0)
    mean = float(a.mean())
    if n == 1:
        return Summary(mean, math.nan, math.nan, math.nan, 1)
    std = float(a.std(ddof=1))
    half = float(_stats().t.ppf(0.5 + confidence / 2.0, n - 1)) * std / math.sqrt(n)
    return Summary(mean, std, mean - half, mean + half, n)


def one_sample_t_test(values, popmean: float = 0.0) -> TTest:
    """Student's one-sample t-test of the mean of ``values`` (NaN dropped) against
    ``popmean``, two-sided; ``n_b`` is 0.  Applied to per-seed differences (after minus
    before) it is the paired t-test.  NaN with fewer than two values; constant values
    give p = 1 at ``popmean`` and p = 0 elsewhere."""
    a = finite(values)
    if a.size < 2:
        return TTest(math.nan, math.nan, math.nan, a.size, 0, True)
    dof = a.size - 1.0
    if a.var() == 0:
        same = bool(a[0] == popmean)
        return TTest(0.0 if same else math.copysign(math.inf, a[0] - popmean), 1.0 if same else 0.0, dof,
                     a.size, 0, True)
    result = _stats().ttest_1samp(a, popmean)
    return TTest(float(result.statistic), float(result.pvalue), dof, a.size, 0, True)


@dataclass(frozen=True)
class RankCorrelation:
    """Spearman's rank correlation ``rho`` of two samples with its two-sided p-value
    and the number of pairs."""

    rho: float
    pvalue: float
    count: int


def rank_correlation(x, y) -> RankCorrelation:
    """Spearman's rho between ``x`` and ``y`` over the pairs where both are finite; NaN
    with fewer than three pairs or a constant sample."""
    x, y = np.asarray(x, dtype=np.float64).reshape(-1), np.asarray(y, dtype=np.float64).reshape(-1)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return RankCorrelation(math.nan, math.nan, int(ok.sum()))
    result = _stats().spearmanr(x[ok], y[ok])
    return RankCorrelation(float(result.statistic), float(result.pvalue), int(ok.sum()))
