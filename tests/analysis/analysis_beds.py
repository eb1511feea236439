"""Constructed beds whose indices are known by hand (shared by the analysis tests)."""
from __future__ import annotations

import numpy as np

DENSITY = 1600.0


def lattice(nx: int, ny: int, nz: int, spacing: float, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Centres of a simple cubic lattice, ``spacing`` apart, first centre at
    ``origin + spacing / 2``; ordered with z slowest."""
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    pts = np.stack([i.ravel(), j.ravel(), k.ravel()], axis=1).astype(np.float64)
    return np.asarray(origin, dtype=np.float64) + (pts + 0.5) * spacing


def sphere_mass(radius, density: float = DENSITY) -> np.ndarray:
    return density * 4.0 / 3.0 * np.pi * np.asarray(radius, dtype=np.float64) ** 3


def snapshot(x, radius, species) -> dict:
    radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(x),)).copy()
    species = np.asarray(species, dtype=np.int32)
    return {"x": np.asarray(x, dtype=np.float64), "radius": radius, "mass": sphere_mass(radius),
            "species": species}


def layered_bed(fine_radius=0.001, coarse_radius=0.0015, nx=6, layers=4, gap=0.002):
    """Coarse lattice layers at the bottom, fine lattice layers on top, a gap between
    them so that no fine sphere touches a coarse one.  Neighbours overlap by 2%."""
    a_c = 2 * coarse_radius * 0.98
    a_f = 2 * fine_radius * 0.98
    xc = lattice(nx, nx, layers, a_c)
    top_c = layers * a_c
    nf = int(round(nx * a_c / a_f))
    xf = lattice(nf, nf, layers, a_f, origin=(0.0, 0.0, top_c + gap))
    x = np.vstack([xc, xf])
    radius = np.concatenate([np.full(len(xc), coarse_radius), np.full(len(xf), fine_radius)])
    species = np.concatenate([np.ones(len(xc), int), np.zeros(len(xf), int)])  # 0 fine, 1 coarse
    return snapshot(x, radius, species)


def meta(species_names=("fine", "coarse"), cell_size=0.003, box=((0, 0, 0), (0.1, 0.1, 1.0)),
         fine="fine", coarse="coarse") -> dict:
    return {
        "format": "taichi_dem-run", "version": 1, "case_name": "synthetic", "status": "complete",
        "message": "",
        "box": {"lower": list(box[0]), "upper": list(box[1])},
        "species": [{"name": n, "radius": 0.001, "count": 0, "material": "sap", "final_radius": cell_size}
                    for n in species_names],
        "analysis": {"fine": fine, "coarse": coarse, "cell_size": cell_size},
        "time": {"dt": 4e-4, "end": 20.0, "output_interval": 0.5},
        "frames": 0,
    }


def swelling_series(times=(0.0, 0.5, 1.0, 1.5), seed=4):
    """A mixed bed that swells: radii and heights grow with t, the fines sink a little.
    Returns ``[(t, snapshot)]``; one preparation frame at t = -0.5 comes first."""
    rng = np.random.default_rng(seed)
    x0 = lattice(8, 8, 10, 0.0021) + rng.uniform(-1e-4, 1e-4, size=(640, 3))
    species = rng.integers(0, 2, len(x0))
    r0 = np.where(species == 0, 0.001, 0.00105)
    out = []
    for t in (-0.5,) + tuple(times):
        grow = 1.0 + 0.1 * max(t, 0.0)
        x = x0 * np.array([1.0, 1.0, grow])
        x[species == 0, 2] -= 0.0004 * max(t, 0.0)
        snap = snapshot(x, r0 * grow ** 0.5, species)
        snap["id"] = np.arange(1, len(x) + 1)
        snap["v"] = np.zeros((len(x), 3))
        snap["omega"] = np.zeros((len(x), 3))
        out.append((t, snap))
    return out


BOX = ((0.0, 0.0, 0.0), (8 * 0.0021, 8 * 0.0021, 0.1))


def write_run_folder(folder, series, cell_size=0.0012):
    from taichi_dem.io.run_folder import write_json_atomic
    from taichi_dem.io.vtk_series import PvdSeries

    folder.mkdir(parents=True, exist_ok=True)
    pvd = PvdSeries(folder / "particles.pvd")
    for t, snap in series:
        pvd.append(t, snap)
    m = meta(cell_size=cell_size, box=BOX)
    m["frames"] = len(series)
    write_json_atomic(folder / "run.json", m)
    return folder


def write_dumps(folder, series, dt=4e-4, t0_step=50000, with_mass=True, multi=False):
    """One dump file per snapshot (``multi``: all snapshots in one file), timestep =
    t0_step + t / dt; atoms written in reverse id order to exercise the sort."""
    from taichi_dem.io.liggghts import write_dump

    folder.mkdir(parents=True, exist_ok=True)
    snaps = []
    for t, s in series:
        cols = {"id": s["id"][::-1], "type": (s["species"] + 1)[::-1]}
        for k, name in enumerate("xyz"):
            cols[name] = s["x"][::-1, k]
        cols["radius"] = s["radius"][::-1]
        if with_mass:
            cols["mass"] = s["mass"][::-1]
        cols["vx"] = np.zeros(len(s["x"]))
        snaps.append({"timestep": int(round(t0_step + t / dt)), "box": BOX, "columns": cols})
    if multi:
        write_dump(folder / "dump_all.liggghts", snaps)
    else:
        for snap in snaps:
            write_dump(folder / f"dump{snap['timestep']}.liggghts", [snap])
    return folder
