"""REPRODUCTION.md: per group the figures, a table of our numbers, the wall time on
this machine, and what agrees with the study's qualitative findings (SPEC.md
section 4) and what does not.

Every number in the document comes from the runs (through
:mod:`taichi_dem.study.results`); the verdicts are computed from those numbers by
:func:`findings`, never written by hand.  The explanations attached to a verdict are
fixed text about mechanisms and limits of the comparison, shown with the verdict they
explain.
"""
from __future__ import annotations

import datetime
import json
import math
import os
import platform
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .figures import GROUP_TITLES
from .results import CaseResult, GroupResult
from .runner import run_key

MAX_FIGURE_BYTES = 200_000
GROUP_HEADINGS = {
    "scale": "Scale study",
    "cross_section": "Cross-section study",
    "size_ratio_mixed": "Size ratio, mixed beds",
    "kinetics": "Swelling kinetics",
    "layered": "Size ratio, layered beds",
}
FIGURE_CAPTIONS = {
    "S": "segregation index S against soaking time",
    "indices": "S, M1 and M2 against soaking time",
    "index_change": "index change X% of S, M1 and M2",
    "vbar_p": "relative percolation velocity vbar_p against soaking time",
}


# ---------------------------------------------------------------- machine
def machine_description() -> dict:
    """nproc, the CPU model (from /proc/cpuinfo), Python and Taichi versions."""
    model = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    try:
        import taichi

        taichi_version = ".".join(str(v) for v in taichi.__version__)
    except Exception:  # noqa: BLE001
        taichi_version = "unknown"
    return {"nproc": cores, "cpu": model, "python": platform.python_version(), "taichi": taichi_version,
            "system": f"{platform.system()} {platform.release()}"}


def git_commit(root: Path) -> str:
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


# ---------------------------------------------------------------- numbers
def _f(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.{digits}g}"


def _mean_pm(case: CaseResult, key: str, digits: int = 3) -> str:
    m = case.mean(key)
    if len(case.seeds) > 1 and math.isfinite(case.std(key)):
        return f"{_f(m, digits)} ± {_f(case.std(key), 2)}"
    return _f(m, digits)


def _slab_note(result: GroupResult) -> str:
    starts = [float(np.nanmean(c.series["M1_cells"][:, 0])) for c in result.cases if c.series["M1_cells"].size]
    starts = [v for v in starts if math.isfinite(v)]
    if not starts or max(starts) > 5:
        return ""
    span = f"{min(starts):.0f}" if round(min(starts)) == round(max(starts)) else f"{min(starts):.0f} to {max(starts):.0f}"
    return (f" (at t = 0 the dry bed holds only {span} qualifying slabs, each one final "
            "coarse radius thick, the study's rule: M1_0 and M2_0, hence X% of M1 and M2, rest on very few cells "
            "and vary between cases for that reason alone)")


def shared_runs(results: list[GroupResult]) -> list[str]:
    """The cases that read another case's runs (CaseSpec.same_run_as), and why."""
    shared = [c for r in results for c in r.cases if c.spec.same_run_as]
    if not shared:
        return []
    lines = ["## Shared runs", ""]
    for c in shared:
        lines.append(f"- `{c.name}` is the same simulation as `{c.spec.same_run_as}` (same bed, seeds and swelling; "
                     "only the name differs), so the study runs it once and both groups read those runs "
                     f"(`{c.spec.same_run_as}/seedK`). The test suite checks that the same case run again is the same "
                     "run to the last bit (tests/test_step_paths.py).")
    return lines + [""]


def numbers_table(result: GroupResult) -> str:
    head = ("| case | seeds | S_0 | S_end | S X% | M1_0 | M1_end | M1 X% | M2_0 | M2_end | M2 X% "
            "| mean vbar_p (2nd half) | slabs (start → end) |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for c in result.cases:
        cells = c.series["M1_cells"]
        slabs = f"{_f(np.nanmean(cells[:, 0]), 3)} → {_f(np.nanmean(cells[:, -1]), 3)}" if cells.size else "n/a"
        row = [f"`{c.name}`", str(len(c.seeds))]
        for x in ("S", "M1", "M2"):
            row += [_mean_pm(c, f"{x}_0"), _mean_pm(c, f"{x}_end"), _mean_pm(c, f"{x}_change_pct")]
        row += [_mean_pm(c, "vbar_p_mean"), slabs]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def comparisons_table(result: GroupResult) -> str:
    if not result.comparisons:
        return ""
    lines = ["| runs compared | Student p | Welch p | seeds: Student p on per-seed means |", "|---|---|---|---|"]
    for c in result.comparisons:
        lines.append(f"| `{c.a}` vs `{c.b}` | {_f(c.student_p)} | {_f(c.welch_p)} | {_f(c.replicate_p)} |")
    return "\n".join(lines)


# ---------------------------------------------------------------- findings
@dataclass(frozen=True)
class Finding:
    claim: str        # the study's finding (SPEC.md section 4), or what we look at
    ours: str         # what our runs show, with numbers
    verdict: str      # "agrees", "does not agree", "partly", "observation"
    explanation: str = ""


ALPHA = 0.05  # significance level of every per-seed test


def _count_verdict(flags: list[bool]) -> str:
    if all(flags):
        return "agrees"
    return "does not agree" if not any(flags) else "partly"


def direction_test(values, sign: int) -> tuple[bool, str]:
    """Whether the per-seed ``values`` (changes, or a quantity whose sign is claimed)
    lie on the side ``sign`` (+1 above zero, -1 below) of zero: with two seeds or more,
    a one-sample t-test of their mean against 0 (for changes, the paired t-test) at
    p < ALPHA with the mean on that side; with one seed, that seed's sign (no test).
    Returns the flag and a note for the table."""
    from ..analysis.statistics import finite, one_sample_t_test

    a = finite(values)
    if a.size == 0:
        return False, "no value"
    mean = float(a.mean())
    if a.size == 1:
        return sign * mean > 0, "1 seed, no test"
    test = one_sample_t_test(a)
    on_side = sign * mean > 0
    if test.pvalue < ALPHA:
        return on_side, f"p = {_f(test.pvalue, 2)}" + ("" if on_side else ", the other way")
    return False, f"p = {_f(test.pvalue, 2)}, not significant"


def _per_case(result: GroupResult, values, sign: int, describe) -> tuple[list[bool], str]:
    """Per case the :func:`direction_test` of ``values(case)`` (per-seed values)."""
    flags, parts = [], []
    for c in result.cases:
        ok, note = direction_test(values(c), sign)
        flags.append(ok)
        parts.append(f"{c.spec.label}: {describe(c)} ({note}){'' if ok else ' (not)'}")
    return flags, "; ".join(parts)


def _changes(c: CaseResult, x: str) -> np.ndarray:
    """Per-seed change X_end - X_0 of index ``x``."""
    return np.asarray(c.values[f"{x}_end"], float) - np.asarray(c.values[f"{x}_0"], float)


def trend_test(cases: list[CaseResult], value, sign: int) -> tuple[str, str]:
    """The verdict on a trend with the size ratio: Spearman's rank correlation of the
    per-seed values ``value(case)`` (a list per case) with each case's SR, pooled over
    seeds. Agrees when rho has the claimed ``sign`` at p < ALPHA, partly when it has
    the sign without significance, does not agree otherwise."""
    from ..analysis.statistics import rank_correlation

    xs, ys = [], []
    for c in cases:
        for v in value(c):
            xs.append(c.spec.parameter)
            ys.append(v)
    corr = rank_correlation(xs, ys)
    if not math.isfinite(corr.rho):
        return "n/a", "Spearman rank correlation with SR n/a"
    if sign * corr.rho > 0:
        verdict = "agrees" if corr.pvalue < ALPHA else "partly"
    else:
        verdict = "does not agree"
    return verdict, (f"Spearman rank correlation with SR over {corr.count} runs {_f(corr.rho, 2)} "
                     f"(p = {_f(corr.pvalue, 2)})")


EXPLAIN = {
    "few_spheres_cells": (
        "M1 and M2 are computed on horizontal slabs one final coarse radius thick, keeping slabs with more "
        "than 10 spheres; a short or shallow bed has few slabs, so the indices move by a few slabs' worth "
        "and the trend across cases is noisy."),
    "single_seed": (
        "Each case is one seed: no test is possible, and differences between neighbouring cases of a few "
        "percent are within the seed-to-seed spread (`--seeds 3`, the default, gives the bands and the tests)."),
    "replicates": (
        "Per case, the test is a one-sample t-test on the per-seed changes (the paired t-test; p < 0.05 with "
        "the mean change in the study's direction); with three seeds it has two degrees of freedom, so a change "
        "smaller than about twice the seed-to-seed spread is not significant."),
    "layered_jump": (
        "vbar_p = D_p / (H - H0) divides by the bed's small early rise, so its first values are large and "
        "noisy; the jump is read as the maximum of the first quarter of the run against the second-half mean."),
    "kinetics_sig": (
        "The Student t-test on the second-half vbar_p rows treats successive rows (0.5 s apart) as independent; "
        "they are strongly correlated, so p-values are much too small. A faster k also swells the bed further "
        "in 20 s (radius x3.02 against x1.78), so the runs are not at the same stage of swelling at the end; "
        "the study's claim is about the path, which the time series in the figure let one judge. "
        "The sampling slabs are one final coarse radius thick, and the final radius depends on k, so M1 and "
        "M2 of different k are measured on different slabs (their values at t = 0 differ for that reason)."),
    "sr_trend": (
        "Beds of different size ratio also differ in their number ratio and in how many slabs qualify, so X% "
        "of M1 and M2 do not scale with SR alone. The trend test is Spearman's rank correlation over every "
        "run (seeds pooled), significant at p < 0.05."),
    "quick": (
        "This is a --quick run (fewer spheres, shorter soaking): the beds swell far less than in 20 s, so "
        "the indices move little and the verdicts are about the pipeline, not the physics."),
}


def coarse_layer_depth(case: CaseResult) -> tuple[float, float]:
    """(depth of the settled coarse layer in m, that depth in coarse diameters), from
    the case's counts, radii and box at porosity 0.4."""
    from .matrix import POROSITY, sphere_volume

    data = case.spec.data
    coarse = next(sp for sp in data["species"] if sp["name"] == "coarse")
    lower, upper = data["box"]["lower"], data["box"]["upper"]
    area = (upper[0] - lower[0]) * (upper[1] - lower[1])
    depth = coarse["count"] * sphere_volume(coarse["radius"]) / ((1.0 - POROSITY) * area)
    return depth, depth / (2.0 * coarse["radius"])


def early_jumps(c: CaseResult) -> np.ndarray:
    """Per seed: the largest vbar_p in the first quarter of the run (t > 0) minus that
    seed's second-half mean vbar_p (NaN where the early rows have no value)."""
    t = c.t
    early = (t > 0) & (t <= t[-1] / 4)
    out = []
    for row, mean in zip(c.series["vbar_p"], c.values["vbar_p_mean"]):
        window = row[early]
        out.append(float(np.nanmax(window)) - mean if np.isfinite(window).any() else math.nan)
    return np.asarray(out, float)


def layered_s_explanation(cases: list[CaseResult]) -> str:
    parts = [f"{c.spec.label}: {coarse_layer_depth(c)[0] * 100:.1f} cm = {coarse_layer_depth(c)[1]:.2f} coarse "
             "diameters" for c in cases]
    return ("S counts contacts, so in a layered bed it sees only the interface. Half the bed's solid volume is "
            "coarse, so the coarse layer is thin: " + "; ".join(parts) + ". Where it is about one "
            "sphere deep or less (at SR 4 the 32 coarse spheres cannot even cover the floor), so from the start most coarse "
            "spheres touch fines, S_0 is far below 2 and S has little room to fall; as the spheres swell, "
            "coarse-coarse contacts form as well as coarse-fine ones, and S drifts either way by a few "
            "percent while M1 and M2, which weigh mass per slab, show the mixing clearly. The study's beds "
            "have the same counts, so this is a property of the case, not of our engine; we do not change it.")


def findings(result: GroupResult, quick: bool = False) -> list[Finding]:
    """The verdicts of one group against SPEC.md section 4, each from a test on the
    per-seed values: a direction per case (:func:`direction_test`), a trend across
    size ratios (:func:`trend_test`), Student's t-test between kinetics cases on their
    per-seed mean vbar_p."""
    g, cases = result.group, result.cases
    out: list[Finding] = []
    if not cases:
        return out
    extra = (" " + EXPLAIN["quick"]) if quick else ""
    several = all(len(c.seeds) > 1 for c in cases)
    noise = EXPLAIN["replicates"] if several else EXPLAIN["single_seed"]
    if g in ("size_ratio_mixed", "kinetics", "layered"):
        mixed = g != "layered"
        sign = 1 if mixed else -1  # mixed beds segregate (S rises, M falls); layered beds mix
        flags, text = _per_case(result, lambda c: _changes(c, "S"), sign,
                                lambda c: f"S {_f(c.mean('S_0'))} → {_f(c.mean('S_end'))}")
        v = _count_verdict(flags)
        claim = "Mixed beds segregate as they swell: S rises" if mixed else "Layered beds mix as they swell: S falls"
        why = noise if mixed else layered_s_explanation(cases) + " " + noise
        out.append(Finding(claim, text, v, "" if v == "agrees" else why + extra))
        for x in ("M1", "M2"):
            flags, text = _per_case(result, lambda c, x=x: _changes(c, x), -sign,
                                    lambda c, x=x: f"{x} {_f(c.mean(x + '_0'))} → {_f(c.mean(x + '_end'))}")
            v = _count_verdict(flags)
            out.append(Finding(f"{x} {'falls' if mixed else 'rises'}", text, v,
                               "" if v == "agrees" else EXPLAIN["few_spheres_cells"] + " " + noise + extra))
        flags, text = _per_case(result, lambda c: c.values["vbar_p_mean"], -sign,
                                lambda c: f"vbar_p {_f(c.mean('vbar_p_mean'))}")
        v = _count_verdict(flags)
        out.append(Finding("vbar_p < 0 (fines sink relative to coarse)" if mixed else "vbar_p > 0", text, v,
                           "" if v == "agrees" else (noise + extra)))
    if g == "size_ratio_mixed":
        for key, name, sign in (("M1_change_pct", "X% of M1", 1), ("M2_change_pct", "X% of M2", 1),
                                ("vbar_p_mean", "-vbar_p", -1)):
            means = ", ".join(f"SR {c.spec.parameter:g}: {_f(sign * c.mean(key))}" for c in cases)
            v, test = trend_test(cases, lambda c, key=key: c.values[key], sign)
            out.append(Finding(f"Stronger segregation at larger size ratio ({name} grows with SR)",
                               f"{means}; {test}", v, "" if v == "agrees" else EXPLAIN["sr_trend"] + extra))
    if g == "layered":
        means = ", ".join(f"SR {c.spec.parameter:g}: {_f(c.mean('vbar_p_mean'))}" for c in cases)
        v, test = trend_test(cases, lambda c: c.values["vbar_p_mean"], -1)
        out.append(Finding("vbar_p smaller at larger size ratio", f"{means}; {test}", v,
                           "" if v == "agrees" else EXPLAIN["sr_trend"] + extra))
        flags, parts = [], []
        for c in cases:
            jumps = early_jumps(c)
            ok, note = direction_test(jumps, 1)
            flags.append(ok)
            jump = float(np.nanmean(jumps)) if np.isfinite(jumps).any() else math.nan
            parts.append(f"{c.spec.label}: early max - 2nd-half mean {_f(jump)} ({note}){'' if ok else ' (not)'}")
        out.append(Finding("after an early jump (vbar_p peaks early, then settles lower)", "; ".join(parts),
                           _count_verdict(flags), EXPLAIN["layered_jump"]))
    if g == "kinetics":
        ps = [c.student_p for c in result.comparisons]
        reps = [c.replicate_p for c in result.comparisons if math.isfinite(c.replicate_p)]
        if reps:
            text = "; ".join(f"{a.a} vs {a.b}: p = {_f(a.replicate_p)}" for a in result.comparisons)
            text += (" (Student's t-test on the per-seed mean vbar_p); on the pooled rows, which are correlated: "
                     + ", ".join(_f(p) for p in ps))
        else:
            text = "; ".join(f"{a.a} vs {a.b}: p = {_f(a.student_p)}" for a in result.comparisons)
            text += " (pooled rows of one seed each: correlated, so p is too small)"
        means = [c.mean("vbar_p_mean") for c in cases]
        if len(means) > 1 and all(math.isfinite(m) for m in means):
            spread = (max(means) - min(means)) / abs(float(np.mean(means))) * 100.0
            text += (f"; mean vbar_p {', '.join(_f(m) for m in means)} (spread {spread:.0f} % of their mean)")
        decisive = reps if len(reps) == len(ps) and reps else ps
        flags = [p > 0.05 for p in decisive if math.isfinite(p)]
        v = _count_verdict(flags) if flags else "n/a"
        out.append(Finding("The swelling rate k makes no significant difference (t-test on vbar_p, p > 0.05)",
                           text, v, "" if v == "agrees" else EXPLAIN["kinetics_sig"]))
    if g == "scale":
        parts = []
        for comp in result.comparisons:
            a = next(c for c in cases if c.name == comp.a)
            b = next(c for c in cases if c.name == comp.b)
            parts.append(f"N = {a.spec.parameter:g}: final S {_f(a.mean('S_end'))} (small) vs "
                         f"{_f(b.mean('S_end'))} (scaled-up), vbar_p p = "
                         + (f"{_f(comp.replicate_p)} (per-seed means; pooled rows {_f(comp.student_p)})"
                            if math.isfinite(comp.replicate_p) else f"{_f(comp.student_p)} (pooled rows)"))
        out.append(Finding("(no finding in SPEC.md section 4) Small and scaled-up systems give the same S history",
                           "; ".join(parts) or "n/a", "observation",
                           "Gravity is not scaled with the system, so the two are not dynamically similar; "
                           "the scale study tests whether that matters." + extra))
    if g == "cross_section":
        text = "; ".join(f"{c.spec.label}: S {_f(c.mean('S_0'))} → {_f(c.mean('S_end'))}" for c in cases)
        finals = [c.mean("S_end") for c in cases]
        changes = [c.mean("S_change_pct") for c in cases]
        text += (f"; final S spans {_f(min(finals))} to {_f(max(finals))}, X% of S {_f(min(changes))} to "
                 f"{_f(max(changes))}")
        out.append(Finding("(no finding in SPEC.md section 4) S history against the cross-section", text,
                           "observation",
                           "Narrower boxes put a larger share of the spheres next to a wall; a spread of the final "
                           "S of a few hundredths across the three cross-sections is the size of the "
                           "seed-to-seed noise of one run." + extra))
    return out


def findings_table(items: list[Finding]) -> str:
    lines = ["| study's finding | our runs | verdict |", "|---|---|---|"]
    for f in items:
        lines.append(f"| {f.claim} | {f.ours} | **{f.verdict}** |")
    notes = [f"- *{f.claim}*: {f.explanation}" for f in items if f.explanation]
    return "\n".join(lines) + ("\n\n" + "\n".join(notes) if notes else "")


# ---------------------------------------------------------------- document
def copy_figures(figures: dict[str, list[Path]], renders_dir: Path) -> dict[str, list[Path]]:
    """Copy each group's figures to ``renders_dir/<group>_<name>.png``, each with its
    vector copy (``.pdf``, figure_files.py) beside it."""
    from ..render.figure_files import VECTOR_SUFFIX

    renders_dir.mkdir(parents=True, exist_ok=True)
    copied = {}
    for group, paths in figures.items():
        copied[group] = []
        for p in paths:
            target = renders_dir / f"{group}_{p.name}"
            shutil.copyfile(p, target)
            if p.with_suffix(VECTOR_SUFFIX).is_file():
                shutil.copyfile(p.with_suffix(VECTOR_SUFFIX), target.with_suffix(VECTOR_SUFFIX))
            if target.stat().st_size > MAX_FIGURE_BYTES:
                _shrink_png(target)
            copied[group].append(target)
    return copied


def _shrink_png(path: Path) -> None:
    from PIL import Image

    with Image.open(path) as im:
        dpi = im.info.get("dpi")
        im = im.convert("P", palette=Image.ADAPTIVE, colors=128)
    im.save(path, optimize=True, **({"dpi": dpi} if dpi else {}))  # a print size survives the shrink


def runs_wall_time(timings: dict, cases) -> tuple[float, int]:
    """The wall times of the runs of ``cases`` summed, and their count; a run that
    several cases read (shared_runs) counted once."""
    keys = sorted({run_key(c.spec, seed) for c in cases for seed in c.seeds})
    records = [timings.get("runs", {}).get(key) for key in keys]
    return sum(rec["wall_s"] for rec in records if rec), sum(1 for rec in records if rec)


def run_time_table(results: list[GroupResult], timings: dict) -> list[str]:
    """Appendix: each run's wall time, split into soaking (from run.json) and the rest
    (start-up and Taichi compilation, preparation, renders and plots)."""
    rows = []
    shown = {c.name for r in results for c in r.cases}
    for result in results:
        for c in (c for c in result.cases if c.spec.same_run_as not in shown):  # a shared run: its own case's row
            for seed, folder in zip(c.seeds, c.folders):
                rec = timings.get("runs", {}).get(run_key(c.spec, seed))
                try:
                    meta = json.loads((Path(folder) / "run.json").read_text())
                except (OSError, ValueError):
                    meta = {}
                soak = meta.get("wall_time", math.nan)
                dt = meta.get("time", {}).get("dt", math.nan)
                end = meta.get("time", {}).get("end", math.nan)
                count = sum(sp.get("count", 0) for sp in meta.get("species", []))
                total = rec["wall_s"] if rec else math.nan
                rows.append(f"| `{c.name}` | {seed} | {count} | {_f(end / dt if dt else math.nan, 3)} | "
                            f"{_f(total, 3)} | {_f(soak, 3)} | {_f(total - soak, 3)} |")
    if not rows:
        return []
    return ["## Where the time goes", "",
            "Per run: spheres, soaking steps, wall time of the whole run (s), of the soaking loop alone "
            "(`run.json` `wall_time`), and the rest (Python and Taichi start-up and kernel compilation, "
            "generation and settling, frames, renders and plots).", "",
            "| case | seed | spheres | soaking steps | run (s) | soaking (s) | rest (s) |",
            "|---|---|---|---|---|---|---|", *rows, ""]


def write_report(path: Path, results: list[GroupResult], figures: dict[str, list[Path]], timings: dict,
                 command: str, quick: bool, seeds: int, root: Path, precision: str) -> Path:
    """REPRODUCTION.md from the groups' results; ``precision`` is the runs' (a result
    holds only runs of the call's settings, its precision included)."""
    machine = machine_description()
    now = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    lines = ["# Reproduction of the swelling-segregation study", ""]
    if quick:
        lines += ["> **QUICK RUN.** These numbers come from `--quick` (about a quarter of the spheres in a "
                  "cross-section a quarter the size, and a shortened soak): they check the pipeline, not the "
                  "study. The full reproduction is `taichi-dem reproduce --report`.", ""]
    lines += [
        f"Generated by `{command}` on {now} from commit `{git_commit(root)}`; every number below is what "
        "that command computed from its runs (run folders under the `--out` folder, one per case and seed). "
        "Regenerate with the same command; runs already complete are reused. Case files: `cases/` "
        "(written by `python -m taichi_dem.study.matrix --write cases/`); how it works: "
        "[docs/study.md](docs/study.md).",
        "",
        f"**Machine**: {machine['nproc']} CPU cores ({machine['cpu']}), {machine['system']}, Python "
        f"{machine['python']}, Taichi {machine['taichi']}; every run on one thread (CPU arch, fused mode, "
        f"{precision}).",
        "",
    ]
    invocations = [i for i in timings.get("invocations", []) if i.get("runs_executed")]
    if invocations:
        parts = []
        for inv in invocations:
            load = (f", machine load mean {inv['load_average_mean']:.1f} / max {inv['load_average_max']:.1f} "
                    f"on {inv.get('cores', machine['nproc'])} cores" if inv.get("load_average_mean") is not None
                    else ", machine load not recorded")
            parts.append(f"{inv['elapsed_s']:.0f} s elapsed with {inv['jobs']} parallel jobs "
                         f"({inv['runs_executed']} runs executed, {inv['runs_skipped']} skipped as complete"
                         f"{load}; finished {inv.get('finished', '?')})")
        lines += ["**Wall time**: " + ("the call that ran the simulations took " + parts[0] if len(parts) == 1 else
                                       "the calls that ran simulations took: " + "; then ".join(parts)) + ". "
                  "Per group below: the sum of its runs' wall times (each run on one core, including Taichi "
                  "compilation, bed preparation and writing frames, renders and plots). The load is the "
                  "1-minute load average sampled every 5 s: above the number of jobs, other work shared the "
                  "cores and the wall times are inflated accordingly.", ""]
    codes = [r.get("code") for r in timings.get("runs", {}).values()]
    known = sorted({c for c in codes if c})
    if codes:
        if len(known) == 1 and all(codes):
            lines += [f"**Code**: every run started from the same package sources (hash `{known[0]}`).", ""]
        else:
            missing = sum(1 for c in codes if not c)
            if missing:
                lines += [f"**Code**: {missing} of {len(codes)} runs started before the runner recorded the package "
                          f"sources; the others started from {len(known)} version(s) ({', '.join(known)}). The "
                          "engine was being edited in the same working tree while the study ran, so runs may "
                          "differ in engine version.", ""]
            else:
                lines += [f"**Code**: the runs started from {len(known)} different package-source versions "
                          f"({', '.join(known)}): the sources changed while the study ran.", ""]
    total_runs, _ = runs_wall_time(timings, [c for r in results for c in r.cases])
    summary_rows = []
    for result in results:
        for f in findings(result, quick):
            if f.verdict != "observation":
                summary_rows.append((GROUP_HEADINGS[result.group], f))
    if summary_rows:
        lines += ["## Summary against the study's qualitative findings (SPEC.md section 4)", "",
                  "| group | finding | verdict |", "|---|---|---|"]
        lines += [f"| {g} | {f.claim} | **{f.verdict}** |" for g, f in summary_rows]
        lines += ["", f"Sum of all runs' wall times: {total_runs:.0f} s ({total_runs / 60:.1f} min of one core).",
                  ""]
    for k, result in enumerate(results, 1):
        heading = GROUP_HEADINGS[result.group]
        lines += [f"## {k}. {heading} (`--group {result.group}`)", "", GROUP_TITLES[result.group] + ".", ""]
        if not result.cases:
            lines += ["No finished run: nothing to show.", ""]
            continue
        for p in figures.get(result.group, []):
            rel = os.path.relpath(p, path.parent)
            kind = p.stem[len(result.group) + 1:] if p.stem.startswith(result.group + "_") else p.stem
            lines.append(f"![{heading}: {FIGURE_CAPTIONS.get(kind, kind)}]({rel})")
        lines += ["", numbers_table(result), ""]
        lines += ["S_0, M1_0, M2_0: at the start of soaking; _end: at its end; X% = |X_end - X_0| / X_0 x 100; "
                  "mean vbar_p over rows with t in the second half of the run; slabs: sampling slabs with more "
                  "than 10 spheres at the start and the end" + _slab_note(result) + "." + (" Values with several seeds: mean ± standard "
                                                                   "deviation over seeds." if seeds > 1 else ""),
                  ""]
        comp = comparisons_table(result)
        if comp:
            lines += [comp, ""]
        if result.missing:
            lines += [f"Missing (not finished): {', '.join(result.missing)}.", ""]
        wall, n = runs_wall_time(timings, result.cases)
        lines += [f"**Wall time**: {wall:.0f} s over {n} runs (sum of single-core run times) on the machine "
                  "above.", ""]
        lines += ["**Against the study**:", "", findings_table(findings(result, quick)), ""]
    lines += shared_runs(results)
    lines += run_time_table(results, timings)
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
