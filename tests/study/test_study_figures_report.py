"""Figures, verdicts and report on synthetic results (no simulation): replicate seeds
give bands and error bars, the verdicts follow the numbers."""
import numpy as np

from taichi_dem.study import matrix
from taichi_dem.study.figures import group_figures
from taichi_dem.study.report import findings, write_report
from taichi_dem.study.results import CaseResult, GroupResult, group_comparisons

T = np.arange(0.0, 20.5, 0.5)


def synthetic(spec, direction, strength, seeds=(1, 2), noise=0.01, rng=np.random.default_rng(3)):
    """A case whose S moves by ``direction * strength`` and M1, M2 the other way;
    vbar_p = -direction * strength."""
    rows = len(T)
    series, values, samples = {}, {k: [] for k in ("S_0", "S_end", "S_change_pct", "M1_0", "M1_end",
                                                   "M1_change_pct", "M2_0", "M2_end", "M2_change_pct",
                                                   "vbar_p_mean")}, []
    ramp = T / T[-1]
    per_seed = {n: [] for n in ("S", "M1", "M2", "vbar_p", "bed_height", "M1_cells")}
    for _ in seeds:
        s = 0.7 + direction * strength * ramp + noise * rng.standard_normal(rows)
        m = 0.9 - direction * strength * ramp + noise * rng.standard_normal(rows)
        v = -direction * strength + noise * rng.standard_normal(rows)
        v[0] = np.nan
        for name, arr in (("S", s), ("M1", m), ("M2", m), ("vbar_p", v), ("bed_height", 0.02 + 0.2 * ramp),
                          ("M1_cells", 5 + 10 * ramp)):
            per_seed[name].append(arr)
        for x, arr in (("S", s), ("M1", m), ("M2", m)):
            values[f"{x}_0"].append(arr[0])
            values[f"{x}_end"].append(arr[-1])
            values[f"{x}_change_pct"].append(abs(arr[-1] - arr[0]) / arr[0] * 100)
        half = v[T >= 10]
        values["vbar_p_mean"].append(float(half.mean()))
        samples.append(half)
    series = {k: np.vstack(v) for k, v in per_seed.items()}
    return CaseResult(spec, list(seeds), T.copy(), series, values, samples)


def test_mixed_group_figures_and_verdicts(tmp_path):
    specs = matrix.cases_by_group()["size_ratio_mixed"]
    cases = [synthetic(s, +1, 0.05 * (k + 1)) for k, s in enumerate(specs)]
    result = GroupResult("size_ratio_mixed", cases, group_comparisons("size_ratio_mixed", cases))
    paths = group_figures(result, tmp_path / "fig")
    assert sorted(p.name for p in paths) == ["S.png", "index_change.png", "indices.png", "vbar_p.png"]
    assert all(p.stat().st_size < 200_000 for p in paths)
    verdicts = {f.claim: f.verdict for f in findings(result)}
    assert verdicts["Mixed beds segregate as they swell: S rises"] == "agrees"
    assert verdicts["vbar_p < 0 (fines sink relative to coarse)"] == "agrees"
    assert verdicts["Stronger segregation at larger size ratio (-vbar_p grows with SR)"] == "agrees"


def test_layered_disagreement_is_reported_and_kinetics_p_values(tmp_path):
    layered = matrix.cases_by_group()["layered"]
    # a layered bed that segregates instead of mixing: the verdict must say so
    lay = GroupResult("layered", [synthetic(s, +1, 0.1) for s in layered])
    verdicts = {f.claim: f.verdict for f in findings(lay)}
    assert verdicts["Layered beds mix as they swell: S falls"] == "does not agree"
    assert verdicts["vbar_p > 0"] == "does not agree"
    kin_specs = matrix.cases_by_group()["kinetics"]
    kin_cases = [synthetic(s, +1, 0.1, seeds=(1, 2, 3)) for s in kin_specs]
    kin = GroupResult("kinetics", kin_cases, group_comparisons("kinetics", kin_cases))
    assert len(kin.comparisons) == 3 and all(np.isfinite(c.replicate_p) for c in kin.comparisons)
    figures = {"layered": group_figures(lay, tmp_path / "lay"), "kinetics": group_figures(kin, tmp_path / "kin")}
    timings = {"runs": {f"{c.name}/seed{k}": {"wall_s": 2.0} for c in kin_cases for k in c.seeds},
               "invocations": [{"elapsed_s": 10.0, "jobs": 2, "runs_executed": 9, "runs_skipped": 0}]}
    report = write_report(tmp_path / "REPRODUCTION.md", [kin, lay], figures, timings, "taichi-dem reproduce",
                          quick=False, seeds=3, root=tmp_path).read_text()
    assert "**does not agree**" in report
    assert "18 s over 9 runs" in report
    assert "±" in report  # mean ± std over seeds
    assert "CPU cores" in report
