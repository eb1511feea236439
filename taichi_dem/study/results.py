"""The study's numbers from finished runs: per case (over its seeds) the index series,
the initial and final S, M1, M2, their change X%, the mean vbar_p over the second half
of the run, and the t-tests between cases.

Reuses the analysis package: :func:`taichi_dem.analysis.commands.summarise_run` reads
one run's ``indices.csv`` and gives its summary; :mod:`taichi_dem.analysis.statistics`
gives the t-tests and the replicate summaries.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from ..analysis.commands import summarise_run
from ..analysis.statistics import replicate_summary, student_t_test, welch_t_test
from ..io.run_folder import read_csv
from .matrix import CaseSpec
from .runner import RunJob

SERIES = ("S", "M1", "M2", "vbar_p", "bed_height", "M1_cells")
SUMMARY_KEYS = ("S_0", "S_end", "S_change_pct", "M1_0", "M1_end", "M1_change_pct", "M2_0", "M2_end",
                "M2_change_pct", "vbar_p_mean")


@dataclass
class CaseResult:
    """One case over its finished seeds.  ``series[name]`` is (seeds, times) on the time
    grid ``t`` of the first seed (other seeds interpolated onto it); ``values[key]`` the
    per-seed summary values; ``vbar_p_samples`` each seed's second-half vbar_p."""

    spec: CaseSpec
    seeds: list[int]
    t: np.ndarray
    series: dict[str, np.ndarray]
    values: dict[str, list[float]]
    vbar_p_samples: list[np.ndarray]
    folders: list = field(default_factory=list)

    def folder_of(self, seed: int):
        return self.folders[self.seeds.index(seed)]

    @property
    def name(self) -> str:
        return self.spec.name

    def mean(self, key: str) -> float:
        return replicate_summary(self.values[key]).mean

    def std(self, key: str) -> float:
        return replicate_summary(self.values[key]).std

    def pooled_vbar_p(self) -> np.ndarray:
        return np.concatenate(self.vbar_p_samples) if self.vbar_p_samples else np.zeros(0)


def _interp(t_ref: np.ndarray, t: np.ndarray, v: np.ndarray) -> np.ndarray:
    ok = np.isfinite(t) & np.isfinite(v)
    if ok.sum() < 2:
        return np.full_like(t_ref, np.nan)
    out = np.interp(t_ref, t[ok], v[ok], left=np.nan, right=np.nan)
    return out


def load_case_result(spec: CaseSpec, jobs: list[RunJob]) -> CaseResult | None:
    """The result of ``spec`` from those of its ``jobs`` whose run is complete."""
    done = [j for j in jobs if j.spec.name == spec.name and j.status() == "complete"]
    if not done:
        return None
    tables = [read_csv(j.folder / "indices.csv") for j in done]
    t_ref = np.asarray(tables[0]["t"], dtype=np.float64)
    series = {}
    for name in SERIES:
        rows = []
        for table in tables:
            if name in table and isinstance(table[name], np.ndarray):
                rows.append(_interp(t_ref, np.asarray(table["t"], float), np.asarray(table[name], float)))
            else:
                rows.append(np.full_like(t_ref, np.nan))
        series[name] = np.vstack(rows)
    values = {k: [] for k in SUMMARY_KEYS}
    samples = []
    for j in done:
        s = summarise_run(str(j.folder))
        for k in SUMMARY_KEYS:
            values[k].append(s.values[k])
        samples.append(s.vbar_p_samples)
    return CaseResult(spec, [j.seed for j in done], t_ref, series, values, samples, [j.folder for j in done])


@dataclass(frozen=True)
class Comparison:
    """t-tests between two cases' vbar_p: Student's and Welch's on the pooled
    second-half samples (the study's test; successive rows are correlated, so these
    overstate significance), and with two seeds or more Student's on the per-seed means."""

    a: str
    b: str
    student_p: float
    welch_p: float
    replicate_p: float = math.nan


def compare_cases(a: CaseResult, b: CaseResult) -> Comparison:
    sa, sb = a.pooled_vbar_p(), b.pooled_vbar_p()
    rep = math.nan
    if len(a.seeds) > 1 and len(b.seeds) > 1:
        rep = student_t_test(a.values["vbar_p_mean"], b.values["vbar_p_mean"]).pvalue
    return Comparison(a.name, b.name, student_t_test(sa, sb).pvalue, welch_t_test(sa, sb).pvalue, rep)


def group_comparisons(group: str, results: list[CaseResult]) -> list[Comparison]:
    """The t-tests a group reports: every pair of the kinetics cases; small against
    scaled-up system at each sphere count in the scale study; none elsewhere."""
    if group == "kinetics":
        return [compare_cases(a, b) for a, b in combinations(results, 2)]
    if group == "scale":
        by_total: dict[float, list[CaseResult]] = {}
        for r in results:
            by_total.setdefault(r.spec.parameter, []).append(r)
        return [compare_cases(*pair) for pair in by_total.values() if len(pair) == 2]
    return []


@dataclass
class GroupResult:
    group: str
    cases: list[CaseResult]
    comparisons: list[Comparison] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)


def load_group(group: str, specs: list[CaseSpec], jobs: list[RunJob]) -> GroupResult:
    results, missing = [], []
    for spec in specs:
        r = load_case_result(spec, jobs)
        (results.append(r) if r is not None else missing.append(spec.name))
    return GroupResult(group, results, group_comparisons(group, results), missing)
