"""Regenerate BENCHMARKS.md: runs the engine benchmark (`taichi-dem bench`) and
benchmarks/taichi_cpu.py, then writes their tables with the machine and load, followed
by the sections kept in docs/ (DOC_SECTIONS: the reading of the engine tables, the
stability map, the bed chart, the LIGGGHTS comparison, the render timings).  With
--from-json nothing is measured: the page and the scaling chart are rewritten from the
saved results.

    python benchmarks/write_benchmarks_md.py            # measure, then write
    python benchmarks/write_benchmarks_md.py --group size_ratio   # rerun one group
    python benchmarks/write_benchmarks_md.py --group taichi_cpu   # rerun benchmarks/taichi_cpu.py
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
TAICHI_CPU = RESULTS.with_name("taichi_cpu.json")  # benchmarks/taichi_cpu.py
CHART = RESULTS.with_name("engine_scaling.png")

INTRO = """# Benchmarks

Regenerate with `python benchmarks/write_benchmarks_md.py` (engine: `taichi-dem bench`;
renders: `python benchmarks/render_bench.py`; LIGGGHTS: `python benchmarks/vs_liggghts.py`;
the bed chart: `python benchmarks/bed_accuracy.py`; the stability map:
`python benchmarks/stability_map.py`; start-up and compilation:
`python benchmarks/startup_bench.py`; the whole study: `python benchmarks/study_bench.py`;
Dask's own share beside a batch: `python benchmarks/dask_overhead.py`). `python benchmarks/write_benchmarks_md.py --from-json
benchmarks/results/engine.json` rewrites this page from the saved results without
measuring. Machines are noisy: every figure below comes with the load average when it
was taken, and comparisons are made inside one script run. This page holds the current
figures and how to read them; the history of the experiments behind them (earlier
engines, earlier runs, changes tried and not kept) is in dated notes,
[docs/notes/](docs/notes/README.md).

## Engine: particle-steps per second and where a step goes

Soaking steps (swelling on) of a prepared bed, CPU arch, f64 unless the precision column says f32. `sr2` is the study's SR 2
mixed bed (2247 spheres); `sr2:N` the same mixture scaled to N spheres (cross-section
scaled, bed height kept), generated and settled as a run does. A step is split by timing
each phase alone from the bed's own state: detection = neighbour-list rebuilds (one
rebuild's time x rebuilds done), forces = pair and wall contacts, integration = kicks,
drift and growth; each as a share of the three timed alone, and their sum over the measured step (near 1: the split is sound; well above 1: phases run alone cost more than inside the fused step, and the split is only indicative).
"""


# Bench groups: (beds, threads, precisions).  scaling: cost per particle-step against
# N on the study's mixture; size_ratio: the study's mixed beds, SR 1.5-4; million: a
# 1M-sphere lattice beside a 100k one (lattices build in seconds; settling 1M random
# spheres would take an hour here); precision: f64 against f32, each bed's two runs
# back to back.
GROUPS = {
    "scaling": (["sr2", "sr2:10000", "sr2:100000"], [1, 2], ["f64"]),
    "size_ratio": ([f"cases/mixed_sr{r}.toml" for r in ("1.5", "2", "2.5", "3", "3.5", "4")], [1], ["f64"]),
    "million": (["lattice:100000", "lattice:1000000"], [2], ["f64"]),
    "precision": (["sr2", "sr2:100000", "lattice:1000000"], [2], ["f64", "f32"]),
}
GROUP_TITLES = {
    "scaling": "Against bed size (the SR 2 mixture scaled to N spheres)",
    "size_ratio": "Against size ratio (the study's mixed beds, as their runs prepare them)",
    "million": "A million spheres (simple cubic lattice of 2 mm spheres, compressing under gravity)",
    "precision": "f64 against f32 (each bed's two runs back to back; accuracy: docs/stability.md, bed chart)",
}


# The docs/ pages appended after the tables, in order.
DOC_SECTIONS = (
    "engine-benchmarks.md",  # how to read the engine tables; what measurement chose each default
    "stability.md",  # the time step's stability map (impacts) and f32 far from the origin
    "bed-accuracy.md",  # speed against accuracy on the SR 2 bed (benchmarks/bed_accuracy.py writes it)
    "liggghts-whole-process.md",  # the user's command against LIGGGHTS's (vs_liggghts.py --whole writes it)
    "startup-benchmarks.md",  # start-up and compilation (startup_bench.py writes it)
    "study-benchmarks.md",  # the whole study command against a baseline (study_bench.py writes it)
    "dask-overhead.md",  # what Dask's own processes take beside a batch's runs (dask_overhead.py writes it)
    "liggghts-comparison.md",  # taichi_dem against LIGGGHTS 3.8
    "render-benchmarks.md",  # renders and frame writing
)


def engine_section(data: dict) -> str:
    from taichi_dem.benchmark import TABLE_HEADER, format_row

    groups = data.get("groups") or {"scaling": data["results"]}  # older files: one table
    load = data.get("load_average", "not recorded")
    out = [f"Machine: {data['machine']}. Load average (1 min) before the runs: {load}.\n"]
    for name, results in groups.items():
        rows = "\n".join(format_row(r) for r in results)
        out.append(f"### {GROUP_TITLES.get(name, name)}\n\n{TABLE_HEADER}\n{rows}\n")
    if CHART.is_file():
        out.append("![cost per particle-step against N and size ratio](benchmarks/results/engine_scaling.png)\n")
    if TAICHI_CPU.is_file():
        from taichi_cpu import report

        cpu = json.loads(TAICHI_CPU.read_text())
        out.append(f"### Taichi's CPU backend (`python benchmarks/taichi_cpu.py`)\n\nMachine: {cpu['machine']}. "
                   f"Load average (1 min) before the runs: {cpu['load_average']}.\n\n{report(cpu['results'])}\n")
    return "\n".join(out)


def scaling_chart(data: dict, path: Path) -> None:
    """ns per particle-step against N (left) and size ratio (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = data["groups"]
    from taichi_dem.render.figure_files import legend_outside, save_figure

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4), layout="constrained")
    series = {}
    for r in groups.get("scaling", []) + groups.get("million", []):
        kind = "lattice" if r["bed"].startswith("lattice") else "SR 2 mixture"
        series.setdefault((kind, r["mode"], r["threads"]), []).append((r["spheres"], r["ns_per_particle_step"]))
    for (kind, mode, threads), pts in sorted(series.items()):
        pts.sort()
        left.semilogx(*zip(*pts), "s--" if kind == "lattice" else "o-", label=f"{kind}, {mode}, {threads} thread(s)")
    left.set_xlabel("spheres N")
    left.set_ylabel("ns per particle-step")
    left.set_ylim(bottom=0)
    left.set_title("Cost against bed size (flat = linear scaling)", fontsize=9)
    legend_outside(left, fontsize=7)
    left.grid(True, which="both", alpha=0.3)
    sr = groups.get("size_ratio", [])
    if sr:
        ratio = [float(r["bed"].split("mixed_sr")[1].removesuffix(".toml")) for r in sr]
        right.plot(ratio, [r["ns_per_particle_step"] for r in sr], "o-")
        for x, r in zip(ratio, sr):
            right.annotate(f"{r['spheres']} spheres", (x, r["ns_per_particle_step"]), fontsize=6,
                           xytext=(3, 3), textcoords="offset points")
        right.set_xlabel("size ratio (coarse / fine diameter)")
        right.set_ylabel("ns per particle-step")
        right.set_ylim(bottom=0)
        right.set_title("Cost against size ratio (the study's mixed beds, 1 thread)", fontsize=9)
        right.grid(True, alpha=0.3)
    save_figure(fig, path)
    print(f"wrote {path} (and its PDF)")


def measure(steps: int, only: list[str] | None = None, saved: dict | None = None) -> dict:
    """Run the bench groups (each configuration in its own process); with ``only``,
    just those, keeping the others from ``saved``."""
    load = os.getloadavg()[0]
    groups, machine = dict((saved or {}).get("groups", {})), (saved or {}).get("machine", "")
    for name, (beds, threads, precisions) in GROUPS.items():
        if only and name not in only:
            continue
        part = RESULTS.with_name(f"engine_{name}.json")
        cmd = [sys.executable, "-m", "taichi_dem.cli", "bench", "--json", str(part)]
        cmd += [f"--bed={b}" for b in beds] + [f"--threads={t}" for t in threads]
        cmd += [f"--precision={p}" for p in precisions]
        if steps:
            cmd += ["--steps", str(steps)]
        subprocess.run(cmd, check=True, cwd=ROOT)
        result = json.loads(part.read_text())
        part.unlink()
        groups[name], machine = result["results"], result["machine"]
    return {"machine": machine, "load_average": round(load, 2), "groups": groups}


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--from-json", type=Path, help="use saved results instead of measuring")
    p.add_argument("--steps", type=int, default=0)
    p.add_argument("--group", action="append", choices=list(GROUPS) + ["taichi_cpu"],
                   help="rerun only this bench group (repeatable), keeping the others' saved results "
                        "(taichi_cpu: benchmarks/taichi_cpu.py)")
    args = p.parse_args()
    if args.from_json:
        data = json.loads(args.from_json.read_text())
    else:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        saved = json.loads(RESULTS.read_text()) if args.group and RESULTS.is_file() else None
        bench_groups = [g for g in args.group or [] if g in GROUPS]
        if not args.group or bench_groups:
            data = measure(args.steps, bench_groups, saved)
            RESULTS.write_text(json.dumps(data, indent=2))
        else:
            data = saved or measure(args.steps)  # no saved tables yet: measure them too
        if not args.group or "taichi_cpu" in args.group:
            subprocess.run([sys.executable, str(ROOT / "benchmarks" / "taichi_cpu.py"), "--json", str(TAICHI_CPU)],
                           check=True, cwd=ROOT)
    if "groups" in data:
        scaling_chart(data, CHART)
    parts = [INTRO, engine_section(data)]
    for name in DOC_SECTIONS:
        extra = ROOT / "docs" / name
        if extra.is_file():  # docs/ pages link relative to docs/; BENCHMARKS.md sits at the top
            parts.append(extra.read_text().replace("](../", "]("))
    (ROOT / "BENCHMARKS.md").write_text("\n".join(parts))
    print(f"wrote {ROOT / 'BENCHMARKS.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
