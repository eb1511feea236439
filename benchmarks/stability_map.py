"""Stability map of the time step: a sphere (r = 2 mm, the study's SAP) hits a wall head
on at speed v, for dt from 1 % to 300 % of its Rayleigh time T_R, in f64 and in f32
(each precision in its own process).  Prints, per dt, the rebound speed's error against
the input restitution (e = 0.5), the peak overlap against the finest step's (damping
puts it below the elastic Hertz value; by how much: docs/stability.md), and whether the
impact gained energy; writes a chart.

    python benchmarks/stability_map.py [--speeds 0.1 1.0] [--precision f64 --precision f32]
    python benchmarks/stability_map.py --from-json     # redraw from the saved results
"""
import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from taichi_dem.render.figure_files import legend_outside, save_figure

ROOT = Path(__file__).resolve().parents[1]
SAP = {"youngs_modulus": 5e4, "poisson_ratio": 0.5, "density": 1600.0, "friction": 0.096, "restitution": 0.5}
WALL = {"youngs_modulus": 2.5e7, "poisson_ratio": 0.25, "friction": 0.096, "restitution": 0.5}
FRACTIONS = [0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0]
R = 2e-3
SPEED_COLOURS = ("#0072B2", "#E69F00", "#009E73")  # one colour per impact speed, on both charts


def impact(fraction: float, speed: float, precision: str = "f64") -> dict:
    import taichi_dem
    from taichi_dem.config import Material
    from taichi_dem.physics import rayleigh_time
    from taichi_dem.contact.model import effective_youngs

    tr = rayleigh_time(R, Material(**SAP))
    dt = fraction * tr
    y = effective_youngs(Material(**SAP), Material(**WALL))
    m = SAP["density"] * 4 / 3 * math.pi * R ** 3
    peak = (15 * m * speed ** 2 / (16 * y * math.sqrt(R))) ** 0.4
    duration = 2.9432 * peak / speed
    steps = int(3 * duration / dt) + 2
    case = {
        "box": {"lower": [-0.05] * 3, "upper": [0.05] * 3, "walls": ["z-"]},
        "gravity": [0, 0, 0], "materials": {"m": SAP, "wall": WALL},
        "species": [{"name": "a", "material": "m", "radius": R}],
        "preparation": {"method": "explicit",
                        "particles": [{"species": "a", "x": [0, 0, -0.05 + 1.0001 * R], "v": [0, 0, -speed]}]},
        "time": {"step": dt, "allow_above_rayleigh": True},
        "execution": {"precision": precision},
    }
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    lowest = 1.0
    for _ in range(steps):
        sim.step(1)
        lowest = min(lowest, float(sim.particles()["x"][0, 2]))
    v = float(sim.particles()["v"][0, 2])
    sim.close()
    return {"precision": precision, "speed": speed, "dt_over_rayleigh": fraction, "dt_over_contact_time": dt / duration,
            "rebound_error": v / (0.5 * speed) - 1.0, "peak_overlap": R - (lowest + 0.05),
            "energy_gain": v > speed, "finite": bool(np.isfinite(v))}


def precision_of(row: dict) -> str:
    return row.get("precision", "f64")  # rows saved before the precision sweep are f64


def boundaries(rows: list[dict]) -> list[str]:
    """Per precision and speed: the largest stable dt and the smallest that gains energy."""
    out = []
    for precision in sorted({precision_of(r) for r in rows}):
        for speed in sorted({r["speed"] for r in rows}):
            sel = sorted((r for r in rows if r["speed"] == speed and precision_of(r) == precision),
                         key=lambda r: r["dt_over_rayleigh"])
            gained = [r["dt_over_rayleigh"] for r in sel if r["energy_gain"] or not r["finite"]]
            stable = [r["dt_over_rayleigh"] for r in sel if not gained or r["dt_over_rayleigh"] < gained[0]]
            if stable and gained:
                out.append(f"{precision}, {speed:g} m/s: stable to {stable[-1]:g} T_R, gains energy from {gained[0]:g} T_R")
    return out


def table(rows: list[dict]) -> str:
    out = ["| precision | v (m/s) | dt / T_R | dt / contact time | rebound error | peak overlap vs finest dt "
           "| energy gained |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        finest = min((q for q in rows if q["speed"] == r["speed"] and precision_of(q) == precision_of(r)),
                     key=lambda q: q["dt_over_rayleigh"])
        out.append(f"| {precision_of(r)} | {r['speed']:g} | {r['dt_over_rayleigh']:g} | {r['dt_over_contact_time']:.3f} | "
                   f"{100 * r['rebound_error']:+.2f} % | {100 * (r['peak_overlap'] / finest['peak_overlap'] - 1):+.2f} % | "
                   f"{'yes' if r['energy_gain'] else 'no'} |")
    return "\n".join(out)


def pareto_chart(rows: list[dict], path: Path) -> None:
    """Cost (steps per simulated second, 1/dt: wall time is proportional to it at a
    given bed) against the rebound error, one point per time step, the Pareto front
    (no cheaper setting is as accurate) joined, the default (0.2 T_R) ringed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from taichi_dem.config import Material
    from taichi_dem.physics import rayleigh_time

    tr = rayleigh_time(R, Material(**SAP))
    fig, ax = plt.subplots(figsize=(7.5, 4), layout="constrained")
    rows = [r for r in rows if precision_of(r) == "f64"]  # f32 changes the cost of a step, not their number
    for speed, colour in zip(sorted({r["speed"] for r in rows}), SPEED_COLOURS):
        sel = sorted((r for r in rows if r["speed"] == speed and not r["energy_gain"]),
                     key=lambda r: r["dt_over_rayleigh"], reverse=True)  # cheapest first
        cost = [1.0 / (r["dt_over_rayleigh"] * tr) for r in sel]
        error = [max(abs(r["rebound_error"]), 1e-5) for r in sel]
        ax.loglog(cost, error, "o", color=colour, alpha=0.5, label=f"{speed:g} m/s, each dt (stable ones)")
        front, best = [], float("inf")
        for c, e in zip(cost, error):
            if e < best:
                front.append((c, e))
                best = e
        ax.loglog(*zip(*front), "-", color=colour, label=f"{speed:g} m/s, Pareto front")
        default = [(c, e) for c, e, r in zip(cost, error, sel) if abs(r["dt_over_rayleigh"] - 0.2) < 1e-9]
        if default:
            ax.loglog(*default[0], "s", mfc="none", mec="black", ms=12)
    ax.plot([], [], "s", mfc="none", mec="black", ms=10, label="default dt = 0.2 T_R")
    ax.set_xlabel("cost: steps per simulated second (1/dt)")
    ax.set_ylabel("|rebound speed / (e v) - 1| (-)")
    ax.set_title("Speed against accuracy: wall impact of a 2 mm SAP sphere")
    ax.grid(True, which="both", alpha=0.3)
    legend_outside(ax, fontsize=7)
    save_figure(fig, path)
    print(f"wrote {path} (and its PDF)")


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--speeds", type=float, nargs="+", default=[0.1, 1.0])
    p.add_argument("--png", type=Path, default=ROOT / "benchmarks" / "results" / "stability_map.png")
    p.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "stability_map.json")
    p.add_argument("--precision", action="append", choices=["f64", "f32"],
                   help="precision to sweep (repeatable; default f64 and f32, each in its own process)")
    p.add_argument("--from-json", action="store_true", help="redraw from the saved JSON instead of measuring")
    p.add_argument("--single", help=argparse.SUPPRESS)  # one precision in this process: print its rows
    args = p.parse_args()
    from taichi_dem.runtime import ensure_taichi

    if args.single:
        ensure_taichi("cpu", precision=args.single)
        print(json.dumps([impact(fraction, speed, args.single) for speed in args.speeds for fraction in FRACTIONS]))
        return 0
    if args.from_json:
        rows = json.loads(args.json.read_text())
    else:
        rows = []
        for precision in args.precision or ["f64", "f32"]:  # Taichi fixes the precision per process
            cmd = [sys.executable, __file__, "--single", precision, "--speeds", *map(str, args.speeds)]
            done = subprocess.run(cmd, capture_output=True, text=True, check=True)
            rows += json.loads(done.stdout.strip().splitlines()[-1])
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    print(table(rows))
    print("\n".join(boundaries(rows)))
    pareto_chart(rows, args.png.with_name("speed_accuracy_impact.png"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4), layout="constrained")
    styles = {"f64": ("o-", 1.0), "f32": ("x--", 0.8)}
    for precision in sorted({precision_of(r) for r in rows}):
        marker, alpha = styles[precision]
        for speed, colour in zip(sorted({r["speed"] for r in rows}), SPEED_COLOURS):
            sel = sorted((r for r in rows if r["speed"] == speed and precision_of(r) == precision),
                         key=lambda r: r["dt_over_rayleigh"])
            ax.loglog([r["dt_over_rayleigh"] for r in sel], [max(abs(r["rebound_error"]), 1e-5) for r in sel],
                      marker, color=colour, alpha=alpha, label=f"wall impact at {speed:g} m/s, {precision}")
    ax.axvline(0.2, color="grey", ls="--", label="default dt = 0.2 T_R")
    ax.set_xlabel("time step / Rayleigh time of the sphere (-)")
    ax.set_ylabel("|rebound speed / (e v) - 1| (-)")
    ax.set_title("Time-step accuracy and stability, r = 2 mm SAP sphere")
    ax.grid(True, which="both", alpha=0.3)
    legend_outside(ax, fontsize=7)
    save_figure(fig, args.png)
    print(f"wrote {args.png} (and its PDF)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
