"""Charts of a run and of several runs, with matplotlib (Agg backend, no display).

* :func:`plot_run`: the indices of one run against soaking time (S, M1, M2, vbar_p
  from ``indices.csv``; bed height and percolation distance; diagnostics from
  ``diagnostics.csv``), written to the run folder's ``plots/``.
* :func:`plot_comparison`: several runs overlaid, one chart per index, and a bar
  chart of the index changes X% = |X_final - X_0| / X_0 * 100 for S, M1 and M2 (the
  study's figure types); ``taichi-dem compare --plot DIR`` calls it.

A missing file or column is skipped with a logged message, never an error: a run
that stopped early still gets the charts its tables allow.  Each chart is a PNG at
200 dpi with a PDF beside it (figure_files.py); legends sit outside the axes and
series take palette.series_hex colours.
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from ..errors import UserError
from . import palette
from .figure_files import legend_outside, pyplot, save_figure

log = logging.getLogger(__name__)

# (column, axis label with units, file stem)
INDEX_COLUMNS = [
    ("S", "segregation index S (-)"),
    ("M1", "Lacey mixing index M1 (-)"),
    ("M2", "Govender mixing index M2 (-)"),
    ("vbar_p", "relative percolation velocity vbar_p (-)"),
]
BED_COLUMNS = [
    ("bed_height", "bed height H (m)"),
    ("D_p", "percolation distance D_p (m)"),
]
DIAGNOSTIC_COLUMNS = [
    ("kinetic_energy", "kinetic energy (J)"),
    ("contact_count", "contacts (-)"),
    ("max_overlap_ratio", "largest overlap / radius (-)"),
    ("bed_height", "bed height H (m)"),
]
CHANGE_COLUMNS = ("S", "M1", "M2")
TIME_LABEL = "soaking time t (s)"
LINE_STYLES = ["-", "--", "-.", ":"]


def _read_table(path: Path) -> dict | None:
    from ..io.run_folder import read_csv

    if not path.is_file():
        log.info("plot: %s does not exist; its charts are skipped", path)
        return None
    try:
        table = read_csv(path)
    except (OSError, ValueError) as exc:
        log.warning("plot: cannot read %s (%s); its charts are skipped", path, exc)
        return None
    if not table or "t" not in table:
        log.info("plot: %s has no rows or no 't' column; its charts are skipped", path)
        return None
    return table


def _numeric(table: dict, column: str) -> np.ndarray | None:
    values = table.get(column)
    if values is None:
        return None
    values = np.asarray(values)
    if values.dtype.kind not in "fi":
        return None
    values = values.astype(np.float64)
    return values if np.isfinite(values).any() else None


def _panels(table: dict, columns: list[tuple[str, str]], source: Path) -> list[tuple[str, str, np.ndarray]]:
    present = []
    for column, label in columns:
        values = _numeric(table, column)
        if values is None:
            log.info("plot: %s has no values in column '%s'; that chart is skipped", source, column)
        else:
            present.append((column, label, values))
    return present


def _figure_of_panels(t: np.ndarray, panels, title: str, out_path: Path, log_columns=()) -> Path:
    plt = pyplot()
    count = len(panels)
    cols = 2 if count > 1 else 1
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.0 * cols, 3.4 * rows), squeeze=False,
                             constrained_layout=True)
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    for ax, (column, label, values) in zip(axes.flat, panels):
        ax.plot(t, values, color=palette.series_hex(0), marker="o", markersize=3, linewidth=1.5)
        ax.set_xlabel(TIME_LABEL)
        ax.set_ylabel(label)
        if column in log_columns and np.nanmin(values) > 0:
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return save_figure(fig, out_path)


# chart: (its table, its panels, its title, columns drawn on a log scale), in the order drawn
CHART_SOURCES = {
    "indices": ("indices.csv", INDEX_COLUMNS, "mixing and percolation indices", ()),
    "bed": ("indices.csv", BED_COLUMNS, "bed height and percolation distance", ()),
    "diagnostics": ("diagnostics.csv", DIAGNOSTIC_COLUMNS, "diagnostics", ("kinetic_energy",)),
}
CHARTS = tuple(CHART_SOURCES)


def plot_run(run_folder, charts: tuple[str, ...] = CHARTS) -> list[Path]:
    """Charts of one run in its ``plots/`` folder: ``indices.png`` (S, M1, M2,
    vbar_p), ``bed.png`` (bed height, percolation distance) and ``diagnostics.png``
    (kinetic energy, contacts, overlap, bed height), or those of them ``charts``
    names.  Returns the paths written."""
    from ..io.run_folder import RunFolder

    unknown = set(charts) - set(CHARTS)
    if unknown:
        raise ValueError(f"no chart {sorted(unknown)}; the charts are {', '.join(CHARTS)}")
    run = run_folder if isinstance(run_folder, RunFolder) else RunFolder(run_folder)
    name = run.meta.get("case_name", run.path.name)
    tables, written = {}, []
    for stem in (c for c in CHARTS if c in charts):
        source, columns, what, log_columns = CHART_SOURCES[stem]
        if source not in tables:
            tables[source] = _read_table(run.path / source)
        table = tables[source]
        panels = _panels(table, columns, run.path / source) if table is not None else None
        if panels:
            written.append(_figure_of_panels(np.asarray(table["t"], dtype=np.float64), panels, f"{name}: {what}",
                                             run.plots_dir() / f"{stem}.png", log_columns=log_columns))
    if not written:
        log.warning("plot: %s has no indices.csv or diagnostics.csv with values; no chart made", run.path)
    return written


def index_change(t, values) -> float:
    """X% = |X_final - X_0| / X_0 * 100, X_0 the first finite value at t >= 0 (else
    the first finite value), X_final the last finite value; nan when X_0 is 0 or
    there are fewer than two values."""
    t = np.asarray(t, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(values) & np.isfinite(t)
    if finite.sum() < 2:
        return float("nan")
    soaking = finite & (t >= 0)
    first = np.flatnonzero(soaking if soaking.sum() >= 2 else finite)
    x0, xf = values[first[0]], values[first[-1]]
    if x0 == 0:
        return float("nan")
    return float(abs(xf - x0) / abs(x0) * 100.0)


def _replicate_groups(labels: list[str]) -> dict[str, list[int]]:
    """Run indices per label, in order of first appearance: runs sharing a label are
    replicates of one case."""
    groups: dict[str, list[int]] = {}
    for k, name in enumerate(labels):
        groups.setdefault(name, []).append(k)
    return groups


def _on_common_times(tables: list, column: str):
    """(t, values of shape (runs, times)) of ``column`` in ``tables``: a single run as
    it is, several on the first one's times (the others interpolated, NaN outside
    their span); None when no table has the column."""
    present = [(table, _numeric(table, column)) for table in tables if table is not None]
    present = [(table, values) for table, values in present if values is not None]
    if not present:
        return None
    t_ref = np.asarray(present[0][0]["t"], dtype=np.float64)
    if len(present) == 1:
        return t_ref, present[0][1][None, :]
    rows = []
    for table, values in present:
        t = np.asarray(table["t"], dtype=np.float64)
        ok = np.isfinite(t) & np.isfinite(values)
        rows.append(np.interp(t_ref, t[ok], values[ok], left=np.nan, right=np.nan) if ok.sum() >= 2
                    else np.full_like(t_ref, np.nan))
    return t_ref, np.vstack(rows)


def plot_comparison(run_folders: list, labels: list[str] | None, out_dir) -> list[Path]:
    """Overlay several runs: ``compare_<index>.png`` for S, M1, M2 and vbar_p (one line
    per run, the legend naming each by ``labels``, default the case names), and
    ``compare_index_change.png``, grouped bars of X% for S, M1 and M2.  Runs given the
    same label are replicates (seeds) of one case: they draw one line, the mean over
    them on the first one's output times, with a band from their minimum to their
    maximum, and one bar, their mean X% with the standard deviation as error bar.
    Returns the paths written in ``out_dir``."""
    import warnings

    from ..io.run_folder import RunFolder

    runs = [r if isinstance(r, RunFolder) else RunFolder(r) for r in run_folders]
    if not runs:
        raise UserError("compare --plot needs at least one run folder")
    if labels is None:
        labels = [r.meta.get("case_name", r.path.name) for r in runs]
    if len(labels) != len(runs):
        raise UserError(f"{len(labels)} labels given for {len(runs)} run folders; give one label per run")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tables = [_read_table(r.path / "indices.csv") for r in runs]
    groups = _replicate_groups(list(labels))
    plt = pyplot()
    written = []
    for column, label in INDEX_COLUMNS:
        fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
        drawn = 0
        for k, (name, members) in enumerate(groups.items()):
            series = _on_common_times([tables[m] for m in members], column)
            if series is None:
                continue
            t, values = series
            style = dict(color=palette.series_hex(k), linestyle=LINE_STYLES[k % len(LINE_STYLES)])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
                mean = np.nanmean(values, axis=0)
                low, high = np.nanmin(values, axis=0), np.nanmax(values, axis=0)
            replicates = values.shape[0] > 1
            ax.plot(t, mean, label=f"{name} ({values.shape[0]} runs)" if replicates else name, linewidth=1.6,
                    **style)
            if replicates:
                ax.fill_between(t, low, high, color=style["color"], alpha=0.2, linewidth=0)
            drawn += 1
        if drawn:
            ax.set_xlabel(TIME_LABEL)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            legend_outside(ax, title="case")
            written.append(save_figure(fig, out_dir / f"compare_{column}.png"))
        else:
            log.info("plot: no run has column '%s'; its comparison chart is skipped", column)
            plt.close(fig)

    changes = np.full((len(runs), len(CHANGE_COLUMNS)), np.nan)
    for k, table in enumerate(tables):
        for j, column in enumerate(CHANGE_COLUMNS):
            values = None if table is None else _numeric(table, column)
            if values is not None:
                changes[k, j] = index_change(table["t"], values)
    if np.isfinite(changes).any():
        fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
        width = 0.8 / len(groups)
        centres = np.arange(len(CHANGE_COLUMNS))
        for k, (name, members) in enumerate(groups.items()):
            xs = centres - 0.4 + width * (k + 0.5)
            group_changes = changes[members]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                means = np.nanmean(group_changes, axis=0)
                spread = np.nanstd(group_changes, axis=0, ddof=1) if len(members) > 1 else None
            heights = np.nan_to_num(means, nan=0.0)
            bars = ax.bar(xs, heights, width=width * 0.95, label=name, color=palette.series_hex(k),
                          yerr=None if spread is None else np.nan_to_num(spread), capsize=2)
            for bar, value in zip(bars, means):
                text = "n/a" if not np.isfinite(value) else f"{value:.1f}"
                ax.annotate(text, (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                            ha="center", va="bottom", fontsize=8)
        ax.set_xticks(centres, [f"{c}" for c in CHANGE_COLUMNS])
        ax.set_xlabel("index")
        ax.set_ylabel("index change X% = |X_final - X_0| / X_0 (%)")
        legend_outside(ax, title="case")
        ax.grid(True, axis="y", alpha=0.3)
        written.append(save_figure(fig, out_dir / "compare_index_change.png"))
    else:
        log.info("plot: no run has S, M1 or M2 values; the index-change chart is skipped")
    return written
