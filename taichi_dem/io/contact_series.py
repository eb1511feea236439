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

from .vtk_series import _vtk, write_poly

CELL_ARRAYS = ("overlap", "normal_force")
CONTACTS_PVD_NAME = "contacts.pvd"


def write_contact_frame(path: str | Path, chains: dict, field_data: dict | None = None) -> None:
    """Write ``chains``: ``x`` (N, 3) sphere centres, ``pairs`` (M, 2) 0-based rows of
    ``x`` and the CELL_ARRAYS (M,) per pair."""
    vtk, ns = _vtk()
    x = np.ascontiguousarray(chains["x"], dtype=np.float64).reshape(-1, 3)
    pairs = np.ascontiguousarray(chains["pairs"], dtype=np.int64).reshape(-1, 2)
    poly = vtk.vtkPolyData()
    points = vtk.vtkPoints()
    points.SetData(ns.numpy_to_vtk(x, deep=True))
    poly.SetPoints(points)
    lines = vtk.vtkCellArray()
    lines.SetData(ns.numpy_to_vtkIdTypeArray(np.arange(0, 2 * len(pairs) + 1, 2, dtype=np.int64), deep=True),
                  ns.numpy_to_vtkIdTypeArray(pairs.reshape(-1).copy(), deep=True))
    poly.SetLines(lines)
    for name in CELL_ARRAYS:
        values = np.ascontiguousarray(chains[name], dtype=np.float64).reshape(-1)
        if len(values) != len(pairs):
            raise ValueError(f"{name} has {len(values)} values for {len(pairs)} pairs")
        arr = ns.numpy_to_vtk(values, deep=True)
        arr.SetName(name)
        poly.GetCellData().AddArray(arr)
    ids = ns.numpy_to_vtk(np.ascontiguousarray(pairs + 1), deep=True)
    ids.SetName("id")
    poly.GetCellData().AddArray(ids)
    write_poly(path, poly, field_data)


def read_contact_frame(path: str | Path) -> dict:
    """A contact frame back to numpy: ``x``, ``pairs`` (0-based) and the cell arrays."""
    vtk, ns = _vtk()
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"contact frame {path} does not exist")
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    poly = reader.GetOutput()
    connectivity = ns.vtk_to_numpy(poly.GetLines().GetConnectivityArray())
    out = {"x": ns.vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float64),
           "pairs": connectivity.reshape(-1, 2).astype(np.int64)}
    for name in CELL_ARRAYS:
        out[name] = ns.vtk_to_numpy(poly.GetCellData().GetArray(name)).astype(np.float64)
    return out
