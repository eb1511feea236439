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
