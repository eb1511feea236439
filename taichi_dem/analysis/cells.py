"""Sampling cells for the mixing indices.

The study fixes the cell size at the largest sphere radius at the final time and keeps
only cells holding more than 10 spheres.  Cubes of that edge hold less than one sphere,
so the rule is read as *horizontal slabs* spanning the full cross-section of the box,
``cell_size`` thick, stacked from the box floor (the default).  Cubes of a chosen edge,
aligned with the box's lower corner, are the option.  A sphere belongs to the cell that
holds its centre.

Cell volumes: a slab is (box cross-section) x thickness; a cube is its intersection with
the box (cubes cut by a wall are smaller).  Without a box, the box is the bounding box
of the spheres (``x - r`` to ``x + r``) in that snapshot.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Box:
    """An axis-aligned box, ``lower`` and ``upper`` corners in m."""

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]

    @classmethod
    def from_meta(cls, box: dict) -> "Box":
        """From run.json's ``{"lower": [...], "upper": [...]}``; anything but three finite
        numbers per corner, each lower below its upper, is a UserError."""
        from ..io.run_folder import check_meta

        check_meta({"species": [{"name": "-"}], "box": box}, "run.json")
        return cls(tuple(float(v) for v in box["lower"]), tuple(float(v) for v in box["upper"]))

    @classmethod
    def around(cls, x: np.ndarray, radius: np.ndarray) -> "Box":
        """The bounding box of the spheres."""
        x = np.asarray(x, dtype=np.float64)
        r = np.asarray(radius, dtype=np.float64)[:, None]
        return cls(tuple((x - r).min(axis=0)), tuple((x + r).max(axis=0)))

    def as_dict(self) -> dict:
        return {"lower": list(self.lower), "upper": list(self.upper)}


@dataclass(frozen=True)
class CellAssignment:
    """``labels`` (N,): the cell of each sphere, 0..K-1; ``volumes`` (K,): cell volume
    (m^3), ``counts`` (K,): spheres per cell.  Only cells holding spheres are listed."""

    labels: np.ndarray
    volumes: np.ndarray
    counts: np.ndarray


@dataclass(frozen=True)
class SamplingCells:
    """How spheres are binned: ``shape`` is ``"slab"`` (horizontal, full cross-section,
    ``size`` thick) or ``"cube"`` (edge ``size``); ``box`` fixes the origin and the cell
    volumes (None: the spheres' bounding box at each snapshot)."""

    size: float
    shape: str = "slab"
    box: Box | None = None

    def __post_init__(self):
        if self.shape not in ("slab", "cube"):
            raise ValueError(f"sampling cell shape must be 'slab' or 'cube', not {self.shape!r}")
        if not (self.size > 0 and np.isfinite(self.size)):
            raise ValueError(f"sampling cell size must be a positive length in m, not {self.size!r}")

    def assign(self, x: np.ndarray, radius: np.ndarray) -> CellAssignment:
        x = np.asarray(x, dtype=np.float64)
        box = self.box or Box.around(x, radius)
        lower = np.asarray(box.lower, dtype=np.float64)
        upper = np.asarray(box.upper, dtype=np.float64)
        if self.shape == "slab":
            index = np.floor((x[:, 2] - lower[2]) / self.size).astype(np.int64)
            keys, labels, counts = np.unique(index, return_inverse=True, return_counts=True)
            area = (upper[0] - lower[0]) * (upper[1] - lower[1])
            volumes = np.full(len(keys), area * self.size)
        else:
            index = np.floor((x - lower) / self.size).astype(np.int64)
            keys, labels, counts = np.unique(index, axis=0, return_inverse=True, return_counts=True)
            cell_lo = lower + keys * self.size
            cell_hi = cell_lo + self.size
            extent = np.clip(np.minimum(cell_hi, upper) - np.maximum(cell_lo, lower), 0.0, None)
            volumes = extent.prod(axis=1)
        return CellAssignment(labels=np.asarray(labels).reshape(-1), volumes=volumes, counts=counts)
