"""Speed against accuracy on the study's SR 2 mixed bed (issue 6, item 5).

Every setting soaks the same settled bed (seed 1, prepared once at the default step
and loaded as an explicit bed, so the preparation is not part of what differs) for
the study's 20 s; its S, M1, M2 and bed height at t = 20 s and its mean vbar_p over the
soak are compared with a reference run at 5 % of the Rayleigh time.  The noise floor is the
spread between replicate beds (seeds 1-5, each its own preparation, default
settings): a deviation below it is not a measurable error.  x is the soak's wall
time, one process per run (single-threaded, fused engine), two at a time.

    python benchmarks/bed_accuracy.py                    # run what is missing, then chart
    python benchmarks/bed_accuracy.py --from-json        # chart the saved results
    python benchmarks/bed_accuracy.py --soak 2 --quick   # a short trial
    python benchmarks/bed_accuracy.py --earlier          # print the two earlier sweeps' findings

Writes benchmarks/results/bed_accuracy.json, bed_accuracy.png and a table in
docs/bed-accuracy.md (included in BENCHMARKS.md).  The two earlier sweeps
(bed_accuracy_sweep1.json, _sweep2.json) are recorded with their tables and findings
in docs/notes/2026-12-13-bed-accuracy-sweeps.md.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "mixed_sr2.toml"
RESULTS = ROOT / "benchmarks" / "results"
WORK = ROOT / "runs" / "bed_accuracy"  # run folders and the saved beds
INDICES = ("S", "M1", "M2", "vbar_p", "bed_height")
# A deviation counts as an error when it exceeds this many replicate floors: the
# difference of two runs that each scatter by the floor has a spread of sqrt(2) floors,
# and 2 sqrt(2) floors is its two-sided 95 % bound.
SIGNIFICANT = 2 * math.sqrt(2)
DEFAULT_LABEL = "dt 0.2 T_R (fixed)"  # the fixed step the floors and the reference are run at
# The case's default step: it follows the swelling bed (time.follow_rayleigh, limited by
# the bed's stiffness; docs/physics.md).
FOLLOW_DEFAULT_LABEL = "dt follows T_R (0.2), stiffness limit (default)"
FIXED = ["time.follow_rayleigh=false"]
# Labels of earlier sweeps, from before the step followed the bed by default.
LEGACY_LABELS = {"dt 0.2 T_R (default)": DEFAULT_LABEL, "dt follows T_R (0.2)": "dt follows T_R (0.2), no limit",
                 "dt 0.2002 T_R (perturbed default)": "dt 0.2002 T_R (perturbed, fixed)"}
REFERENCE_LABEL = "dt 0.05 T_R (reference)"
# The default with dt 0.1 % longer: how far two runs of practically the same setting on
# the same bed drift apart in 20 s (granular flow is chaotic), the same-bed floor.
PERTURBED_LABEL = "dt 0.2002 T_R (perturbed, fixed)"

def rayleigh_time() -> float:
    """T_R of the bed's smallest dry sphere (the unit of the swept steps)."""
    from taichi_dem.config import load_case

    return load_case(CASE).rayleigh_time(0.0)


# (label, case overrides): one point each on the chart.  The sweep spans 1 % to 150 % of
# T_R (issue 6, item 4); steps above T_R need time.allow_above_rayleigh.
SETTINGS = [
    ("dt 0.01 T_R", FIXED + ["time.rayleigh_fraction=0.01"]),
    (REFERENCE_LABEL, FIXED + ["time.rayleigh_fraction=0.05"]),
    ("dt 0.1 T_R", FIXED + ["time.rayleigh_fraction=0.1"]),
    (DEFAULT_LABEL, FIXED),
    ("dt 0.3 T_R", FIXED + ["time.rayleigh_fraction=0.3"]),
    ("dt 0.4 T_R", FIXED + ["time.rayleigh_fraction=0.4"]),
    ("dt 0.5 T_R", FIXED + ["time.rayleigh_fraction=0.5"]),
    ("dt 0.7 T_R", FIXED + ["time.rayleigh_fraction=0.7"]),
    ("dt 1.0 T_R", FIXED + ["time.rayleigh_fraction=1.0"]),
    ("dt 1.5 T_R", FIXED + [f"time.step={1.5 * rayleigh_time():.6g}", "time.allow_above_rayleigh=true"]),
    ("dt follows T_R (0.2), no limit", ["time.follow_rayleigh=true", "time.follow_limit=1000"]),
    ("dt follows T_R (0.2), limit 1.4", ["time.follow_rayleigh=true", "time.follow_limit=1.4"]),
    ("dt follows T_R (0.2), limit 1.8", ["time.follow_rayleigh=true", "time.follow_limit=1.8"]),
    (FOLLOW_DEFAULT_LABEL, ["time.follow_rayleigh=true", "time.follow_limit=stiffness"]),
    ("increment spring (0.2)", FIXED + ["contact.tangential=increment"]),
    ("f32 (0.2)", FIXED + ["execution.precision=f32"]),
    ("f32 dt 0.4 T_R", FIXED + ["execution.precision=f32", "time.rayleigh_fraction=0.4"]),
    ("f32 dt 0.5 T_R", FIXED + ["execution.precision=f32", "time.rayleigh_fraction=0.5"]),
    (PERTURBED_LABEL, FIXED + ["time.rayleigh_fraction=0.2002"]),
]
FLOOR_SEEDS = (1, 2, 3, 4, 5)
QUIET = ["output.vtk=false", "output.renders=false", "output.plots=false"]


def read_results(path: Path) -> dict:
    """A saved sweep, its runs under today's labels (LEGACY_LABELS)."""
    data = json.loads(path.read_text())
    runs = {}
    for label, run in data.get("runs", {}).items():
        for old, new in LEGACY_LABELS.items():
            if label == old or label.startswith(old + " seed "):
                label = new + label[len(old):]
        runs[label] = run
    if "runs" in data:
        data["runs"] = runs
    return data


def slug(label: str) -> str:
    return "".join(c if c.isalnum() or c == "." else "_" for c in label).strip("_")


# ---------------------------------------------------------------- one process each
def prepare_bed(seed: int, path: Path) -> None:
    """Generate and settle the bed of ``seed`` at default settings; save it as CSV."""
    from taichi_dem.config import load_case
    from taichi_dem.simulation import Simulation

    case = load_case(CASE, overrides=[f"seed={seed}"] + QUIET)
    sim = Simulation(case, threads=1)
    sim.prepare()
    path.parent.mkdir(parents=True, exist_ok=True)
    sim.save_bed(path)
    sim.close()


def soak(bed: Path, overrides: list[str], out: Path) -> dict:
    """Soak a saved bed with ``overrides``; the indices, wall time and steps."""
    from taichi_dem.config import load_case
    from taichi_dem.errors import UserError
    from taichi_dem.simulation import Simulation

    case = load_case(CASE, overrides=["preparation.method=explicit", f"preparation.file={bed.resolve()}"] + QUIET
                     + overrides)
    sim = Simulation(case, threads=1)
    if sim.engine.mode == "fused":  # compile the step kernel outside the timed soak (0 steps)
        sim.engine.stepper.fused(0, 0.0, sim.dt, 1)
    failure = ""
    try:
        sim.run(out, progress=False)
    except UserError as exc:  # the stability guard (or an overflow) stopped the run
        failure = str(exc)
    meta = json.loads((out / "run.json").read_text())
    rows = list(csv.DictReader(open(out / "indices.csv")))
    result = {"failed": bool(failure), "message": failure[:300], "wall_s": meta.get("wall_time"),
              "steps": sim.step_count, "spheres": case.particle_count(), "t_end": float(rows[-1]["t"])}
    if not failure:
        result.update({k: float(rows[-1][k]) for k in ("S", "M1", "M2", "bed_height")})
        vbar = np.array([float(r["vbar_p"]) for r in rows[1:]])
        result["vbar_p"] = float(np.nanmean(vbar))
    sim.close()
    return result


# ---------------------------------------------------------------- the sweep
def jobs_to_run() -> list[tuple[str, int, list[str]]]:
    """(label, seed, overrides): every setting on bed 1, then the default on the other beds,
    most expensive first so two at a time finish together."""
    jobs = [(label, 1, overrides) for label, overrides in SETTINGS]
    jobs += [(f"{DEFAULT_LABEL} seed {seed}", seed, FIXED) for seed in FLOOR_SEEDS if seed != 1]
    return jobs


def run_pool(commands: list[list[str]], jobs: int) -> None:
    """Run the commands, at most ``jobs`` at a time."""
    running = []
    for cmd in commands:
        while len(running) >= jobs:
            running = [p for p in running if p.poll() is None]
            time.sleep(0.2)
        running.append(subprocess.Popen(cmd, cwd=ROOT))
    for p in running:
        p.wait()


def run_all(args, saved: dict) -> dict:
    beds = {seed: WORK / f"bed_seed{seed}.csv" for seed in FLOOR_SEEDS}
    extra = [f"time.soak={args.soak}"] if args.soak else []
    run_pool([[sys.executable, __file__, "--prepare", str(seed), str(path)]
              for seed, path in beds.items() if not path.is_file()], args.jobs)
    pending, commands = [], []
    for label, seed, overrides in jobs_to_run():
        if label in saved.get("runs", {}) and not args.rerun:
            continue
        out = WORK / slug(label)
        pending.append((label, out))
        commands.append([sys.executable, __file__, "--soak-one", str(beds[seed]), str(out),
                         json.dumps(overrides + extra)])
    run_pool(commands, args.jobs)
    runs = dict(saved.get("runs", {}))
    for label, out in pending:
        result_file = out / "bed_accuracy.json"
        if result_file.is_file():
            runs[label] = json.loads(result_file.read_text())
        else:
            print(f"bed_accuracy: {label} left no result (see {out}/run.log)", file=sys.stderr)
    from taichi_dem.commands.bench import machine

    return {"machine": machine(), "load_average": round(os.getloadavg()[0], 2), "soak": args.soak or 20.0,
            "runs": runs}


# ---------------------------------------------------------------- analysis
def deviations(data: dict) -> tuple[dict, dict, dict]:
    """Per run, |index - reference| for each index; the replicate-bed floor per index
    (sample standard deviation over the beds of FLOOR_SEEDS at default settings); and
    the same-bed floor (|perturbed default - default|)."""
    runs = data["runs"]
    ref = runs[REFERENCE_LABEL]
    dev = {}
    for label, r in runs.items():
        if r["failed"] or ref["failed"]:
            dev[label] = None
        else:
            dev[label] = {k: abs(r[k] - ref[k]) for k in INDICES if k in r and k in ref}
    replicas = [runs[DEFAULT_LABEL]] + [runs[f"{DEFAULT_LABEL} seed {s}"] for s in FLOOR_SEEDS
                                        if f"{DEFAULT_LABEL} seed {s}" in runs]
    values = {k: [r[k] for r in replicas if not r["failed"] and k in r] for k in INDICES}
    floor = {k: float(np.std(v, ddof=1)) if len(v) > 1 else math.nan for k, v in values.items()}
    same_bed = {k: math.nan for k in INDICES}
    if PERTURBED_LABEL in runs and not runs[PERTURBED_LABEL]["failed"]:
        same_bed = {k: abs(runs[PERTURBED_LABEL][k] - runs[DEFAULT_LABEL][k]) if k in runs[DEFAULT_LABEL]
                    else math.nan for k in INDICES}
    return dev, floor, same_bed


def cost(data: dict, label: str) -> float:
    """Wall time charted for a setting: its run's, except the default's, which is the
    median over its runs on the replicate beds (same setting, same step count): the
    machine's speed drifts over minutes (docs/liggghts-comparison.md), and one sample
    of the default decided its place on the fronts."""
    runs = data["runs"]
    if label != DEFAULT_LABEL:
        return runs[label]["wall_s"]
    same = [runs[DEFAULT_LABEL]] + [runs[f"{DEFAULT_LABEL} seed {s}"] for s in FLOOR_SEEDS
                                    if f"{DEFAULT_LABEL} seed {s}" in runs]
    return float(np.median([r["wall_s"] for r in same if not r["failed"]]))


def sweep_labels(data: dict) -> list[str]:
    """The settings charted (the perturbed default is a floor, not a setting)."""
    return [label for label, _ in SETTINGS if label in data["runs"] and label != PERTURBED_LABEL]


def pareto(points: list[tuple[float, float, str]]) -> list[tuple[float, float, str]]:
    """Points no other point beats on both cost and error, cheapest first."""
    front, best = [], math.inf
    for c, e, label in sorted(points):
        if e < best:
            front.append((c, e, label))
            best = e
    return front


def chart(data: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dev, floor, same_bed = deviations(data)
    runs = data["runs"]
    labels = [label for label in sweep_labels(data) if label != REFERENCE_LABEL]
    from taichi_dem.render.figure_files import save_figure

    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5), layout="constrained")
    axes.flat[-1].axis("off")
    markers = {"increment spring (0.2)": "D", "dt follows T_R (0.2)": "^", "f32 (0.2)": "v", "f32 dt 0.4 T_R": "v"}
    for ax, k in zip(axes.flat, INDICES):
        points = []
        failed = [label for label in labels if runs[label]["failed"]]
        if failed:
            ax.text(0.98, 0.98, "stopped by the guard:\n" + "\n".join(failed), transform=ax.transAxes,
                    ha="right", va="top", fontsize=6, color="#D55E00")
        for label in labels:
            r = runs[label]
            if r["failed"]:
                continue
            e = max(dev[label][k], 1e-7)
            c = cost(data, label)
            points.append((c, e, label))
            ax.loglog(c, e, markers.get(label, "o"), color="#0072B2", alpha=0.8)
            ax.annotate(label.replace(" (default)", ""), (c, e), fontsize=6, xytext=(3, 3),
                        textcoords="offset points")
        front = pareto(points)
        if front:
            ax.loglog([p[0] for p in front], [p[1] for p in front], "-", color="#009E73", label="Pareto front")
        if DEFAULT_LABEL in dict((p[2], p) for p in points):
            d = next(p for p in points if p[2] == DEFAULT_LABEL)
            ax.loglog(d[0], d[1], "s", mfc="none", mec="black", ms=13, label="default (0.2 T_R)")
        if not math.isnan(floor[k]):
            ax.axhline(floor[k], color="grey", ls="--", label=f"replicate beds: 1 std ({len(FLOOR_SEEDS)} seeds)")
            ax.axhline(SIGNIFICANT * floor[k], color="#D55E00", ls="-.", lw=0.8,
                       label=f"significant: {SIGNIFICANT:.2f} std")
        if not math.isnan(same_bed[k]):
            ax.axhline(max(same_bed[k], 1e-7), color="#CC79A7", ls=":", label="same bed, dt + 0.1 % (chaos)")
        ax.set_title(f"{k}: |value - reference at 0.05 T_R|", fontsize=9)
        ax.set_xlabel("wall time of 20 s soak (s), 1 thread")
        ax.set_ylabel(f"|{k} - {k}_ref|")
        ax.grid(True, which="both", alpha=0.3)
    # one legend, in the empty sixth panel: it covers no point
    axes.flat[-1].legend(*axes.flat[0].get_legend_handles_labels(), loc="center", fontsize=8)
    fig.suptitle("Speed against accuracy, SR 2 mixed bed (2247 spheres), same settled bed for every setting",
                 fontsize=10)
    save_figure(fig, path)
    print(f"wrote {path} (and its PDF)")


def table(data: dict) -> str:
    dev, floor, same_bed = deviations(data)
    runs = data["runs"]
    head = ("| setting | steps | wall (s) | particle-steps/s | " + " | ".join(f"{k}" for k in INDICES)
            + " | " + " | ".join(f"dev {k} / floor" for k in INDICES) + f" | Pareto (of {len(INDICES)}) |")
    out = [head, "|" + "---|" * (5 + 2 * len(INDICES))]
    fronts = {}
    for k in INDICES:
        pts = [(cost(data, l), dev[l][k], l) for l in sweep_labels(data) if dev.get(l) is not None
               and l != REFERENCE_LABEL]
        fronts[k] = {p[2] for p in pareto(pts)}
    names = sweep_labels(data) + [l for l in runs if l not in sweep_labels(data)]
    for label in names:
        r = runs[label]
        rate = r["steps"] * r["spheres"] / r["wall_s"] if r.get("wall_s") else math.nan
        if r["failed"]:
            out.append(f"| {label} | {r['steps']} | - | - | failed {r['message'][:110]}... |"
                       + " |" * (2 * len(INDICES)))
            continue
        vals = " | ".join(f"{r[k]:.4f}" for k in INDICES)
        ratios = " | ".join("ref" if label == REFERENCE_LABEL else
                            (f"{dev[label][k] / floor[k]:.2f}" if dev.get(label) and floor[k] > 0 else "-")
                            for k in INDICES)
        charted = label in sweep_labels(data) and label != REFERENCE_LABEL
        on = sum(label in fronts[k] for k in INDICES) if charted else "-"
        out.append(f"| {label} | {r['steps']} | {r['wall_s']:.1f} | {rate:.3g} | {vals} | {ratios} | {on} |")
    floor_row = " | ".join(f"{floor[k]:.4f}" for k in INDICES)
    out.append(f"| floor: replicate beds (std of seeds {', '.join(map(str, FLOOR_SEEDS))}) | | | | {floor_row} |"
               + " |" * len(INDICES) + " |")
    same_row = " | ".join(f"{same_bed[k]:.4f}" for k in INDICES)
    out.append(f"| floor: same bed, dt + 0.1 % (abs. difference) | | | | {same_row} |" + " |" * len(INDICES) + " |")
    return "\n".join(out)


READING = """Reading. The floors come from few runs (five beds; one same-bed pair) and
every deviation is one run against one reference run, both scattered by chaos, so a
setting counts as inaccurate only when it deviates by more than 2 sqrt(2) floors (a
two-sided 95 % bound: with 5 indices x 9 settings, one or two chance exceedances per
sweep are expected). Three sweeps with three engines (the earlier two kept in
benchmarks/results/bed_accuracy_sweep1.json and _sweep2.json, their tables and findings
in docs/notes/2026-12-13-bed-accuracy-sweeps.md; the engines differ only in
the order of floating-point sums, and a rerun of the second engine reproduced its f64
indices bit for bit: the engine is deterministic, and only chaos separates the sweeps)
agree on what repeats (this sweep adds 0.01 T_R, which stays within 1.3 floors of the
0.05 T_R reference on every index, so the reference is converged to within the noise,
and 1.0 and 1.5 T_R, which blow up like 0.5 and 0.7): 0.4 T_R raises M1 beyond the bound in all three (7.5, 5.0 and
3.5 floors), 0.3 T_R in two of three (8.2, 3.3; 2.7 in this one), 0.5 T_R and above blow
up in all three, and the default 0.2 T_R and the increment spring stay inside the bound
in all three. 0.1 T_R crossed it once, marginally (M1 3.0 in the first sweep; 2.3 and
2.2 since): read as chance. A step that follows the Rayleigh time alone
(`time.follow_limit = 1000`) is the cheapest stable setting but makes the bed 3 % taller
at 20 s (7.6, 6.7 and 6.1 floors of the bed height in the three sweeps that record it):
the bed's stiffest sphere softens only 1.4x while T_R grows 2.4x
(`python benchmarks/bed_stiffness.py`; docs/physics.md, time step), so late in the soak
that step is too long. Held to the bed's softening (`time.follow_limit = "stiffness"`)
it stays inside the bound on every index (largest deviation 1.1 floors) with 20 % fewer
steps than the fixed step; it is the case's default. Fixed caps of 1.4 and 1.8 times
the dry step also stay inside (1.0 and 1.3 floors) with 27 % and 39 % fewer steps: on
this bed, but a cap does not follow a bed that compresses differently. The increment spring changes nothing
measurable in this bed, so LIGGGHTS' history form stays the default, which keeps the
cross-check with LIGGGHTS exact.

f32 (`execution.precision = "f32"`) at 0.2 T_R stays inside the bound in both sweeps
that ran it (largest deviation M2, 1.3 and 2.3 floors) and is cheaper than the default:
12 % in the second sweep, 6 % in this one, after the column-major lists took away much
of the memory traffic f32 saves (`taichi-dem bench --precision f64 --precision f32`, the
table "f64 against f32": 13 % at this bed's size, 33 % at 100k spheres, 28 % at a
million). It fails at the same
step as f64 (0.5 T_R, at the same step 492). At 0.4 T_R it landed inside the bound in
both sweeps where f64 did not: two chaotic samples, and 0.4 T_R keeps only a 1.25x
margin to the blow-up in either precision, so it is no candidate for a default. So on
this bed the chart cannot tell f32 from f64 and f32 is a few per cent cheaper: on the
per-index fronts it and other settings inside the noise displace the default, which
sits on 0-2 of them per sweep (fronts below the significance bound are ordered by
chaos; the default's cost is the median of its five replicate runs). f64 stays the
default nonetheless: f32's accuracy depends on the domain (an impact 30 m from the
origin rebounds 3-11 % off f64; docs/stability.md), so it is refused where positions
resolve worse than 2.5e-4 of the smallest radius; and the exact cross-check with
LIGGGHTS (double precision) is an f64 run. For large beds, where f32 gains 28-33 %, set
it per case. The study's runs are f32 (`taichi-dem reproduce --precision`, default f32):
over all 20 of its runs, f32 moved the final indices and bed heights about as much as a
change of seed does (0.60-1.19 of what two seeds differ by), and the soaking loops took
15 % less time on a Zen 4 core (docs/study.md, "Precision").
The 0.2 T_R dry step is the cheapest fixed f64 step the bed cannot tell
from the reference in all three sweeps, keeps a 2.5x margin to the step at which this
bed blows up, and is the step of the study's LIGGGHTS runs, so with
`time.follow_rayleigh = false` the two compare step for step."""


def findings(data: dict) -> str:
    """What the figures say, computed from them."""
    dev, floor, same_bed = deviations(data)
    runs = data["runs"]
    labels = [l for l in sweep_labels(data) if l != REFERENCE_LABEL]
    failed = [l for l in labels if runs[l]["failed"]]
    stable = [l for l in labels if not runs[l]["failed"]]
    ratio = {l: {k: dev[l][k] / floor[k] for k in dev[l] if floor[k] > 0} for l in stable}
    errors = {l: [f"{k} {r:.1f}" for k, r in ratio[l].items() if r > SIGNIFICANT] for l in stable}
    clean = sorted((l for l in stable if not errors[l]), key=lambda l: cost(data, l))
    chaos = ", ".join(f"{k} {same_bed[k] / floor[k]:.2f}" for k in INDICES if floor[k] > 0
                      and not math.isnan(same_bed[k]))
    measured = [k for k in INDICES if all(k in dev[l] for l in stable)]
    fronts = {k: {p[2] for p in pareto([(cost(data, l), dev[l][k], l) for l in stable])} for k in measured}
    on_front = [k for k in measured if DEFAULT_LABEL in fronts[k]]
    lines = [
        f"- Stopped by the stability guard: {', '.join(failed) or 'none'}"
        + (f" ({'; '.join(runs[l]['message'].split(':')[0] for l in failed)})." if failed else "."),
        "- Significant deviations (above {:.2f} replicate floors; in floors): ".format(SIGNIFICANT)
        + ("; ".join(f"{l}: {', '.join(errors[l])}" for l in stable if errors[l]) or "none") + ".",
        "- No significant deviation on any index, cheapest first: "
        + (", ".join(f"{l} ({cost(data, l):.1f} s)" for l in clean) or "none") + ".",
        f"- The same bed soaked at a 0.1 % longer fixed step differs from the fixed step by (in replicate "
        f"floors) {chaos}: one sample of how far chaos alone moves a run (granular flow amplifies "
        "round-off), for scale.",
        f"- The fixed 0.2 T_R step ({cost(data, DEFAULT_LABEL):.1f} s, median of its runs on the replicate beds) is on the "
        f"Pareto front for {len(on_front)} of "
        f"{len(measured)} indices ({', '.join(on_front) or 'none'}).",
    ]
    return "\n".join(lines)


EARLIER = [RESULTS / "bed_accuracy_sweep1.json", RESULTS / "bed_accuracy_sweep2.json",
           RESULTS / "bed_accuracy_sweep3.json"]
EARLIER_NOTE = ("Three earlier sweeps (2026-12-13 and 2026-12-14, engines that differ from this one in the order "
                "of floating-point sums only) are kept in benchmarks/results/bed_accuracy_sweep1.json, _sweep2.json "
                "and _sweep3.json; their tables and findings: "
                "[docs/notes/2026-12-13-bed-accuracy-sweeps.md](../docs/notes/2026-12-13-bed-accuracy-sweeps.md) and "
                "[docs/notes/2026-12-15-step-follows-bed-stiffness.md](../docs/notes/2026-12-15-step-follows-bed-stiffness.md).")


def earlier_sweep() -> str:
    """The same findings for each earlier sweep kept in EARLIER (``--earlier``)."""
    out = ""
    for path in EARLIER:
        if path.is_file():
            data = read_results(path)
            out += f"The {data.get('note', path.name)}, same criteria:\n\n{findings(data)}\n\n"
    return out


def write_doc(data: dict, path: Path) -> None:
    path.write_text(
        "## Speed against accuracy: the SR 2 bed\n\n"
        "Regenerate with `python benchmarks/bed_accuracy.py` (runs what is missing; `--from-json` redraws). "
        "Every setting soaks the same settled bed (seed 1) for 20 s; deviation = |index - index of the "
        "0.05 T_R reference| at t = 20 s (vbar_p: its mean over the soak). The floor is the standard "
        "deviation of each index over five replicate beds (seeds 1-5, the fixed 0.2 T_R step): a deviation / floor "
        "below 1 is inside the bed-to-bed noise. Wall time: soak only, one thread, two runs at a time "
        f"on {data['machine']} (load {data['load_average']} at the end"
        + (f"; {data['load_note']}" if data.get("load_note") else "") + ").\n\n"
        f"![speed against accuracy, SR 2 bed](../benchmarks/results/bed_accuracy.png)\n\n{table(data)}\n\n"
        f"Findings (computed from the table):\n\n{findings(data)}\n\n{EARLIER_NOTE}\n\n{READING}\n")
    print(f"wrote {path}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--from-json", action="store_true", help="chart the saved results, run nothing")
    p.add_argument("--earlier", action="store_true", help="print the earlier sweeps' findings, run nothing")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--soak", type=float, default=0.0, help="soak time (s); default the case's 20 s")
    p.add_argument("--rerun", action="store_true", help="rerun settings already in the JSON")
    p.add_argument("--json", type=Path, default=RESULTS / "bed_accuracy.json")
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "bed-accuracy.md")
    p.add_argument("--prepare", nargs=2, help=argparse.SUPPRESS)
    p.add_argument("--soak-one", nargs=3, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.prepare:
        prepare_bed(int(args.prepare[0]), Path(args.prepare[1]))
        return 0
    if args.soak_one:
        bed, out, overrides = args.soak_one
        result = soak(Path(bed), json.loads(overrides), Path(out))
        (Path(out) / "bed_accuracy.json").write_text(json.dumps(result))
        return 0
    if args.earlier:
        print(earlier_sweep(), end="")
        return 0
    saved = read_results(args.json) if args.json.is_file() else {}
    data = saved if args.from_json else run_all(args, saved)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(data, indent=2))
    chart(data, args.json.with_suffix(".png"))
    write_doc(data, args.doc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
