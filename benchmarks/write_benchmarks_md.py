"""Regenerate BENCHMARKS.md: runs the engine benchmark (`taichi-dem bench`), then
writes its table with the machine and load, followed by the render and LIGGGHTS
sections kept in docs/.

    python benchmarks/write_benchmarks_md.py            # measure, then write
    python benchmarks/write_benchmarks_md.py --from-json benchmarks/results/engine.json
"""
import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "engine.json"

INTRO = """# Benchmarks

Regenerate with `python benchmarks/write_benchmarks_md.py` (engine: `taichi-dem bench`;
renders: `python benchmarks/render_bench.py`; LIGGGHTS: `python benchmarks/vs_liggghts.py`).
Machines are noisy: every figure below comes with the load average when it was taken,
and comparisons are made inside one script run.

## Engine: particle-steps per second and where a step goes

Soaking steps (swelling on) of a prepared bed, CPU arch, f64. `sr2` is the study's SR 2
mixed bed (2247 spheres); `sr2:N` the same mixture scaled to N spheres (cross-section
scaled, bed height kept), generated and settled as a run does. A step is split by timing
each phase alone from the bed's own state: detection = neighbour-list rebuilds (one
rebuild's time x rebuilds done), forces = pair and wall contacts, integration = kicks,
drift and growth; each as a share of the three timed alone, and their sum over the measured step (near 1: the split is sound; well above 1: phases run alone cost more than inside the fused step, and the split is only indicative).
"""


def engine_section(data: dict) -> str:
    from taichi_dem.benchmark import TABLE_HEADER, format_row

    rows = "\n".join(format_row(r) for r in data["results"])
    load = data.get("load_average", "not recorded")
    return (f"Machine: {data['machine']}. Load average (1 min) before the run: {load}.\n\n"
            f"{TABLE_HEADER}\n{rows}\n")


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--from-json", type=Path, help="use saved results instead of measuring")
    p.add_argument("--steps", type=int, default=0)
    args = p.parse_args()
    if args.from_json:
        data = json.loads(args.from_json.read_text())
    else:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        load = os.getloadavg()[0]
        cmd = [sys.executable, "-m", "taichi_dem.cli", "bench", "--json", str(RESULTS)]
        if args.steps:
            cmd += ["--steps", str(args.steps)]
        subprocess.run(cmd, check=True)
        data = json.loads(RESULTS.read_text())
        data["load_average"] = round(load, 2)
        RESULTS.write_text(json.dumps(data, indent=2))
    parts = [INTRO, engine_section(data)]
    notes = ROOT / "docs" / "engine-benchmark-notes.md"
    for extra in (notes, ROOT / "docs" / "stability.md", ROOT / "docs" / "liggghts-comparison.md",
                  ROOT / "docs" / "render-benchmarks.md"):
        if extra.is_file():  # docs/ pages link relative to docs/; BENCHMARKS.md sits at the top
            parts.append(extra.read_text().replace("](../", "]("))
    (ROOT / "BENCHMARKS.md").write_text("\n".join(parts))
    print(f"wrote {ROOT / 'BENCHMARKS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
