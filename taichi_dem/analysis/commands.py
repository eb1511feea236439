"""``taichi-dem analyze`` and ``taichi-dem compare``: thin commands over the analysis
library (docs/analysis.md)."""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

import numpy as np

from .. import arguments
from ..errors import UserError
from ..io.run_folder import CsvLog, RunFolder, read_csv
from .cells import Box
from .mixing import MIN_SPHERES
from .percolation import BED_HEIGHT_PERCENTILE
from .statistics import (index_change_percent, replicate_summary, second_half, student_t_test,
                         welch_t_test, finite)
from .table import (DEFAULT_DENSITY, table_from_liggghts, table_from_pvd,
                    table_from_run_folder)

INDEX_NAME = "indices.csv"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "analyze", help="compute the mixing and percolation indices of a run (or LIGGGHTS dumps)",
        description="Recompute the indices table (S, M1, M2, centres of mass, bed height, D_p, v_p, "
                    "v_b, vbar_p) at every frame of a run folder, a .pvd series or LIGGGHTS "
                    "'dump custom' files, and write it as CSV. Definitions: docs/analysis.md.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("paths", nargs="+", metavar="PATH",
                   help="a run folder, a .pvd file, or (with --format liggghts) dump files or a quoted glob")
    p.add_argument("--format", choices=["auto", "run", "pvd", "liggghts"], default="auto",
                   help="input kind; auto: a folder is a run folder, *.pvd a series, a file "
                        "starting with 'ITEM:' a LIGGGHTS dump")
    p.add_argument("--out", metavar="FILE.csv", type=arguments.output_file,
                   help="output CSV (default: indices.csv in the run folder, beside the .pvd, "
                        "or beside the first dump file)")
    p.add_argument("--species", metavar="TYPE=NAME,...", type=arguments.species_map,
                   help="atom type to species name, e.g. 1=fine,2=coarse (LIGGGHTS types; in "
                        "taichi_dem frames type = species index + 1); needed for dumps and for a "
                        ".pvd without run.json")
    p.add_argument("--fine", metavar="NAME", type=arguments.name, help="species playing 'fine' (default: run.json's "
                   "analysis.fine, else 'fine')")
    p.add_argument("--coarse", metavar="NAME", type=arguments.name, help="species playing 'coarse' (default: run.json's "
                   "analysis.coarse, else 'coarse')")
    p.add_argument("--cell-size", type=arguments.positive_real, metavar="M",
                   help="slab thickness or cube edge, m (default: run.json's analysis.cell_size, "
                        "else the largest sphere radius in the final frame)")
    p.add_argument("--cells", choices=["slab", "cube"], default="slab",
                   help="sampling cells: horizontal slabs of the full cross-section, or cubes")
    p.add_argument("--min-spheres", type=arguments.non_negative_int, default=MIN_SPHERES, metavar="N",
                   help="a cell counts when it holds more than N spheres")
    p.add_argument("--bed-percentile", type=arguments.percentile, default=BED_HEIGHT_PERCENTILE, metavar="P",
                   help="bed height = P-th percentile of the sphere tops z + r")
    p.add_argument("--box", metavar="XLO,YLO,ZLO,XHI,YHI,ZHI", type=arguments.box,
                   help="container box, m (default: run.json's box, the dump's BOX BOUNDS, or "
                        "the spheres' bounding box in the final frame)")
    p.add_argument("--dt", type=arguments.positive_real, metavar="S", help="LIGGGHTS time step, s (dumps only; required)")
    p.add_argument("--t0-step", type=arguments.non_negative_int, metavar="STEP",
                   help="LIGGGHTS timestep at which soaking starts, t = (timestep - STEP) * dt "
                        "(default: the first dump's timestep); earlier dumps are skipped")
    p.add_argument("--density", type=arguments.positive_real, default=DEFAULT_DENSITY, metavar="KG_M3",
                   help="sphere density for masses when a dump has no mass column")
    p.set_defaults(func=analyze_command)

    c = subparsers.add_parser(
        "compare", help="compare the indices of several runs (X%%, mean vbar_p, t-tests)",
        description="Read each run's indices.csv and print, per run, the initial and final S, M1, "
                    "M2, their change X%%, the mean relative percolation velocity vbar_p over the "
                    "second half of the run, and the p-values of Student's and Welch's t-tests "
                    "between every pair of runs on those vbar_p samples. Runs given the same "
                    "--labels entry are replicates: they are also summarised together.")
    c.add_argument("runs", nargs="+", metavar="RUN", help="run folders (or indices.csv files)")
    c.add_argument("--labels", metavar="A,B,...", type=arguments.name_list, help="one label per run (default: folder names); "
                   "repeat a label to group replicate seeds")
    c.add_argument("--out", metavar="FILE.csv", type=arguments.output_file,
                   help="also write the per-run table as CSV")
    c.add_argument("--plot", metavar="DIR", type=arguments.output_folder,
                   help="also draw comparison charts into DIR")
    c.set_defaults(func=compare_command)


# ---------------------------------------------------------------- analyze

def _box_option(values: tuple[float, ...] | None) -> Box | None:
    """The --box option's six numbers (checked by arguments.box) as a Box."""
    return None if values is None else Box(tuple(values[:3]), tuple(values[3:]))


def _detect_format(paths: list[str]) -> str:
    if len(paths) == 1:
        p = Path(paths[0])
        if p.is_dir():
            return "run"
        if p.suffix == ".pvd":
            return "pvd"
    from ..io.liggghts import expand_dump_paths

    try:
        first = expand_dump_paths(paths[0])[0]
    except UserError:
        raise UserError(f"{paths[0]} does not exist; give a run folder, a .pvd file, or LIGGGHTS "
                        "dump files with --format liggghts") from None
    with open(first, errors="replace") as fh:
        head = fh.read(64).lstrip()
    if head.startswith("ITEM:"):
        return "liggghts"
    raise UserError(f"{first} is neither a run folder, a .pvd series nor a LIGGGHTS dump (it does "
                    "not start with 'ITEM:'); give --format to say what it is")


def analyze_command(args) -> int:
    fmt = args.format if args.format != "auto" else _detect_format(args.paths)
    if fmt != "liggghts" and len(args.paths) != 1:
        raise UserError(f"give one run folder or .pvd file, not {len(args.paths)} paths "
                        "(several paths are for --format liggghts)")
    box = _box_option(args.box)
    species_map = args.species
    options = dict(fine=args.fine, coarse=args.coarse, cell_size=args.cell_size,
                   cell_shape=args.cells, min_spheres=args.min_spheres,
                   bed_height_percentile=args.bed_percentile)
    path = Path(args.paths[0])
    if fmt == "run":
        if species_map is not None:
            raise UserError("--species is for LIGGGHTS dumps and bare .pvd files; a run folder "
                            "names its species in run.json")
        table = table_from_run_folder(path, box=box, **options)
        default_out = path / INDEX_NAME
    elif fmt == "pvd":
        table = table_from_pvd(path, species_map=species_map, box=box, **options)
        default_out = path.parent / INDEX_NAME
    else:
        if species_map is None:
            raise UserError("LIGGGHTS dumps need --species TYPE=NAME,... to map atom types to "
                            "species, e.g. --species 1=fine,2=coarse")
        if args.dt is None:
            raise UserError("LIGGGHTS dumps need --dt, the simulation time step in s "
                            "(time = timestep * dt), e.g. --dt 4e-4")
        table = table_from_liggghts(args.paths, species_map, args.dt, t0_step=args.t0_step,
                                    density=args.density, box=box, **options)
        from ..io.liggghts import expand_dump_paths

        default_out = expand_dump_paths(args.paths[0])[0].parent / INDEX_NAME
    out = Path(args.out) if args.out else default_out
    table.write_csv(out)
    if table.rows:
        t = table.column("t")
        print(f"wrote {len(table.rows)} rows (t = {t[0]:g} to {t[-1]:g} s) to {out}")
    else:
        print(f"wrote the header only (no frame at t >= 0) to {out}")
    return 0


# ---------------------------------------------------------------- compare

@dataclass
class RunSummary:
    label: str  # unique per run (a repeated --labels entry gets #1, #2...)
    folder: Path
    csv: Path
    values: dict
    vbar_p_samples: np.ndarray


SUMMARY_COLUMNS = ["run", "rows", "t_end", "S_0", "S_end", "S_change_pct", "M1_0", "M1_end",
                   "M1_change_pct", "M2_0", "M2_end", "M2_change_pct", "vbar_p_mean", "vbar_p_std",
                   "vbar_p_count"]


def _locate_indices(run: str) -> tuple[Path, Path]:
    p = Path(run)
    if p.is_file() and p.suffix == ".csv":
        return p.parent, p
    folder = RunFolder(p)  # raises a UserError for anything that is not a run folder
    csv = folder.path / INDEX_NAME
    if not csv.is_file():
        raise UserError(f"{folder.path} has no {INDEX_NAME}; compute it with "
                        f"'taichi-dem analyze {folder.path}'")
    return folder.path, csv


def summarise_run(run: str, label: str | None = None) -> RunSummary:
    folder, csv = _locate_indices(run)
    table = read_csv(csv)
    if not table:
        raise UserError(f"{csv} has no rows; rerun 'taichi-dem analyze {folder}'")
    missing = [c for c in ("t", "S", "M1", "M2", "vbar_p") if c not in table]
    if missing:
        raise UserError(f"{csv} lacks the column {', '.join(missing)}; it is not an indices table "
                        f"(recompute it with 'taichi-dem analyze {folder}')")
    for c in ("t", "S", "M1", "M2", "vbar_p"):
        if not isinstance(table[c], np.ndarray):
            raise UserError(f"{csv}: column {c} holds text, not numbers; the table is damaged")
    values = {"run": label or folder.name, "rows": len(table["t"]), "t_end": float(np.nanmax(table["t"]))}
    for name in ("S", "M1", "M2"):
        a = finite(table[name])
        values[f"{name}_0"] = float(a[0]) if a.size else math.nan
        values[f"{name}_end"] = float(a[-1]) if a.size else math.nan
        values[f"{name}_change_pct"] = index_change_percent(table[name])
    samples = second_half(table["t"], table["vbar_p"])
    values["vbar_p_mean"] = float(samples.mean()) if samples.size else math.nan
    values["vbar_p_std"] = float(samples.std(ddof=1)) if samples.size > 1 else math.nan
    values["vbar_p_count"] = int(samples.size)
    return RunSummary(values["run"], folder, csv, values, samples)


def _fmt(v) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return "nan" if v is None or not math.isfinite(v) else f"{v:.4g}"


def _print_table(columns: list[str], rows: list[list]) -> None:
    cells = [columns] + [[_fmt(v) for v in r] for r in rows]
    widths = [max(len(r[k]) for r in cells) for k in range(len(columns))]
    for r in cells:
        print("  ".join(v.rjust(w) if k else v.ljust(w) for k, (v, w) in enumerate(zip(r, widths))))


def compare_command(args) -> int:
    labels = [s.strip() for s in args.labels.split(",")] if args.labels else [None] * len(args.runs)
    if len(labels) != len(args.runs):
        raise UserError(f"--labels gives {len(labels)} labels for {len(args.runs)} runs; give one per run")
    runs = [summarise_run(r, lab) for r, lab in zip(args.runs, labels)]
    names = [r.label for r in runs]
    groups: dict[str, list[RunSummary]] = {}
    if args.labels:
        for r in runs:
            groups.setdefault(r.label, []).append(r)
        for label, g in groups.items():
            if len(g) > 1:  # replicates: tell the runs apart in the per-run tables
                for k, r in enumerate(g, 1):
                    r.label = r.values["run"] = f"{label}#{k}"
    elif len(set(names)) != len(names):  # same folder names: use the paths
        for r, path in zip(runs, args.runs):
            r.label = r.values["run"] = str(path)

    print("Indices per run (0: first time, end: last time, change_pct: X% = |X_end - X_0| / X_0 * 100;")
    print("vbar_p over the second half of the run):")
    _print_table(SUMMARY_COLUMNS, [[r.values[c] for c in SUMMARY_COLUMNS] for r in runs])

    if len(runs) > 1:
        print()
        print("t-tests between runs on their second-half vbar_p samples (two-sided p-values):")
        rows = []
        for a, b in combinations(runs, 2):
            st, we = student_t_test(a.vbar_p_samples, b.vbar_p_samples), welch_t_test(a.vbar_p_samples, b.vbar_p_samples)
            rows.append([a.label, b.label, st.n_a, st.n_b, st.pvalue, we.pvalue])
        _print_table(["run_a", "run_b", "n_a", "n_b", "student_p", "welch_p"], rows)

    if any(len(g) > 1 for g in groups.values()):
        print()
        print("Replicates (runs sharing a label): mean, std and 95% CI over runs of each run's value:")
        rows = []
        for label, g in groups.items():
            for q in ("vbar_p_mean", "S_change_pct", "M1_change_pct", "M2_change_pct"):
                s = replicate_summary([r.values[q] for r in g])
                rows.append([label, q, s.count, s.mean, s.std, s.ci_low, s.ci_high])
        _print_table(["label", "quantity", "runs", "mean", "std", "ci95_low", "ci95_high"], rows)
        multi = [(k, g) for k, g in groups.items() if len(g) > 1]
        if len(multi) > 1:
            print()
            print("t-tests between replicate groups on the runs' mean vbar_p:")
            rows = []
            for (ka, ga), (kb, gb) in combinations(multi, 2):
                a = [r.values["vbar_p_mean"] for r in ga]
                b = [r.values["vbar_p_mean"] for r in gb]
                rows.append([ka, kb, len(a), len(b), student_t_test(a, b).pvalue, welch_t_test(a, b).pvalue])
            _print_table(["group_a", "group_b", "n_a", "n_b", "student_p", "welch_p"], rows)

    if args.out:
        out = Path(args.out)
        if not out.parent.exists():
            raise UserError(f"cannot write {out}: the folder {out.parent} does not exist")
        log = CsvLog(out, columns=SUMMARY_COLUMNS)
        for r in runs:
            log.append(r.values)
        log.close()
        print(f"\nwrote the per-run table to {out}")

    if args.plot:
        try:
            from ..render.plots import plot_comparison
        except ImportError as exc:
            raise UserError(f"plotting is unavailable in this installation ({exc}); "
                            "run compare without --plot") from None
        out_dir = Path(args.plot)
        out_dir.mkdir(parents=True, exist_ok=True)
        # runs sharing a --labels entry are replicates: one line with a band, one bar
        plot_labels = labels if args.labels else [r.label for r in runs]
        written = plot_comparison([r.folder for r in runs], plot_labels, out_dir)
        for path in written or []:
            print(f"wrote {path}")
    return 0
