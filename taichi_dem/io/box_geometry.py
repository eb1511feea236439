"""The box as ParaView geometry: ``box.vtp`` beside the particle series.

One poly-data file: a quad per wall the case has (``box.walls``) and the box's twelve
edges as line cells, so ParaView shows the walls (Surface, some opacity) and the
outline (Wireframe) from one source.  Cell data ``wall``: the wall's index in
``WALL_NAMES`` (x-, x+, y-, y+, z-, z+) for a quad, -1 for an edge.  The walls do
not move (walls.py: fixed planes of the box), so one file serves every frame.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import WALL_NAMES
from .vtk_series import _vtk, write_poly

BOX_NAME = "box.vtp"

# Corner k of the box is (x, y, z) with x = upper if bit 0 of k, y bit 1, z bit 2.
_EDGES = [(a, a | bit) for bit in (1, 2, 4) for a in range(8) if not a & bit]
# The four corners of each wall, in order round its edge.
_FACES = {"x-": (0, 2, 6, 4), "x+": (1, 5, 7, 3), "y-": (0, 4, 5, 1), "y+": (2, 3, 7, 6),
          "z-": (0, 1, 3, 2), "z+": (4, 6, 7, 5)}


def box_corners(lower, upper) -> np.ndarray:
    """(8, 3) corners of the box, corner k at upper on the axes whose bit is set in k."""
    lower, upper = np.asarray(lower, np.float64), np.asarray(upper, np.float64)
    return np.array([[upper[a] if k >> a & 1 else lower[a] for a in range(3)] for k in range(8)])


def write_box(path: str | Path, lower, upper, walls) -> Path:
    """Write the box from ``lower`` to ``upper`` with the ``walls`` named (x-, ..., z+)."""
    vtk, ns = _vtk()
    unknown = [w for w in walls if w not in WALL_NAMES]
    if unknown:
        raise ValueError(f"unknown wall {unknown[0]!r}; walls are {', '.join(WALL_NAMES)}")
    poly = vtk.vtkPolyData()
    points = vtk.vtkPoints()
    points.SetData(ns.numpy_to_vtk(box_corners(lower, upper), deep=True))
    poly.SetPoints(points)
    quads = vtk.vtkCellArray()
    for name in walls:
        quads.InsertNextCell(4, _FACES[name])
    lines = vtk.vtkCellArray()
    for edge in _EDGES:
        lines.InsertNextCell(2, edge)
    poly.SetPolys(quads)
    poly.SetLines(lines)
    # vtkPolyData orders cells verts, lines, polys, strips: edges first, then walls.
    wall = np.array([-1] * len(_EDGES) + [WALL_NAMES.index(w) for w in walls], dtype=np.int32)
    arr = ns.numpy_to_vtk(wall, deep=True)
    arr.SetName("wall")
    poly.GetCellData().AddArray(arr)
    path = Path(path)
    write_poly(path, poly)
    return path


def read_box(path: str | Path) -> dict:
    """``corners`` (8, 3), ``walls`` (names, in file order) and ``edge_count`` of a box file."""
    vtk, ns = _vtk()
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    poly = reader.GetOutput()
    wall = ns.vtk_to_numpy(poly.GetCellData().GetArray("wall"))
    return {"corners": ns.vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float64),
            "walls": [WALL_NAMES[k] for k in wall if k >= 0], "edge_count": int((wall < 0).sum()),
            "bounds": poly.GetBounds()}
