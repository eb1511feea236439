"""Parameter sweeps: the Cartesian product of grids of case entries times replicate
seeds, one run folder each, and their summary.

A grid is ``KEY=V1,V2,...`` (``KEY`` a dotted case entry as for ``--set``; values in
``--set`` syntax, split at commas outside brackets, so ``box.upper=[0.1,0.1,1],[0.2,0.2,1]``
gives two values).  The grid point of values ``v1, v2`` of keys ``k1, k2`` runs in
``OUT/k1=v1__k2=v2/seed<K>/`` (each value's text with any character other than
``A-Z a-z 0-9 . _ = + -`` replaced by ``_``), seeds K = 1..N as ``--set seed=K``.

The summary reads each complete run's ``indices.csv``: every index at the end (its last
finite value), S, M1 and M2 at the start and their change X%, and the mean vbar_p
over the second half of the run (:func:`taichi_dem.analysis.commands.summarise_run`);
per grid point the mean and the sample standard deviation over its seeds.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserError
from .runs import BatchRun, safe_name

MAX_NAME = 120
SUMMARY_RUNS_NAME = "summary_runs.csv"
SUMMARY_NAME = "summary.csv"
SWEEP_NAME = "sweep.json"
LEADING = ("S_0", "S_end", "S_change_pct", "M1_0", "M1_end", "M1_change_pct", "M2_0", "M2_end", "M2_change_pct",
           "vbar_p_mean")


@dataclass(frozen=True)
class Grid:
    key: str
    values: tuple[str, ...]


def split_values(text: str) -> list[str]:
    """``text`` split at commas outside brackets and quotes, each part stripped."""
    parts, depth, quote, current = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(current).strip())
            current = []
            continue
        current.append(ch)
    parts.append("".join(current).strip())
    return parts


def parse_grid(text: str) -> Grid:
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise UserError(f"--grid {text!r}: give KEY=V1,V2,... (e.g. species.coarse.radius=3e-3,4e-3)")
    if key == "seed":
        raise UserError("--grid seed=...: replicate seeds are --seeds N (seeds 1..N)")
    parts = split_values(values)
    if any(not p for p in parts):
        raise UserError(f"--grid {text!r}: an empty value (two commas in a row, or one at an end)")
    if len(set(parts)) != len(parts):
        raise UserError(f"--grid {text!r}: a value is given twice")
    return Grid(key, tuple(parts))


def check_grids(grids: list[Grid], sets: list[str]) -> None:
    keys = [g.key for g in grids]
    twice = sorted({k for k in keys if keys.count(k) > 1})
    if twice:
        raise UserError(f"--grid {', '.join(twice)} given more than once; give each key once with all its values")
    for s in sets:
        key = s.partition("=")[0].strip()
        if key == "seed":
            raise UserError("--set seed=...: replicate seeds are --seeds N (seeds 1..N)")
        if key in keys:
            raise UserError(f"{key} is both a --grid and a --set key; give it once")


def point_name(pairs: list[tuple[str, str]]) -> str:
    """The folder name of a grid point: ``k1=v1__k2=v2`` made file-system safe, cut to
    a length every file system takes (with a hash of the whole name when cut)."""
    if not pairs:
        return "base"
    name = "__".join(f"{k}={safe_name(v)}" for k, v in pairs)
    if len(name) > MAX_NAME:
        digest = hashlib.sha256(name.encode()).hexdigest()[:10]
        name = f"{name[:MAX_NAME - 11]}-{digest}"
    return name


@dataclass(frozen=True)
class Point:
    """One grid point: its (key, value text) pairs and its folder name."""

    pairs: tuple[tuple[str, str], ...]
    name: str

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.pairs) or "base"

    @property
    def overrides(self) -> tuple[str, ...]:
        return tuple(f"{k}={v}" for k, v in self.pairs)


def grid_points(grids: list[Grid]) -> list[Point]:
    """The Cartesian product of ``grids``, first grid slowest; names must be unique."""
    points = []
    for values in itertools.product(*(g.values for g in grids)):
        pairs = tuple(zip((g.key for g in grids), values))
        points.append(Point(pairs, point_name(list(pairs))))
    names = [p.name for p in points]
    clashes = sorted({n for n in names if names.count(n) > 1})
    if clashes:
        raise UserError(f"grid values give the same folder name {clashes[0]!r} (they differ only in characters "
                        "that are not file-system safe); write the values differently")
    return points


def sweep_runs(case_path: Path, grids: list[Grid], seeds: int, sets: list[str], out: Path) -> list[BatchRun]:
    """One :class:`BatchRun` per grid point and seed 1..``seeds``, in ``out``.  Every
    combination is loaded once here, so an impossible value stops the sweep before it
    starts, naming the run."""
    from ..config import load_case
    from ..errors import CaseError

    check_grids(grids, sets)
    if seeds < 1:
        raise UserError(f"--seeds must be 1 or more, not {seeds}")
    runs = []
    for point in grid_points(grids):
        for seed in range(1, seeds + 1):
            overrides = (*sets, *point.overrides, f"seed={seed}")
            try:
                load_case(case_path, overrides=list(overrides))
            except CaseError as exc:
                raise UserError(f"grid point {point.label}: {exc}") from None
            runs.append(BatchRun(f"{point.name}/seed{seed}", Path(case_path), overrides,
                                 out / point.name / f"seed{seed}", labels={"point": point.name, "seed": seed}))
    return runs


def write_sweep_description(out: Path, case_path: Path, grids: list[Grid], seeds: int, sets: list[str]) -> Path:
    path = out / SWEEP_NAME
    data = {"case": str(case_path), "grids": [{"key": g.key, "values": list(g.values)} for g in grids],
            "seeds": seeds, "set": list(sets),
            "points": [{"name": p.name, "values": dict(p.pairs)} for p in grid_points(grids)]}
    path.write_text(json.dumps(data, indent=2) + "\n")
    return path


# ---------------------------------------------------------------- the summary
def run_values(folder: Path) -> dict[str, float]:
    """Every index of one run at the end, with S, M1, M2 at the start, their X% and the
    second-half mean of vbar_p (module docstring)."""
    from ..analysis.commands import summarise_run
    from ..analysis.statistics import finite
    from ..io.run_folder import read_csv

    summary = summarise_run(str(folder))
    values = {k: summary.values[k] for k in LEADING}
    table = read_csv(Path(folder) / "indices.csv")
    for column, data in table.items():
        if column == "t" or not isinstance(data, np.ndarray) or f"{column}_end" in values:
            continue
        a = finite(data)
        values[f"{column}_end"] = float(a[-1]) if a.size else math.nan
    return values


@dataclass
class PointSummary:
    point: Point
    seeds: list[int]
    folders: list[Path]
    values: dict[str, list[float]]  # quantity -> per-seed values

    def mean(self, q: str) -> float:
        from ..analysis.statistics import replicate_summary

        return replicate_summary(self.values.get(q, [])).mean

    def std(self, q: str) -> float:
        from ..analysis.statistics import replicate_summary

        return replicate_summary(self.values.get(q, [])).std


def summarise(points: list[Point], runs: list[BatchRun], complete: set[str]) -> tuple[list[PointSummary], list[str]]:
    """Per grid point, the values of its complete runs (``complete``: their keys);
    returns the summaries and the quantity names in table order."""
    summaries, quantities = [], list(LEADING)
    for point in points:
        mine = [r for r in runs if r.labels.get("point") == point.name and r.key in complete]
        values: dict[str, list[float]] = {}
        for run in mine:
            v = run_values(run.folder)
            for q, x in v.items():
                if q not in quantities:
                    quantities.append(q)
                values.setdefault(q, []).append(x)
        seeds = [r.labels["seed"] for r in mine]
        summaries.append(PointSummary(point, seeds, [r.folder for r in mine], values))
    return summaries, quantities


def write_summaries(out: Path, grids: list[Grid], summaries: list[PointSummary], quantities: list[str]) -> list[Path]:
    """``summary_runs.csv`` (one row per run) and ``summary.csv`` (one row per grid
    point: the number of seeds and each quantity's mean and std over them)."""
    from ..io.run_folder import CsvLog

    keys = [g.key for g in grids]
    per_run = CsvLog(out / SUMMARY_RUNS_NAME, columns=["point", *keys, "seed", "folder", *quantities])
    per_point = CsvLog(out / SUMMARY_NAME, columns=["point", *keys, "seeds",
                                                     *[f"{q}_{s}" for q in quantities for s in ("mean", "std")]])
    for s in summaries:
        given = dict(s.point.pairs)
        for k, (seed, folder) in enumerate(zip(s.seeds, s.folders)):
            per_run.append({"point": s.point.name, **given, "seed": seed, "folder": str(folder),
                            **{q: s.values[q][k] for q in quantities if q in s.values}})
        row = {"point": s.point.name, **given, "seeds": len(s.seeds)}
        for q in quantities:
            row[f"{q}_mean"], row[f"{q}_std"] = s.mean(q), s.std(q)
        per_point.append(row)
    per_run.close()
    per_point.close()
    if not summaries or not any(s.seeds for s in summaries):  # CsvLog writes nothing without a row
        for path, log in ((out / SUMMARY_RUNS_NAME, per_run), (out / SUMMARY_NAME, per_point)):
            if not path.exists():
                path.write_text(",".join(log.columns) + "\n")
    return [out / SUMMARY_RUNS_NAME, out / SUMMARY_NAME]


def _cell(mean: float, std: float) -> str:
    if not math.isfinite(mean):
        return "n/a"
    return f"{mean:.4g}" + (f" ± {std:.2g}" if math.isfinite(std) else "")


def format_summary(summaries: list[PointSummary], quantities: list[str], points_per_block: int = 4) -> str:
    """The summary as text: a legend of the grid points, then one row per quantity and
    one column per grid point (mean ± std over seeds), in blocks of a few points."""
    lines = ["Per grid point: mean ± standard deviation over its seeds (X%: change from the start to the end; "
             "vbar_p_mean: over the second half of the run).", ""]
    for k, s in enumerate(summaries, 1):
        lines.append(f"[{k}] {s.point.label}: {len(s.seeds)} seed(s) complete")
    for start in range(0, len(summaries), points_per_block):
        block = summaries[start:start + points_per_block]
        header = ["quantity", *[f"[{start + k + 1}]" for k in range(len(block))]]
        rows = [header] + [[q, *[_cell(s.mean(q), s.std(q)) for s in block]] for q in quantities]
        widths = [max(len(r[c]) for r in rows) for c in range(len(header))]
        lines.append("")
        lines += ["  ".join(v.ljust(w) if c == 0 else v.rjust(w) for c, (v, w) in enumerate(zip(r, widths)))
                  for r in rows]
    return "\n".join(lines)


def plot_sweep(summaries: list[PointSummary], out_dir: Path) -> list[Path]:
    """The comparison charts of ``taichi-dem compare --plot`` across the grid: one line
    per grid point (the mean over its seeds, with a band over them)."""
    from ..render.plots import plot_comparison

    folders, labels = [], []
    for s in summaries:
        folders += s.folders
        labels += [s.point.label] * len(s.folders)
    if not folders:
        return []
    return plot_comparison(folders, labels, out_dir)
