"""Stability guard: bed measures at each output, and the checks that stop a runaway.

Checks, each with what failed, when, the likely cause and the fix:
- non-finite positions, velocities, angular velocities or radii;
- a sphere centre beyond a wall the box has (it went through the wall);
- an overlap above ``MAX_OVERLAP_RATIO`` times the smaller radius of the pair.  These
  spheres are very soft: in LIGGGHTS runs of the SR 2 bed the largest overlaps come
  close to the radius itself with no instability, so the bound sits above that;
- kinetic energy above ``ENERGY_GROWTH`` times the energy the bed could gain honestly:
  its kinetic energy when the guard started, plus the work gravity could do if every
  sphere fell the box height, plus the elastic energy its contacts can hold within the
  overlap limit (:func:`elastic_capacity`, at the radii of the moment).  The last term
  gives the check its scale where gravity is off: a bed at rest with g = 0 has no
  other.
The guard exists for runaways, not to police a dense soft bed.  Where an overlap or
the energy fails in a closed box (with a top wall) whose spheres' volume has outgrown
what the box holds, the message says the bed fills its box rather than blame the time
step (:meth:`StabilityGuard.crowding`).
"""
from __future__ import annotations

import numpy as np

from .config import RANDOM_CLOSE_PACKING
from .errors import StabilityError
from .analysis.percolation import bed_height
from .packing import kinetic_energy

MAX_OVERLAP_RATIO = 1.5
# The largest dt / T_R (T_R of the dry smallest sphere) measured stable on the study's
# bed and in impacts (docs/stability.md).
LARGEST_STABLE_FRACTION = 0.4
ENERGY_GROWTH = 10.0


def wall_gaps(snapshot: dict, box):
    """Per wall the box has, each sphere centre's distance to it (m, negative beyond it)."""
    x = snapshot["x"]
    for name in box.walls:
        axis = "xyz".index(name[0])
        yield x[:, axis] - box.lower[axis] if name[1] == "-" else box.upper[axis] - x[:, axis]


def wall_overlaps(snapshot: dict, box) -> np.ndarray:
    """Per sphere, the largest overlap with a wall the box has (m, <= 0 if none)."""
    r = snapshot["radius"]
    worst = np.full(len(r), -np.inf)
    for distance in wall_gaps(snapshot, box):
        worst = np.maximum(worst, r - distance)
    return worst


def pair_overlaps(snapshot: dict, pairs: np.ndarray) -> np.ndarray:
    """(r_i + r_j) - |x_i - x_j| (m) of each pair (M, 2) of snapshot rows."""
    x, r = snapshot["x"], snapshot["radius"]
    i, j = pairs[:, 0], pairs[:, 1]
    return r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)


def measure(snapshot: dict, contacts: np.ndarray, box) -> dict:
    """Bed measures: kinetic energy, contact count, overlap ratios, height, top speed."""
    x, r = snapshot["x"], snapshot["radius"]
    if len(contacts):
        ratio = pair_overlaps(snapshot, contacts) / np.minimum(r[contacts[:, 0]], r[contacts[:, 1]])
    else:
        ratio = np.zeros(0)
    walls = wall_overlaps(snapshot, box) / r
    wall_ratio = walls[walls > 0]
    all_ratios = np.concatenate([ratio, wall_ratio])
    speed = np.linalg.norm(snapshot["v"], axis=1)
    return {
        "kinetic_energy": kinetic_energy(snapshot),
        "contact_count": int(len(contacts)),
        "wall_contact_count": int(len(wall_ratio)),
        "max_overlap_ratio": float(all_ratios.max()) if len(all_ratios) else 0.0,
        "mean_overlap_ratio": float(all_ratios.mean()) if len(all_ratios) else 0.0,
        "bed_height": bed_height(x, r, floor=box.lower[2]) if len(r) else 0.0,
        "max_speed": float(speed.max()) if len(speed) else 0.0,
    }


def elastic_capacity(snapshot: dict, case) -> float:
    """The elastic energy (J) the bed's contacts can hold before the overlap check fails:
    each sphere in one Hertz contact with a sphere like itself at an overlap of
    ``MAX_OVERLAP_RATIO`` times its radius, E = 8/15 Y* sqrt(R*) d^(5/2) (the work of the
    Hertz force 4/3 Y* sqrt(R*) d^(3/2), contact/normal.py), with Y* = Y / (2 (1 - nu^2)),
    R* = r / 2, d = MAX_OVERLAP_RATIO r."""
    materials = [case.materials[s.material] for s in case.species]
    youngs = np.array([m.youngs_modulus for m in materials])[snapshot["species"]]
    poisson = np.array([m.poisson_ratio for m in materials])[snapshot["species"]]
    r = snapshot["radius"]
    effective_modulus = youngs / (2.0 * (1.0 - poisson ** 2))
    return float(np.sum(8.0 / 15.0 * effective_modulus * np.sqrt(r / 2.0) * (MAX_OVERLAP_RATIO * r) ** 2.5))


class StabilityGuard:
    """Checks a snapshot; raises StabilityError naming what failed and the fix."""

    def __init__(self, case, snapshot: dict):
        self.case = case
        self.box = case.box
        g = float(np.linalg.norm(case.gravity))
        height = self.box.size[2]
        self.energy_budget = kinetic_energy(snapshot) + float(snapshot["mass"].sum()) * g * height
        self.energy_floor = 1e-12

    def fix(self) -> str:
        fraction = self.case.time.rayleigh_fraction
        if fraction > LARGEST_STABLE_FRACTION:
            return (f"lower time.rayleigh_fraction from {fraction:g} to {LARGEST_STABLE_FRACTION:g} or less "
                    "(0.2, the default, keeps a 2.5x margin)")
        return f"use time.step = \"auto\" ({fraction:g} x Rayleigh time) or a smaller step"

    def advice(self, dt: float, rayleigh_time: float) -> str:
        ratio = dt / rayleigh_time
        # The time step is the likely cause above the case's own fraction (an explicit
        # step) or above the largest fraction measured stable, whatever the case asks.
        if ratio > self.case.time.rayleigh_fraction * 1.0001 or ratio > LARGEST_STABLE_FRACTION:
            return (f"likely cause: time step {dt:.3g} s is {ratio:.2f}x the Rayleigh time {rayleigh_time:.3g} s "
                    f"of the smallest sphere (measured: impacts gain energy above 0.5-0.7x the Rayleigh time and "
                    f"the study's SR 2 bed blows up at 0.5x, docs/stability.md); {self.fix()}")
        return (f"time step {dt:.3g} s is {ratio:.2f}x the Rayleigh time {rayleigh_time:.3g} s; "
                "likely cause: spheres created overlapping (explicit particles) or a load the contact stiffness "
                "cannot carry; check the initial positions and materials, or lower time.rayleigh_fraction")

    def crowding(self, snapshot: dict) -> str:
        """Why the bed fails where it has swollen to fill a closed box (its spheres'
        volume above random close packing of the box, under a top wall), else ""."""
        if "z+" not in self.box.walls:
            return ""
        fraction = float(np.sum(4.0 / 3.0 * np.pi * snapshot["radius"] ** 3)) / float(np.prod(self.box.size))
        if fraction <= RANDOM_CLOSE_PACKING:
            return ""
        return (f"the bed has filled its box: its spheres' volume is {fraction:.2f} of the box's (spheres pack to "
                f"about {RANDOM_CLOSE_PACKING} without overlapping) and swelling presses them against the walls; give "
                "the bed room (a taller box, or no top wall: box.walls without \"z+\") or end the soak earlier "
                "(time.soak)")

    def check(self, snapshot: dict, measures: dict, when: str, dt: float, rayleigh_time: float) -> None:
        """Raise StabilityError on the first check that fails; ``when`` names the
        moment in the message (e.g. "soaking time 0.5 s, step 1230")."""
        when = f"at {when}"
        for name in ("x", "v", "omega", "radius"):
            bad = ~np.isfinite(snapshot[name]).reshape(len(snapshot[name]), -1).all(axis=1)
            if bad.any():
                k = int(np.argmax(bad))
                raise StabilityError(f"{when}: sphere id {snapshot['id'][k]} has a non-finite {name} "
                                     f"({int(bad.sum())} spheres in all); {self.advice(dt, rayleigh_time)}")
        walls = wall_overlaps(snapshot, self.box)
        escaped = walls > snapshot["radius"]
        if escaped.any():
            k = int(np.argmax(escaped))
            raise StabilityError(f"{when}: sphere id {snapshot['id'][k]} left the box (its centre is "
                                 f"{walls[k] - snapshot['radius'][k]:.3g} m beyond a wall; {int(escaped.sum())} in all); "
                                 f"{self.advice(dt, rayleigh_time)}")
        if measures["max_overlap_ratio"] > MAX_OVERLAP_RATIO:
            raise StabilityError(f"{when}: an overlap reached {measures['max_overlap_ratio']:.2f}x the smaller radius "
                                 f"of its pair (limit {MAX_OVERLAP_RATIO}); "
                                 f"{self.crowding(snapshot) or self.advice(dt, rayleigh_time)}")
        limit = ENERGY_GROWTH * max(self.energy_budget + elastic_capacity(snapshot, self.case), self.energy_floor)
        if measures["kinetic_energy"] > limit:
            raise StabilityError(f"{when}: kinetic energy {measures['kinetic_energy']:.3g} J exceeds {ENERGY_GROWTH:g}x "
                                 f"what the bed can gain from gravity, its start and the elastic energy its contacts "
                                 f"can hold ({limit:.3g} J): energy is growing without bound; "
                                 f"{self.crowding(snapshot) or self.advice(dt, rayleigh_time)}")


class StabilityCheck:
    """The guard as an operation of the soak (simulation.py): checks each sample."""

    def __init__(self, trigger, case, snapshot: dict):
        self.trigger = trigger
        self.case = case
        self.guard = StabilityGuard(case, snapshot)

    def write(self, sample) -> None:
        self.guard.check(sample.snapshot, sample.measures, f"soaking time {sample.time:.6g} s (step {sample.step})",
                         sample.dt, self.case.rayleigh_time(sample.time))

    def bookmark(self):
        return self.guard.energy_budget  # set from the bed the soak started with

    def resume(self, bookmark):
        self.guard.energy_budget = float(bookmark)

    def close(self) -> None:
        pass
