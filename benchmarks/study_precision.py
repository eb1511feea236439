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
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "study_precision.json"
SPREAD = ROOT / "REPRODUCTION.md"
# number -> (its key in study.results' summary, its column in REPRODUCTION.md's case tables)
NUMBERS = {"S": ("S_end", 3), "M1": ("M1_end", 6), "M2": ("M2_end", 9), "vbar_p": ("vbar_p_mean", 11)}


def replicate_spread(report: Path) -> dict[str, dict[str, float]]:
    """Per case, the standard deviation over seeds of each number (REPRODUCTION.md's
    'mean ± std' cells)."""
    out = {}
    for line in report.read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        match = re.fullmatch(r"`([^`]+)`", cells[0]) if cells else None
        if not match or len(cells) < 12 or not cells[1].isdigit() or int(cells[1]) < 2:
            continue
        spread = {}
        for name, (_key, column) in NUMBERS.items():
            parts = cells[column].split("±")
            spread[name] = float(parts[1]) if len(parts) == 2 else math.nan
        out[match.group(1)] = spread
    return out


def study_numbers(folder: Path, seed: int) -> dict[str, dict[str, float]]:
    """Per run of the study folder at ``seed``: the numbers compared, and the bed height."""
    from taichi_dem.analysis.commands import summarise_run
    from taichi_dem.io.run_folder import read_csv
    from taichi_dem.study.matrix import study_cases

    out = {}
    for spec in study_cases():
        run = folder / spec.run_name / f"seed{seed}"
        if spec.same_run_as or not (run / "indices.csv").is_file():
            continue
        values = summarise_run(str(run)).values
        numbers = {name: float(values[key]) for name, (key, _c) in NUMBERS.items()}
        numbers["bed_height"] = float(read_csv(run / "indices.csv")["bed_height"][-1])
        out[spec.run_name] = numbers
    return out


def compare(f64: Path, f32: Path, seeds: int, spread: dict) -> dict:
    rows, pooled = [], {name: {"diff": [], "sd": []} for name in [*NUMBERS, "bed_height"]}
    for seed in range(1, seeds + 1):
        a, b = study_numbers(f64, seed), study_numbers(f32, seed)
        for case in sorted(set(a) & set(b)):
            row = {"case": case, "seed": seed}
            for name in NUMBERS:
                diff = b[case][name] - a[case][name]
                sd = spread.get(case, {}).get(name, math.nan)
                row[name] = {"f64": a[case][name], "f32": b[case][name], "diff": diff, "sd": sd}
                if math.isfinite(sd):
                    pooled[name]["diff"].append(diff)
                    pooled[name]["sd"].append(sd)
            rel = b[case]["bed_height"] / a[case]["bed_height"] - 1.0
            row["bed_height"] = {"f64": a[case]["bed_height"], "f32": b[case]["bed_height"], "relative": rel}
            pooled["bed_height"]["diff"].append(rel)
            rows.append(row)

    def rms(values):
        return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan

    summary = {}
    for name in NUMBERS:
        d, s = pooled[name]["diff"], pooled[name]["sd"]
        summary[name] = {"runs": len(d), "rms_diff": rms(d), "mean_diff": sum(d) / len(d) if d else math.nan,
                         "rms_sd": rms(s), "ratio": rms(d) / (math.sqrt(2.0) * rms(s)) if d else math.nan}
    h = pooled["bed_height"]["diff"]
    summary["bed_height"] = {"runs": len(h), "rms_relative": rms(h), "mean_relative": sum(h) / len(h) if h else math.nan}
    return {"rows": rows, "pooled": summary}


def reproduce(out: Path, precision: str, seeds: int, jobs: int) -> float:
    started = time.perf_counter()
    env = {**os.environ, "TAICHI_DEM_CACHE": str(out.parent / f"cache_{precision}")}
    subprocess.run([sys.executable, "-m", "taichi_dem", "reproduce", "--seeds", str(seeds), "--jobs", str(jobs),
                    "--precision", precision, "--out", str(out), "--dashboard", "none"],
                   cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started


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
            args.f64, args.f32 = Path(tmp) / "f64", Path(tmp) / "f32"
            for precision, folder in (("f64", args.f64), ("f32", args.f32)):
                walls[precision] = reproduce(folder, precision, args.seeds, args.jobs)
                print(f"reproduce --precision {precision}: {walls[precision]:.0f} s", flush=True)
        elif not (args.f64 and args.f32):
            p.error("give --run, or both --f64 and --f32")
        result = compare(args.f64, args.f32, args.seeds, spread)
    result.update({"seeds": args.seeds, "wall_s": walls, "spread": str(args.spread.name),
                   "load_average": os.getloadavg()})
    print_table(result)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
