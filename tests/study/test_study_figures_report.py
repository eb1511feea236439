"""Figures, verdicts and report on synthetic results (no simulation): replicate seeds
give bands and error bars, the verdicts follow tests on the per-seed values."""
import numpy as np

from taichi_dem.study import matrix
from taichi_dem.study.figures import group_figures
from taichi_dem.study.report import direction_test, findings, trend_test, write_report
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
    cases = [synthetic(s, +1, 0.05 * (k + 1), seeds=(1, 2, 3), noise=0.002) for k, s in enumerate(specs)]
    result = GroupResult("size_ratio_mixed", cases, group_comparisons("size_ratio_mixed", cases))
    paths = group_figures(result, tmp_path / "fig")
    assert sorted(p.name for p in paths) == ["S.png", "index_change.png", "indices.png", "vbar_p.png"]
    assert all(p.stat().st_size < 500_000 for p in paths)  # 200 dpi: 2200 x 800 px for the widest
    verdicts = {f.claim: f.verdict for f in findings(result)}
    assert verdicts["Mixed beds segregate as they swell: S rises"] == "agrees"
    assert verdicts["vbar_p < 0 (fines sink relative to coarse)"] == "agrees"
    assert verdicts["Stronger segregation at larger size ratio (-vbar_p grows with SR)"] == "agrees"


def test_layered_disagreement_is_reported_and_kinetics_p_values(tmp_path):
    layered = matrix.cases_by_group()["layered"]
    # a layered bed that segregates instead of mixing: the verdict must say so
    lay = GroupResult("layered", [synthetic(s, +1, 0.1, seeds=(1, 2, 3), noise=0.002) for s in layered])
    verdicts = {f.claim: f.verdict for f in findings(lay)}
    assert verdicts["Layered beds mix as they swell: S falls"] == "does not agree"
    assert verdicts["vbar_p > 0"] == "does not agree"
    kin_specs = matrix.cases_by_group()["kinetics"]
    kin_cases = [synthetic(s, +1, 0.1, seeds=(1, 2, 3)) for s in kin_specs]
    kin = GroupResult("kinetics", kin_cases, group_comparisons("kinetics", kin_cases))
    assert len(kin.comparisons) == 3 and all(np.isfinite(c.replicate_p) for c in kin.comparisons)
    figures = {"layered": group_figures(lay, tmp_path / "lay"), "kinetics": group_figures(kin, tmp_path / "kin")}
    timings = {"runs": {f"{c.spec.run_name}/seed{k}": {"wall_s": 2.0} for c in kin_cases for k in c.seeds},
               "invocations": [{"elapsed_s": 10.0, "jobs": 2, "runs_executed": 9, "runs_skipped": 0}]}
    report = write_report(tmp_path / "REPRODUCTION.md", [kin, lay], figures, timings, "taichi-dem reproduce",
                          quick=False, seeds=3, root=tmp_path, precision="f64").read_text()
    assert "**does not agree**" in report
    assert "(CPU arch, fused mode, f64)" in report
    assert "18 s over 9 runs" in report
    assert "±" in report  # mean ± std over seeds
    assert "CPU cores" in report


def test_direction_test_is_a_t_test_on_the_seeds_not_the_sign_of_the_mean():
    ok, note = direction_test([0.10, 0.11, 0.09], +1)
    assert ok and note.startswith("p = ")
    # a positive mean that the seeds do not support: not significant
    ok, note = direction_test([0.10, -0.06, 0.02], +1)
    assert not ok and "not significant" in note
    # significant, but the other way
    ok, note = direction_test([0.10, 0.11, 0.09], -1)
    assert not ok and "the other way" in note
    ok, note = direction_test([0.05], +1)
    assert ok and note == "1 seed, no test"


def test_a_change_within_the_seed_spread_is_not_agreement():
    specs = matrix.cases_by_group()["kinetics"]
    # S rises by 0.01 on average while the seeds scatter by 0.05: the means all rise
    noisy = [synthetic(s, +1, 0.01, seeds=(1, 2, 3), noise=0.05, rng=np.random.default_rng(k))
             for k, s in enumerate(specs)]
    result = GroupResult("kinetics", noisy, group_comparisons("kinetics", noisy))
    s_rises = next(f for f in findings(result) if f.claim.startswith("Mixed beds segregate"))
    assert s_rises.verdict != "agrees"
    assert "not significant" in s_rises.ours
    assert "paired t-test" in s_rises.explanation


def test_trend_test_pools_seeds_in_a_rank_correlation():
    specs = matrix.cases_by_group()["size_ratio_mixed"]
    rising = [synthetic(s, +1, 0.05, seeds=(1, 2, 3)) for s in specs]
    for k, c in enumerate(rising):
        c.values["M1_change_pct"] = [10.0 * k + d for d in (0.0, 0.5, 1.0)]
    verdict, text = trend_test(rising, lambda c: c.values["M1_change_pct"], +1)
    assert verdict == "agrees" and "over 18 runs" in text
    assert trend_test(rising, lambda c: c.values["M1_change_pct"], -1)[0] == "does not agree"
    for c in rising:  # no trend: the seeds' spread swamps the case order
        c.values["M1_change_pct"] = [1.0, 5.0, 3.0]
    assert trend_test(rising, lambda c: c.values["M1_change_pct"], +1)[0] != "agrees"
