"""Bed preparation: random non-overlapping generation (seeded) and the settling recipe.

Generation is random sequential addition: spheres, largest first, are placed one by
one at uniformly random positions in a column of the box and rejected if they overlap
a sphere already placed.  The column spans the box's cross-section and is tall enough
for the spheres to occupy ``preparation.generation_solid_fraction`` of it (0.2 by
default; random sequential addition jams near 0.38).  Species drawn together are
interleaved at random (a mixed bed); a layered bed generates and settles each species
in ``preparation.order`` in turn, each above the bed below.

Settling runs the engine with swelling off until the bed is at rest:
    translational kinetic energy < rest_kinetic_energy_ratio * M |g| d_mean,
M the bed's mass and d_mean its mean diameter: with the default 1e-5 the rms speed is
below sqrt(2e-5 |g| d_mean), about 1 mm/s for 2-4 mm spheres.  Rotation is left out:
the model has no rolling or twisting resistance, so a sphere spinning in place keeps
its spin indefinitely, and that is no motion of the bed.  It is checked every ``check_interval`` after
``min_time``; not reached within ``max_time`` is an error naming both options.
"""
from __future__ import annotations

import math

import numpy as np

from .errors import UserError
from .integrator import sphere_inertia_host

MAX_ATTEMPTS_PER_SPHERE = 2000


def random_positions(radii: np.ndarray, lower, upper, rng: np.random.Generator,
                     existing_x: np.ndarray | None = None, existing_r: np.ndarray | None = None) -> np.ndarray:
    """Positions for spheres of ``radii`` inside [lower, upper] (each sphere wholly
    inside), not overlapping each other or the ``existing`` spheres.  Larger spheres
    are placed first.  Raises UserError when the region is too full."""
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    radii = np.asarray(radii, float)
    r_max = float(max(radii.max(), existing_r.max() if existing_r is not None and len(existing_r) else 0.0))
    cell = 2.0 * r_max
    # Python floats, not numpy 3-vectors, in the loop over candidates: the same IEEE
    # double operations in the same order (the same bed for a seed), without numpy's
    # overhead per call (docs/notes/2026-12-21-study-repeats.md).
    x0, y0, z0 = (float(v) for v in lower)
    buckets: dict[tuple[int, int, int], list[int]] = {}
    placed: list[tuple[float, float, float, float]] = []  # x, y, z, r

    def key(x, y, z):
        return math.floor((x - x0) / cell), math.floor((y - y0) / cell), math.floor((z - z0) / cell)

    def add(x, y, z, r):
        placed.append((x, y, z, r))
        buckets.setdefault(key(x, y, z), []).append(len(placed) - 1)

    if existing_x is not None:
        for q, r in zip(np.asarray(existing_x, float), existing_r):
            add(float(q[0]), float(q[1]), float(q[2]), float(r))
    first_new = len(placed)
    order = np.argsort(-radii, kind="stable")
    out = np.zeros((len(radii), 3))
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for idx in order:
        r = float(radii[idx])
        lo, hi = lower + r, upper - r
        if np.any(hi < lo):
            raise UserError(f"a sphere of radius {r:g} m does not fit in the generation region; enlarge the box")
        (lx, ly, lz), (sx, sy, sz) = lo.tolist(), (hi - lo).tolist()
        for _attempt in range(MAX_ATTEMPTS_PER_SPHERE):
            ux, uy, uz = rng.random(3).tolist()
            x, y, z = lx + ux * sx, ly + uy * sy, lz + uz * sz
            kx, ky, kz = key(x, y, z)
            clear = True
            for dx, dy, dz in offsets:
                for j in buckets.get((kx + dx, ky + dy, kz + dz), ()):
                    px, py, pz, pr = placed[j]
                    reach = r + pr
                    ex, ey, ez = x - px, y - py, z - pz
                    if ex * ex + ey * ey + ez * ez < reach * reach:
                        clear = False
                        break
                if not clear:
                    break
            if clear:
                add(x, y, z, r)
                out[idx] = (x, y, z)
                break
        else:
            raise UserError(
                f"could not place sphere {len(placed) - first_new + 1} of {len(radii)} without overlap in the "
                f"generation region {lower.tolist()} to {upper.tolist()}; lower "
                "preparation.generation_solid_fraction or enlarge the box")
    return out


def generation_region(case, radii: np.ndarray, floor_z: float):
    """Column over the box's cross-section from floor_z, tall enough for the spheres to
    fill ``generation_solid_fraction`` of it (capped at the box top)."""
    lower = np.array(case.box.lower, float)
    upper = np.array(case.box.upper, float)
    area = (upper[0] - lower[0]) * (upper[1] - lower[1])
    solid = float(np.sum(4.0 / 3.0 * math.pi * radii ** 3))
    height = solid / (area * case.preparation.generation_solid_fraction) + 2.0 * radii.max()
    top = min(upper[2], floor_z + height)
    return np.array([lower[0], lower[1], floor_z]), np.array([upper[0], upper[1], top])


def rest_energy_scale(mass: np.ndarray, radius: np.ndarray, gravity) -> float:
    """M |g| d_mean (J): the energy scale the settling criterion compares with."""
    g = float(np.linalg.norm(gravity))
    return float(mass.sum()) * max(g, 1e-12) * 2.0 * float(radius.mean())


def translational_kinetic_energy(snapshot: dict) -> float:
    """sum 1/2 m v^2 (J): the settling criterion's measure."""
    return float(0.5 * np.sum(snapshot["mass"] * np.einsum("ij,ij->i", snapshot["v"], snapshot["v"])))


def kinetic_energy(snapshot: dict) -> float:
    """Translational plus rotational kinetic energy (J)."""
    m = snapshot["mass"]
    r = snapshot["radius"]
    trans = 0.5 * np.sum(m * np.einsum("ij,ij->i", snapshot["v"], snapshot["v"]))
    rot = 0.5 * np.sum(sphere_inertia_host(m, r) * np.einsum("ij,ij->i", snapshot["omega"], snapshot["omega"]))
    return float(trans + rot)


def generate_group(engine, case, group: list[int], rng: np.random.Generator) -> None:
    """Add the spheres of the species in ``group`` (indices), interleaved at random,
    dry and at rest, above the bed already there (or on the floor), and evaluate the
    loads of the new state."""
    species = np.concatenate([np.full(case.species[s].count, s, dtype=np.int32) for s in group])
    rng.shuffle(species)
    radius = np.array([case.species[s].radius for s in species])
    state = engine.state
    if state.active_count:
        old = state.snapshot()
        floor = float(np.max(old["x"][:, 2] + old["radius"]))
        existing_x, existing_r = old["x"], old["radius"]
    else:
        floor = float(case.box.lower[2])
        existing_x = existing_r = None
    lower, upper = generation_region(case, radius, floor)
    x = random_positions(radius, lower, upper, rng, existing_x, existing_r)
    state.append(x, radius, dry_mass(case, species, radius), species)
    engine.spheres_moved()
    engine.compute_loads()


def dry_mass(case, species: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Mass (kg) of dry spheres of the given species and radii."""
    density = np.array([case.materials[case.species[s].material].density for s in species])
    return density * 4.0 / 3.0 * math.pi * radius ** 3


def settle(engine, case, dt: float, on_check=None) -> tuple[float, float]:
    """Step with swelling off until the kinetic energy criterion holds (module
    docstring), checking stability at each check; ``on_check(simulated, measures)`` at
    each (the settling time since the last, the bed's guard.measure).
    Returns (simulated time taken, kinetic energy at rest)."""
    from .guard import StabilityGuard, measure

    prep = case.preparation
    chunk = max(1, int(round(prep.check_interval / dt)))
    elapsed = 0.0
    snap = engine.state.snapshot()
    guard = StabilityGuard(case, snap)
    scale = rest_energy_scale(snap["mass"], snap["radius"], case.gravity)
    while True:
        engine.advance(chunk, 0.0, dt, False)
        elapsed += chunk * dt
        snap = engine.state.snapshot()
        ke = translational_kinetic_energy(snap)
        measures = measure(snap, engine.contacts(snap), case.box)
        if on_check is not None:
            on_check(chunk * dt, measures)
        guard.check(snap, measures, f"settling time {elapsed:.6g} s", dt, case.rayleigh_time(0.0))
        if elapsed >= prep.min_time and ke < prep.rest_kinetic_energy_ratio * scale:
            return elapsed, ke
        if elapsed >= prep.max_time:
            raise UserError(
                f"the bed did not come to rest within preparation.max_time = {prep.max_time:g} s: kinetic "
                f"energy {ke:.3g} J is {ke / scale:.3g} of M|g|d, above preparation.rest_kinetic_energy_ratio = "
                f"{prep.rest_kinetic_energy_ratio:g}; raise preparation.max_time or the ratio")
