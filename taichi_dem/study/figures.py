"""The study's figures, per group, from :class:`~taichi_dem.study.results.GroupResult`.

* ``S.png``: segregation index S against soaking time (every group; the figure of the
  scale and cross-section studies);
* ``indices.png``: S, M1 and M2 against time, three panels (size-ratio groups and
  kinetics);
* ``index_change.png``: bars of X% = |X_final - X_0| / X_0 x 100 for S, M1, M2 per case
  (size-ratio groups and kinetics);
* ``vbar_p.png``: relative percolation velocity vbar_p against time (every group); for
  the kinetics group with the Student t-test p-values between the rates.

With several seeds a line is the mean over seeds and the band spans their minimum to
maximum; bars show the mean with the seeds' standard deviation as error bars.  Colours
are the chart series of :mod:`taichi_dem.render.palette` (Okabe-Ito); line styles also
tell the cases apart in greyscale.  Legends sit outside the axes (below the panels of
``indices.png``), and each figure is a PNG at 200 dpi with a PDF beside it
(:mod:`taichi_dem.render.figure_files`).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..render import palette
from ..render.figure_files import legend_below, legend_outside, pyplot, save_figure
from .results import CaseResult, GroupResult

TIME_LABEL = "soaking time t (s)"
LABELS = {
    "S": "segregation index S (-)",
    "M1": "Lacey M1 (-)",
    "M2": "Govender M2 (-)",
    "vbar_p": "relative percolation\nvelocity vbar_p (-)",
}
LINE_STYLES = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1, 1, 1))]
GROUP_TITLES = {
    "scale": "Scale study: small (0.01 m box) and scaled-up (0.1 m box) systems, SR 1.5",
    "cross_section": "Cross-section study: H0 = 0.02 m, SR 1.5",
    "size_ratio_mixed": "Mixed beds: size ratio",
    "kinetics": "Swelling kinetics: SR 2 mixed bed",
    "layered": "Layered beds (fines on top): size ratio",
}
# vbar_p = D_p / (H - H0) is 0/0 at t = 0 and noisy while the bed has barely risen; the
# curves start at the second output row.
VBAR_P_SKIP_ROWS = 1


def _style(group: str, k: int, case: CaseResult) -> dict:
    """Colour and line style of case ``k``: in the scale study colour = sphere count and
    line style = system, elsewhere one of each per case."""
    if group == "scale":
        colour_index = {500: 0, 1000: 1, 3000: 2}.get(int(case.spec.parameter), k)
        return {"color": palette.series_hex(colour_index),
                "linestyle": "-" if case.spec.system == "small system" else "--"}
    return {"color": palette.series_hex(k), "linestyle": LINE_STYLES[k % len(LINE_STYLES)]}


def _draw_series(ax, group: str, cases: list[CaseResult], column: str, skip_rows: int = 0) -> None:
    for k, case in enumerate(cases):
        values = case.series[column][:, skip_rows:]
        t = case.t[skip_rows:]
        style = _style(group, k, case)
        with np.errstate(all="ignore"):
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                mean = np.nanmean(values, axis=0)
                low, high = np.nanmin(values, axis=0), np.nanmax(values, axis=0)
        label = case.spec.label + (f" ({len(case.seeds)} seeds)" if len(case.seeds) > 1 else "")
        ax.plot(t, mean, label=label, linewidth=1.5, **style)
        if len(case.seeds) > 1:
            ax.fill_between(t, low, high, color=style["color"], alpha=0.2, linewidth=0)
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(LABELS[column])
    ax.grid(True, alpha=0.3)


def plot_index(result: GroupResult, column: str, out: Path, skip_rows: int = 0, note: str = "") -> Path:
    """One index against time; ``note`` (e.g. the p-values) goes in a panel below."""
    plt = pyplot()
    if note:
        rows = note.count("\n") + 1
        fig, (ax, text_ax) = plt.subplots(2, 1, figsize=(6.4, 4.0 + 0.16 * rows), constrained_layout=True,
                                          gridspec_kw={"height_ratios": [4.0, 0.16 * rows + 0.1]})
        text_ax.axis("off")
        text_ax.text(0.0, 1.0, note, transform=text_ax.transAxes, fontsize=7, va="top", ha="left",
                     family="monospace")
    else:
        fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    _draw_series(ax, result.group, result.cases, column, skip_rows)
    if column == "vbar_p":
        ax.axhline(0.0, color="0.3", linewidth=0.8)
    legend_outside(ax, fontsize=7)
    ax.set_title(GROUP_TITLES.get(result.group, result.group), fontsize=9)
    return save_figure(fig, out)


def plot_indices(result: GroupResult, out: Path) -> Path:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 4.0), constrained_layout=True)
    for ax, column in zip(axes, ("S", "M1", "M2")):
        _draw_series(ax, result.group, result.cases, column)
    legend_below(fig, axes[0], fontsize=7)
    fig.suptitle(GROUP_TITLES.get(result.group, result.group), fontsize=10)
    return save_figure(fig, out)


def plot_index_change(result: GroupResult, out: Path) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0), constrained_layout=True)
    columns = ("S", "M1", "M2")
    n = len(result.cases)
    width = 0.8 / max(n, 1)
    centres = np.arange(len(columns))
    for k, case in enumerate(result.cases):
        means = np.array([case.mean(f"{c}_change_pct") for c in columns])
        stds = np.array([case.std(f"{c}_change_pct") for c in columns]) if len(case.seeds) > 1 else None
        xs = centres - 0.4 + width * (k + 0.5)
        bars = ax.bar(xs, np.nan_to_num(means), width=width * 0.92, color=palette.series_hex(k),
                      yerr=None if stds is None else np.nan_to_num(stds), capsize=2, label=case.spec.label)
        for bar, value in zip(bars, means):
            ax.annotate("n/a" if not math.isfinite(value) else f"{value:.0f}",
                        (bar.get_x() + bar.get_width() / 2, bar.get_height()), ha="center", va="bottom",
                        fontsize=6)
    ax.set_xticks(centres, list(columns))
    ax.set_ylabel("index change X% = |X_final - X_0| / X_0 (%)")
    ax.grid(True, axis="y", alpha=0.3)
    legend_outside(ax, fontsize=7)
    ax.set_title(GROUP_TITLES.get(result.group, result.group), fontsize=9)
    return save_figure(fig, out)


def p_value_note(result: GroupResult) -> str:
    lines = ["Student t-test on vbar_p (2nd half):"]
    for c in result.comparisons:
        a = next(r.spec.label for r in result.cases if r.name == c.a)
        b = next(r.spec.label for r in result.cases if r.name == c.b)
        rep = "" if not math.isfinite(c.replicate_p) else f", seeds p = {c.replicate_p:.3g}"
        lines.append(f"{a} vs {b}: p = {c.student_p:.3g}{rep}")
    return "\n".join(lines)


FIGURES = {
    "scale": ("S", "vbar_p"),
    "cross_section": ("S", "vbar_p"),
    "size_ratio_mixed": ("indices", "index_change", "vbar_p", "S"),
    "kinetics": ("indices", "index_change", "vbar_p", "S"),
    "layered": ("indices", "index_change", "vbar_p", "S"),
}


def group_figures(result: GroupResult, out_dir) -> list[Path]:
    """Every figure of one group into ``out_dir``; returns the paths (none when the
    group has no finished run)."""
    out_dir = Path(out_dir)
    if not result.cases:
        return []
    written = []
    for kind in FIGURES[result.group]:
        if kind == "indices":
            written.append(plot_indices(result, out_dir / "indices.png"))
        elif kind == "index_change":
            written.append(plot_index_change(result, out_dir / "index_change.png"))
        elif kind == "vbar_p":
            note = p_value_note(result) if result.group == "kinetics" and result.comparisons else ""
            written.append(plot_index(result, "vbar_p", out_dir / "vbar_p.png", skip_rows=VBAR_P_SKIP_ROWS,
                                      note=note))
        else:
            written.append(plot_index(result, kind, out_dir / f"{kind}.png"))
    return written
