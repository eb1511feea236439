"""Stability map of the time step: a sphere (r = 2 mm, the study's SAP) hits a wall head
on at speed v, for dt from 1 % to 300 % of its Rayleigh time T_R.  Prints, per dt,
the rebound speed's error against the input restitution (e = 0.5), the peak overlap
against the finest step's (damping makes it about 21 % below the elastic Hertz value),
and whether the impact gained energy; writes a chart.

    python benchmarks/stability_map.py [--speeds 0.1 1.0] [--png benchmarks/results/stability_map.png]
"""
import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SAP = {"youngs_modulus": 5e4, "poisson_ratio": 0.5, "density": 1600.0, "friction": 0.096, "restitution": 0.5}
WALL = {"youngs_modulus": 2.5e7, "poisson_ratio": 0.25, "friction": 0.096, "restitution": 0.5}
FRACTIONS = [0.01, 0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0]
R = 2e-3


def impact(fraction: float, speed: float) -> dict:
    import taichi_dem
    from taichi_dem.config import Material, rayleigh_time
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
    }
    sim = taichi_dem.Simulation(taichi_dem.load_case(case))
    lowest = 1.0
    for _ in range(steps):
        sim.step(1)
        lowest = min(lowest, float(sim.particles()["x"][0, 2]))
    v = float(sim.particles()["v"][0, 2])
    sim.close()
    return {"speed": speed, "dt_over_rayleigh": fraction, "dt_over_contact_time": dt / duration,
            "rebound_error": v / (0.5 * speed) - 1.0, "peak_overlap": R - (lowest + 0.05),
            "energy_gain": v > speed, "finite": bool(np.isfinite(v))}


def table(rows: list[dict]) -> str:
    out = ["| v (m/s) | dt / T_R | dt / contact time | rebound error | peak overlap vs finest dt | energy gained |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        finest = min((q for q in rows if q["speed"] == r["speed"]), key=lambda q: q["dt_over_rayleigh"])
        out.append(f"| {r['speed']:g} | {r['dt_over_rayleigh']:g} | {r['dt_over_contact_time']:.3f} | "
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
    from taichi_dem.config import Material, rayleigh_time

    tr = rayleigh_time(R, Material(**SAP))
    fig, ax = plt.subplots(figsize=(6, 4))
    for speed, colour in zip(sorted({r["speed"] for r in rows}), ("#0072B2", "#E69F00", "#009E73")):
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
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--speeds", type=float, nargs="+", default=[0.1, 1.0])
    p.add_argument("--png", type=Path, default=ROOT / "benchmarks" / "results" / "stability_map.png")
    p.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "stability_map.json")
    p.add_argument("--from-json", action="store_true", help="redraw from the saved JSON instead of measuring")
    args = p.parse_args()
    from taichi_dem.runtime import ensure_taichi

    ensure_taichi("cpu")
    if args.from_json:
        rows = json.loads(args.json.read_text())
    else:
        rows = [impact(fraction, speed) for speed in args.speeds for fraction in FRACTIONS]
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2))
    print(table(rows))
    pareto_chart(rows, args.png.with_name("speed_accuracy_impact.png"))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for speed in args.speeds:
        sel = [r for r in rows if r["speed"] == speed]
        ax.loglog([r["dt_over_rayleigh"] for r in sel], [max(abs(r["rebound_error"]), 1e-5) for r in sel], "o-",
                  label=f"wall impact at {speed:g} m/s")
    ax.axvline(0.2, color="grey", ls="--", label="default dt = 0.2 T_R")
    ax.set_xlabel("time step / Rayleigh time of the sphere (-)")
    ax.set_ylabel("|rebound speed / (e v) - 1| (-)")
    ax.set_title("Time-step accuracy and stability, r = 2 mm SAP sphere")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
