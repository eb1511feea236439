"""ParaView time series: one ``.vtp`` poly-data file per frame listed in a ``.pvd``.

Each sphere is a point with one vertex cell (ParaView and VTK's sphere mappers draw
nothing without cells).  Point-data arrays carry the names LIGGGHTS uses (``id``,
``type``, ``radius``, ``v``, ``omega``, ``f``) plus ``species`` (0-based index into the
case's species list) and ``mass``, so a LIGGGHTS user's ParaView state applies.

Field data (one value per frame): ``TIME``, the simulated time the steps reached, and
``STEP``; the ``.pvd`` lists each frame at its output time (0.5, 1.0, ...: whole steps
of dt rarely land on it exactly, so ``TIME`` may be 0.499824).

vtk's XML writer is used because it was the faster of vtk and meshio (BENCHMARKS.md,
"Rendering"); frames are written with zlib level 1 compression.
"""
from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from . import atomic

# Arrays written to every frame, with their numpy dtype and number of components.
POINT_ARRAYS = {
    "id": (np.int64, 1),
    "type": (np.int32, 1),
    "species": (np.int32, 1),
    "radius": (np.float64, 1),
    "mass": (np.float64, 1),
    "v": (np.float64, 3),
    "omega": (np.float64, 3),
    "f": (np.float64, 3),
}


@functools.cache
def _vtk():
    """The few VTK classes the series read and write, and VTK's numpy bridge: only
    the three VTK modules they live in (``import vtk`` loads every module, rendering
    included, and takes a second longer to start)."""
    import types

    from vtkmodules.util import numpy_support
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLPolyDataWriter

    classes = types.SimpleNamespace(vtkPoints=vtkPoints, vtkCellArray=vtkCellArray, vtkPolyData=vtkPolyData,
                                    vtkXMLPolyDataReader=vtkXMLPolyDataReader,
                                    vtkXMLPolyDataWriter=vtkXMLPolyDataWriter)
    return classes, numpy_support


def poly_of_points(x) -> "vtk.vtkPolyData":
    """A vtkPolyData whose points are ``x`` (N, 3), no cells yet."""
    vtk, ns = _vtk()
    poly = vtk.vtkPolyData()
    points = vtk.vtkPoints()
    points.SetData(ns.numpy_to_vtk(np.ascontiguousarray(x, dtype=np.float64).reshape(-1, 3), deep=True))
    poly.SetPoints(points)
    return poly


def add_array(data, name: str, values) -> None:
    """Add ``values`` (numpy, one row per tuple) to ``data`` (point, cell or field data) as ``name``."""
    _, ns = _vtk()
    arr = ns.numpy_to_vtk(np.ascontiguousarray(values), deep=True)
    arr.SetName(name)
    data.AddArray(arr)


def read_poly(path: str | Path, what: str) -> "vtk.vtkPolyData":
    """The vtkPolyData of a ``.vtp``; a missing file is a FileNotFoundError naming ``what``."""
    vtk, _ = _vtk()
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {path} does not exist")
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    return reader.GetOutput()


def write_frame(path: str | Path, snapshot: dict, field_data: dict | None = None) -> None:
    """Write one frame.  ``snapshot`` holds ``x`` (N,3) and the arrays of POINT_ARRAYS
    (``type`` defaults to species + 1, ``f`` to zeros); ``field_data``: name -> number
    (``TIME``, ``STEP``)."""
    vtk, ns = _vtk()
    n = len(snapshot["x"])
    poly = poly_of_points(snapshot["x"])
    # One vertex cell per point: connectivity 0..n-1, offsets 0..n.
    cells = vtk.vtkCellArray()
    offsets = ns.numpy_to_vtkIdTypeArray(np.arange(n + 1, dtype=np.int64), deep=True)
    conn = ns.numpy_to_vtkIdTypeArray(np.arange(n, dtype=np.int64), deep=True)
    cells.SetData(offsets, conn)
    poly.SetVerts(cells)
    data = dict(snapshot)
    data.setdefault("type", np.asarray(snapshot["species"]) + 1)
    data.setdefault("f", np.zeros((n, 3)))
    for name, (dtype, comps) in POINT_ARRAYS.items():
        values = np.ascontiguousarray(data[name], dtype=dtype)
        if comps == 3:
            values = values.reshape(n, 3)
        add_array(poly.GetPointData(), name, values)
    write_poly(path, poly, field_data)


def write_poly(path: str | Path, poly, field_data: dict | None = None) -> None:
    """Write a vtkPolyData as a ``.vtp`` (appended, zlib level 1), with ``field_data``
    (name -> number) as one-value field arrays; whole or not at all: a kill or a full
    disk never leaves a part of a frame (atomic.write_file)."""
    vtk, _ = _vtk()
    for name, value in (field_data or {}).items():
        add_array(poly.GetFieldData(), name, np.array([value], dtype=np.float64))
    writer = vtk.vtkXMLPolyDataWriter()
    writer.WriteToOutputStringOn()  # encoded in memory, then written whole (atomic.write_file)
    writer.SetInputData(poly)
    writer.SetCompressorTypeToZLib()
    writer.SetCompressionLevel(1)
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()
    if not writer.Write():
        raise RuntimeError(f"VTK could not encode the frame {path}")
    atomic.write_file(path, writer.GetOutputString())


def read_frame(path: str | Path) -> dict:
    """Read a frame written by :func:`write_frame` (or any ``.vtp`` with those arrays)
    back to numpy: ``x`` plus every point-data array present."""
    _, ns = _vtk()
    poly = read_poly(path, "frame file")
    if poly is None or poly.GetPoints() is None:
        raise ValueError(f"{path} holds no points: not a particle frame")
    out = {"x": ns.vtk_to_numpy(poly.GetPoints().GetData()).astype(np.float64)}
    pd = poly.GetPointData()
    for k in range(pd.GetNumberOfArrays()):
        arr = pd.GetArray(k)
        out[arr.GetName()] = ns.vtk_to_numpy(arr).copy()
    return out


def read_field_data(path: str | Path) -> dict[str, float]:
    """The one-value field arrays of a ``.vtp`` (``TIME``, ``STEP``), name -> number."""
    fd = read_poly(path, "frame file").GetFieldData()
    out = {}
    for k in range(fd.GetNumberOfArrays()):
        arr = fd.GetArray(k)
        if arr is not None and arr.GetNumberOfTuples() == 1 and arr.GetNumberOfComponents() == 1:
            out[arr.GetName()] = float(arr.GetValue(0))
    return out


class PvdSeries:
    """A ``.pvd`` collection that is rewritten after every frame, so the series on disk
    is always complete up to the last frame written (a crash loses nothing).
    ``write_file(path, data, field_data)`` writes one frame (default: spheres,
    :func:`write_frame`)."""

    def __init__(self, pvd_path: str | Path, frame_dir: str = "frames", stem: str = "particles",
                 write_file=write_frame):
        self.pvd_path = Path(pvd_path)
        self.frame_dir = self.pvd_path.parent / frame_dir
        self.frame_dir.mkdir(parents=True, exist_ok=True)
        self.stem = stem
        self.write_file = write_file
        self.entries: list[tuple[float, str]] = []
        # A new series in an old folder: frames of an earlier series would otherwise
        # linger beside the new ones (the .pvd would not list them, ParaView users
        # might); removed before the first frame, unless the series is resumed.
        self._fresh = True

    def _remove_frames_from(self, index: int) -> None:
        for stale in self.frame_dir.glob(f"{self.stem}_*.vtp{atomic.TMP_SUFFIX}"):  # a frame a kill cut short
            stale.unlink()
        for stale in self.frame_dir.glob(f"{self.stem}_*.vtp"):
            number = stale.stem.rsplit("_", 1)[-1]
            if not number.isdigit() or int(number) >= index:
                stale.unlink()

    def resume(self, entries: list) -> None:
        """Continue a series written earlier from its first ``entries`` (time, file):
        frames written after them (after a checkpoint) are removed."""
        self.entries = [(float(t), str(rel)) for t, rel in entries]
        self._fresh = False
        self._remove_frames_from(len(self.entries))
        self._write_pvd()

    def append(self, time: float, data, field_data: dict | None = None) -> Path:
        """Write the next frame of ``data``, listed at ``time``."""
        if self._fresh:
            self._remove_frames_from(0)
            self._fresh = False
        index = len(self.entries)
        frame = self.frame_dir / f"{self.stem}_{index:06d}.vtp"
        self.write_file(frame, data, field_data)
        self.entries.append((float(time), frame.relative_to(self.pvd_path.parent).as_posix()))
        self._write_pvd()
        return frame

    def _write_pvd(self) -> None:
        root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
        coll = ET.SubElement(root, "Collection")
        for t, rel in self.entries:
            ET.SubElement(coll, "DataSet", timestep=repr(t), group="", part="0", file=rel)
        atomic.write_file(self.pvd_path, ET.tostring(root, xml_declaration=True, encoding="utf-8"))


def read_pvd(pvd_path: str | Path) -> list[tuple[float, Path]]:
    """List (time, absolute frame path) of a ``.pvd`` collection, sorted by time."""
    pvd_path = Path(pvd_path)
    if not pvd_path.is_file():
        raise FileNotFoundError(f"{pvd_path} does not exist")
    try:
        root = ET.parse(pvd_path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{pvd_path} is not valid XML: {exc}") from None
    out = []
    for ds in root.iter("DataSet"):
        if "file" not in ds.attrib:
            raise ValueError(f"{pvd_path}: a DataSet entry has no 'file' attribute")
        out.append((float(ds.attrib.get("timestep", 0.0)), pvd_path.parent / ds.attrib["file"]))
    out.sort(key=lambda e: e[0])
    return out
