"""The study in f32 against the study in f64: how far precision moves its numbers.

Compares, case by case, the final S, M1, M2, the mean vbar_p over the second half
and the final bed height of two study folders made by `taichi-dem reproduce` that
differ only in `--precision` (the same code, cases and seeds), and sets each
difference against the replicate spread: the standard deviation over seeds of the
same number in REPRODUCTION.md (three seeds per case). Two replicate seeds differ by
about sqrt(2) such deviations, so a pooled ratio (rms of the differences over
sqrt(2) x rms of the deviations) near or below 1 says that precision moves the
numbers no more than a change of seed does; its mean says whether it moves them one
way.

    python benchmarks/study_precision.py --run [--seeds 1] [--jobs 2]   # both calls, then the comparison
    python benchmarks/study_precision.py --f64 DIR --f32 DIR             # two study folders made before

Prints a table per case and the pooled lines, and writes
benchmarks/results/study_precision.json.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "study_precision.json"
SPREAD = ROOT / "REPRODUCTION.md"
# number -> (its key in study.results' summary, its column's header in REPRODUCTION.md's case tables)
NUMBERS = {"S": ("S_end", "S_end"), "M1": ("M1_end", "M1_end"), "M2": ("M2_end", "M2_end"),
           "vbar_p": ("vbar_p_mean", "mean vbar_p (2nd half)")}


def replicate_spread(report: Path) -> dict[str, dict[str, float]]:
    """Per case, the standard deviation over seeds of each number (the 'mean ± std'
    cells of REPRODUCTION.md's case tables, found by their headers)."""
    out, columns = {}, None
    for line in report.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.startswith("|") else []
        if cells[:2] == ["case", "seeds"]:
            columns = {header: k for k, header in enumerate(cells)}
            continue
        match = re.fullmatch(r"`([^`]+)`", cells[0]) if cells and columns else None
        if not match or len(cells) != len(columns) or not cells[1].isdigit() or int(cells[1]) < 2:
            continue
        spread = {}
        for name, (_key, header) in NUMBERS.items():
            parts = cells[columns[header]].split("±")
            spread[name] = float(parts[1]) if len(parts) == 2 else math.nan
        out[match.group(1)] = spread
    return out


def study_numbers(folder: Path, seed: int, precision: str) -> dict[str, dict[str, float]]:
    """Per complete run of the study folder at ``seed``: the numbers compared, and the
    bed height at the end.  A run of another precision stops the comparison."""
    from taichi_dem.analysis.commands import summarise_run
    from taichi_dem.io.run_folder import read_csv
    from taichi_dem.study.matrix import study_cases

    out = {}
    for spec in study_cases():
        run = folder / spec.run_name / f"seed{seed}"
        if spec.same_run_as or not (run / "run.json").is_file():
            continue
        meta = json.loads((run / "run.json").read_text())
        if meta.get("status") != "complete":
            continue
        if meta["engine"]["precision"] != precision:
            raise SystemExit(f"{run} is an {meta['engine']['precision']} run, not {precision}")
        values = summarise_run(str(run)).values
        numbers = {name: float(values[key]) for name, (key, _header) in NUMBERS.items()}
        numbers["bed_height"] = float(read_csv(run / "indices.csv")["bed_height"][-1])
        out[spec.run_name] = numbers
    return out


def rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


def mean(values: list[float]) -> float:
    return sum(values) / len(values) if values else math.nan


def compare(f64_folder: Path, f32_folder: Path, seeds: int, spread: dict) -> dict:
    """Per run and pooled: f32 - f64 of each number, against its replicate sd."""
    rows = []
    pooled = {name: {"differences": [], "deviations": []} for name in NUMBERS}
    relative_heights = []
    for seed in range(1, seeds + 1):
        f64_runs, f32_runs = study_numbers(f64_folder, seed, "f64"), study_numbers(f32_folder, seed, "f32")
        for case in sorted(set(f64_runs) & set(f32_runs)):
            low, high = f64_runs[case], f32_runs[case]
            row = {"case": case, "seed": seed}
            for name in NUMBERS:
                difference = high[name] - low[name]
                deviation = spread.get(case, {}).get(name, math.nan)
                row[name] = {"f64": low[name], "f32": high[name], "diff": difference, "sd": deviation}
                if math.isfinite(difference) and math.isfinite(deviation):
                    pooled[name]["differences"].append(difference)
                    pooled[name]["deviations"].append(deviation)
            relative = high["bed_height"] / low["bed_height"] - 1.0 if low["bed_height"] > 0 else math.nan
            row["bed_height"] = {"f64": low["bed_height"], "f32": high["bed_height"], "relative": relative}
            if math.isfinite(relative):
                relative_heights.append(relative)
            rows.append(row)
    summary = {}
    for name in NUMBERS:
        differences, deviations = pooled[name]["differences"], pooled[name]["deviations"]
        summary[name] = {"runs": len(differences), "rms_diff": rms(differences), "mean_diff": mean(differences),
                         "rms_sd": rms(deviations),
                         "ratio": rms(differences) / (math.sqrt(2.0) * rms(deviations)) if differences else math.nan}
    summary["bed_height"] = {"runs": len(relative_heights), "rms_relative": rms(relative_heights),
                             "mean_relative": mean(relative_heights)}
    return {"rows": rows, "pooled": summary}


def finite_or_none(value):
    """JSON has no NaN: a number that is not finite is written as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    return value


def print_table(result: dict) -> None:
    print("| case | seed | " + " | ".join(f"{n} f64 -> f32 (in sd)" for n in NUMBERS) + " | bed height |")
    print("|---|---|" + "---|" * (len(NUMBERS) + 1))
    for row in result["rows"]:
        cells = []
        for name in NUMBERS:
            c = row[name]
            z = c["diff"] / c["sd"] if c["sd"] and math.isfinite(c["sd"]) else math.nan
            cells.append(f"{c['f64']:.4g} -> {c['f32']:.4g} ({z:+.1f})")
        cells.append(f"{100 * row['bed_height']['relative']:+.2f} %")
        print(f"| `{row['case']}` | {row['seed']} | " + " | ".join(cells) + " |")
    print()
    for name in NUMBERS:
        p = result["pooled"][name]
        print(f"{name}: {p['runs']} runs, rms of the differences {p['rms_diff']:.4f} (mean {p['mean_diff']:+.4f}); "
              f"replicate sd (rms over cases) {p['rms_sd']:.4f}; ratio to two seeds' difference {p['ratio']:.2f}")
    h = result["pooled"]["bed_height"]
    print(f"bed height: rms of the relative differences {100 * h['rms_relative']:.2f} % "
          f"(mean {100 * h['mean_relative']:+.2f} %)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", action="store_true", help="make both study folders first (two reproduce calls)")
    p.add_argument("--f64", type=Path, help="study folder made with --precision f64")
    p.add_argument("--f32", type=Path, help="study folder made with --precision f32")
    p.add_argument("--seeds", type=int, default=1)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--spread", type=Path, default=SPREAD, help="report whose tables give the replicate spread")
    args = p.parse_args()
    spread = replicate_spread(args.spread)
    walls = {}
    with tempfile.TemporaryDirectory() as tmp:
        if args.run:
            from study_bench import reproduce  # the study's call as study_bench.py times it

            for precision in ("f64", "f32"):
                work = Path(tmp) / precision
                row = reproduce(ROOT, work, args.seeds, args.jobs, extra=("--precision", precision))
                walls[precision] = row["wall_s"]
                setattr(args, precision, work / "study")
                print(f"reproduce --precision {precision}: {walls[precision]:.0f} s", flush=True)
        elif not (args.f64 and args.f32):
            p.error("give --run, or both --f64 and --f32")
        result = compare(args.f64, args.f32, args.seeds, spread)
    result.update({"seeds": args.seeds, "wall_s": walls, "spread": str(args.spread.name),
                   "load_average": os.getloadavg()})
    print_table(result)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(finite_or_none(result), indent=1, allow_nan=False) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
