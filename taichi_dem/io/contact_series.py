"""Force chains for ParaView: one ``.vtp`` of contacts per output time, in ``contacts.pvd``.

A frame's points are the sphere centres (point k = sphere id k + 1, the row order of
the particle frame at the same time); each touching pair of spheres is one line cell
between their centres, with cell data ``overlap`` (m, (r_i + r_j) - |x_i - x_j|),
``normal_force`` (N, the contact law's normal force, positive repels:
contact_forces.py) and ``id`` (int64, 2 components: the spheres' 1-based ids).
Field data ``TIME`` and ``STEP`` as in the particle frames.  Sphere-wall contacts are
not drawn.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .vtk_series import _vtk, add_array, poly_of_points, read_poly, write_poly

CELL_ARRAYS = ("overlap", "normal_force")
CONTACTS_PVD_NAME = "contacts.pvd"


def write_contact_frame(path: str | Path, chains: dict, field_data: dict | None = None) -> None:
    """Write ``chains``: ``x`` (N, 3) sphere centres, ``pairs`` (M, 2) 0-based rows of
    ``x`` and the CELL_ARRAYS (M,) per pair."""
    vtk, ns = _vtk()
    pairs = np.ascontiguousarray(chains["pairs"], dtype=np.int64).reshape(-1, 2)
    poly = poly_of_points(chains["x"])
    lines = vtk.vtkCellArray()
    lines.SetData(ns.numpy_to_vtkIdTypeArray(np.arange(0, 2 * len(pairs) + 1, 2, dtype=np.int64), deep=True),
                  ns.numpy_to_vtkIdTypeArray(pairs.reshape(-1).copy(), deep=True))
    poly.SetLines(lines)
    for name in CELL_ARRAYS:
        values = np.ascontiguousarray(chains[name], dtype=np.float64).reshape(-1)
        if len(values) != len(pairs):
            raise ValueError(f"{name} has {len(values)} values for {len(pairs)} pairs")
        add_array(poly.GetCellData(), name, values)
    add_array(poly.GetCellData(), "id", pairs + 1)
    write_poly(path, poly, field_data)


def read_contact_frame(path: str | Path) -> dict:
    """A contact frame back to numpy: ``x``, ``pairs`` (0-based) and the cell arrays."""
    _, ns = _vtk()
    poly = read_poly(path, "contact frame")
    connectivity = ns.vtk_to_numpy(poly.GetLines().GetConnectivityArray())
    out = {"x": ns.vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float64),
           "pairs": connectivity.reshape(-1, 2).astype(np.int64)}
    for name in CELL_ARRAYS:
        out[name] = ns.vtk_to_numpy(poly.GetCellData().GetArray(name)).astype(np.float64)
    return out
