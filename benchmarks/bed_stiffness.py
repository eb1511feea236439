"""How the study's SR 2 bed stiffens against how its Rayleigh time grows, as it swells.

    python benchmarks/bed_stiffness.py [--seed 1] [--times 0,2,5,10,15,20] [--json FILE]

Soaks the settled bed (seed 1, the case's fixed step) and, at each of the given
soaking times, measures the bed's frequency bound (stiffness.StiffnessProbe: the
Gershgorin bound on the normal Hertz springs), the mean contacts per sphere and the
mean and 99th-percentile overlap / R*, beside T_R(t) / T_R(0).  The ratio
bound(0) / bound(t) is how far the step may grow for the stiffest sphere to be
resolved as at the start; T_R(t) / T_R(0) is how far time.follow_rayleigh alone
would grow it (docs/physics.md, time step).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CASE = ROOT / "cases" / "mixed_sr2.toml"


def measure(sim, probe) -> dict:
    snap = sim.engine.state.snapshot()
    contacts = sim.engine.contacts(snap)
    x, r = snap["x"], snap["radius"]
    i, j = contacts[:, 0], contacts[:, 1]
    r_eff = r[i] * r[j] / (r[i] + r[j])
    ratio = (r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)) / r_eff
    per_sphere = np.bincount(i, None, len(r)) + np.bincount(j, None, len(r))
    case = sim.case
    return {"t": sim.time, "rayleigh_growth": case.rayleigh_time(sim.time) / case.rayleigh_time(0.0),
            "frequency_bound": probe.frequency_bound(snap, contacts), "contacts_per_sphere": float(per_sphere.mean()),
            "mean_overlap_over_r_eff": float(ratio.mean()), "p99_overlap_over_r_eff": float(np.percentile(ratio, 99))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--times", default="0,2,5,10,15,20", help="soaking times (s) to measure at")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "bed_stiffness.json")
    args = ap.parse_args()
    from taichi_dem.config import load_case
    from taichi_dem.simulation import Simulation
    from taichi_dem.stiffness import StiffnessProbe

    case = load_case(CASE, overrides=[f"seed={args.seed}"])
    sim = Simulation(case, threads=1)
    sim.prepare()
    probe = StiffnessProbe(case)
    rows = []
    for t in (float(v) for v in args.times.split(",")):
        sim.step(max(0, int(round((t - sim.time) / sim.dt))))
        rows.append(measure(sim, probe))
    print("| soaking time (s) | T_R(t) / T_R(0) | frequency bound (rad/s) | bound(0) / bound(t) | contacts per sphere "
          "| mean overlap / R* | 99th percentile overlap / R* |\n|---|---|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['t']:.2f} | {row['rayleigh_growth']:.3f} | {row['frequency_bound']:.0f} | "
              f"{rows[0]['frequency_bound'] / row['frequency_bound']:.3f} | {row['contacts_per_sphere']:.2f} | "
              f"{row['mean_overlap_over_r_eff']:.3f} | {row['p99_overlap_over_r_eff']:.3f} |")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"case": str(CASE.relative_to(ROOT)), "seed": args.seed, "dt": sim.dt,
                                     "rows": rows}, indent=2))
    print(f"written: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
