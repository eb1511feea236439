"""Snapshot renders of a bed with VTK, offscreen (EGL), no display needed.

Each sphere is drawn at its true radius by ``vtkOpenGLSphereMapper``: one
screen-aligned impostor per point whose fragment shader writes the exact sphere depth
and normal, so intersections and shading are right and the cost is one quad per
sphere (timings against polygon glyphs: BENCHMARKS.md, "Rendering").  The mapper scales each point by
the ``radius`` array (given to it as float32: a float64 scale array crashes VTK 9.7)
and draws nothing unless the points carry vertex cells, which every frame has.

Every camera is a parallel projection framed on the box and the spheres, so that
nothing is clipped and the scale bar is exact in the view plane:

* ``front``: looking along +y at the x-z plane (x to the right, z up);
* ``iso``: from the (+x, -y, +z) side;
* ``cutaway``: the iso view with the quarter of the bed nearest the camera
  (x above and y below the box centre) removed, to show the inside.

The picture carries the species legend (names from run.json), the box outline, a
scale bar and the simulated time.  Colours come from :mod:`taichi_dem.render.palette`.

API: :func:`render_frame`, :func:`render_defaults`, and :class:`SnapshotScene` for
rendering many frames through one window (animations, the interactive view).
"""
from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserError
from . import palette

log = logging.getLogger(__name__)

VIEWS = ("front", "iso", "cutaway")
DEFAULT_SIZE = (1600, 1200)
# Direction from the scene towards the camera in the iso and cutaway views.
ISO_TOWARDS_CAMERA = (1.0, -1.3, 0.75)
# Parallel scale = half the framed height times this: room for the text and the scale bar.
FRAME_MARGIN = 1.2
# The box outline is drawn to the top of the box only when the box is at most this many
# times as tall as the bed; a tall, mostly empty column is cut at the bed's height.
TALL_BOX_RATIO = 1.5


def _vtk():
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import vtk
    from vtk.util import numpy_support

    return vtk, numpy_support


# ----------------------------------------------------------------------------- framing
@dataclass(frozen=True)
class Framing:
    """What a picture shows: ``bounds`` (xmin, xmax, ymin, ymax, zmin, zmax) of the
    region to frame, the box's lateral extent and the heights its outline runs over."""

    bounds: tuple[float, float, float, float, float, float]
    box_lower: tuple[float, float, float]
    box_upper: tuple[float, float, float]
    outline_top: float
    is_box_closed: bool  # True when the outline is drawn to the box's lid


def frame_bounds(snapshots: list[dict], box: dict | None) -> Framing:
    """Framing that holds every sphere of ``snapshots`` (centre +- radius) and the box.

    A box much taller than the bed (the study's 1 m columns hold a 0.2 m bed) is cut at
    10 % above the highest sphere so the bed fills the picture; pass the initial and
    the final snapshot together to frame both alike (side-by-side pictures)."""
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for snap in snapshots:
        x = np.asarray(snap["x"], dtype=np.float64).reshape(-1, 3)
        if len(x) == 0:
            continue
        r = np.asarray(snap.get("radius", np.zeros(len(x))), dtype=np.float64).reshape(-1, 1)
        lo = np.minimum(lo, (x - r).min(axis=0))
        hi = np.maximum(hi, (x + r).max(axis=0))
    if box is not None:
        box_lo = np.asarray(box["lower"], dtype=np.float64)
        box_hi = np.asarray(box["upper"], dtype=np.float64)
    elif np.all(np.isfinite(lo)):
        box_lo, box_hi = lo.copy(), hi.copy()
    else:
        box_lo, box_hi = np.zeros(3), np.ones(3)
    if not np.all(np.isfinite(lo)):  # no sphere at all: frame the box
        lo, hi = box_lo.copy(), box_hi.copy()
    content_height = max(hi[2] - box_lo[2], 1e-12)
    box_height = box_hi[2] - box_lo[2]
    if box_height <= TALL_BOX_RATIO * content_height:
        outline_top, closed = box_hi[2], True
    else:
        outline_top, closed = hi[2] + 0.1 * content_height, False
    lower = np.minimum(lo, box_lo)
    upper = np.maximum(hi, [box_hi[0], box_hi[1], outline_top])
    upper[2] = max(hi[2], outline_top)
    bounds = (lower[0], upper[0], lower[1], upper[1], lower[2], upper[2])
    return Framing(tuple(float(b) for b in bounds), tuple(map(float, box_lo)),
                   tuple(map(float, box_hi)), float(outline_top), closed)


@dataclass(frozen=True)
class Camera:
    """A parallel-projection camera.  ``direction`` points from the camera into the
    scene; ``parallel_scale`` is half the picture's height in metres."""

    focal_point: tuple[float, float, float]
    direction: tuple[float, float, float]
    view_up: tuple[float, float, float]
    parallel_scale: float
    size: tuple[int, int]

    @property
    def right(self) -> np.ndarray:
        return np.cross(self.direction, self.view_up)

    @property
    def pixels_per_metre(self) -> float:
        return (self.size[1] / 2.0) / self.parallel_scale

    def world_to_pixel(self, points) -> np.ndarray:
        """(N, 3) world points -> (N, 2) (column, row) pixel coordinates, row 0 at the
        top of the saved image, pixel k covering [k, k+1)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3) - np.asarray(self.focal_point)
        s = self.pixels_per_metre
        col = self.size[0] / 2.0 + (p @ self.right) * s
        row = self.size[1] / 2.0 - (p @ np.asarray(self.view_up)) * s
        return np.stack([col, row], axis=1)


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def view_axes(view: str) -> tuple[np.ndarray, np.ndarray]:
    """(direction of projection, view up) of a named view."""
    if view not in VIEWS:
        raise UserError(f"unknown view '{view}'; choose one of {', '.join(VIEWS)}")
    if view == "front":
        return np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    direction = -_unit(ISO_TOWARDS_CAMERA)
    z = np.array([0.0, 0.0, 1.0])
    up = _unit(z - (z @ direction) * direction)
    return direction, up


def frame_camera(bounds, view: str, size: tuple[int, int], margin: float = FRAME_MARGIN) -> Camera:
    """The camera that shows all of ``bounds`` in a ``size`` picture along ``view``."""
    direction, up = view_axes(view)
    right = np.cross(direction, up)
    b = np.asarray(bounds, dtype=np.float64)
    corners = np.array([[b[i], b[2 + j], b[4 + k]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    centre = corners.mean(axis=0)
    rel = corners - centre
    half_width = np.abs(rel @ right).max()
    half_height = np.abs(rel @ up).max()
    aspect = size[0] / size[1]
    scale = max(half_height, half_width / aspect, 1e-9) * margin
    return Camera(tuple(centre), tuple(direction), tuple(up), float(scale), tuple(size))


def nice_length(target: float) -> float:
    """The 1-2-5 round number nearest below ``target`` (scale bar length)."""
    if target <= 0:
        return 0.0
    exponent = math.floor(math.log10(target))
    for step in (5, 2, 1):
        value = step * 10.0 ** exponent
        if value <= target:
            return value
    return 10.0 ** exponent


def format_length(metres: float) -> str:
    if metres >= 1.0:
        return f"{metres:g} m"
    if metres >= 1e-3:
        return f"{metres * 1e3:g} mm"
    return f"{metres * 1e6:g} um"


def format_time(t: float) -> str:
    text = f"t = {t:.2f} s"
    return text + " (preparation)" if t < 0 else text


# ----------------------------------------------------------------------------- scene
class SnapshotScene:
    """One VTK renderer and window showing one frame at a time.

    ``meta`` is run.json's content (box, species, case name).  Build once, then call
    :meth:`show` per frame and :meth:`capture` / :meth:`save` for the picture.  Pass a
    ``render_window`` to draw into an on-screen window (the interactive view); by
    default the window is offscreen.
    """

    def __init__(self, meta: dict, size: tuple[int, int] = DEFAULT_SIZE, view: str = "iso",
                 render_window=None, show_scale_bar: bool = True):
        vtk, _ = _vtk()
        self._vtk = vtk
        self.meta = meta
        self.size = (int(size[0]), int(size[1]))
        if self.size[0] < 16 or self.size[1] < 16:
            raise UserError(f"picture size {self.size[0]}x{self.size[1]} is too small (16x16 at least)")
        view_axes(view)  # validates the name
        self.view = view
        self.species_names = [s.get("name", f"species {k}") for k, s in enumerate(meta.get("species", []))]
        self.camera: Camera | None = None
        self.framing: Framing | None = None
        self.show_scale_bar = show_scale_bar

        self.renderer = vtk.vtkRenderer()
        self.renderer.SetBackground(*palette.BACKGROUND_RGB)
        self.renderer.UseFXAAOn()
        if render_window is None:
            render_window = vtk.vtkRenderWindow()
            render_window.SetOffScreenRendering(1)
        self.window = render_window
        self.window.SetSize(*self.size)
        self.window.SetMultiSamples(0)
        self.window.AddRenderer(self.renderer)

        self.polydata = vtk.vtkPolyData()
        self.mapper = vtk.vtkOpenGLSphereMapper()
        self.mapper.SetInputData(self.polydata)
        self.mapper.SetScaleArray("radius")
        self.mapper.SetColorModeToDirectScalars()
        self.mapper.SetScalarModeToUsePointData()
        self.mapper.ScalarVisibilityOn()
        self.spheres = vtk.vtkActor()
        self.spheres.SetMapper(self.mapper)
        prop = self.spheres.GetProperty()
        prop.SetAmbient(0.15)
        prop.SetDiffuse(0.85)
        prop.SetSpecular(0.15)
        prop.SetSpecularPower(30.0)
        self.renderer.AddActor(self.spheres)

        self.outline_data = vtk.vtkPolyData()
        outline_mapper = vtk.vtkPolyDataMapper()
        outline_mapper.SetInputData(self.outline_data)
        self.outline = vtk.vtkActor()
        self.outline.SetMapper(outline_mapper)
        self.outline.GetProperty().SetColor(*palette.OUTLINE_RGB)
        self.outline.GetProperty().SetLineWidth(max(1.0, self.size[1] / 600.0))
        self.outline.GetProperty().LightingOff()
        self.renderer.AddActor(self.outline)

        font = max(12, self.size[1] // 34)
        self.text = vtk.vtkTextActor()
        tp = self.text.GetTextProperty()
        tp.SetFontSize(font)
        tp.SetColor(*palette.TEXT_RGB)
        tp.SetVerticalJustificationToTop()
        self.text.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
        self.text.GetPositionCoordinate().SetValue(0.02, 0.975)
        self.renderer.AddViewProp(self.text)

        self._add_legend(font)
        self._add_scale_bar(font)

    # -- fixed decorations
    def _add_legend(self, font: int) -> None:
        vtk = self._vtk
        species = self.meta.get("species", [])
        if not species:
            self.legend = None
            return
        disc = vtk.vtkRegularPolygonSource()
        disc.SetNumberOfSides(32)
        disc.SetRadius(1.0)
        disc.Update()
        legend = vtk.vtkLegendBoxActor()
        legend.SetNumberOfEntries(len(species))
        for k, sp in enumerate(species):
            label = sp.get("name", f"species {k}")
            if sp.get("radius"):
                label += f" (dry r {float(sp['radius']) * 1e3:.3g} mm)"
            legend.SetEntry(k, disc.GetOutput(), label, palette.species_rgb(k))
        legend.UseBackgroundOn()
        legend.SetBackgroundColor(*palette.BACKGROUND_RGB)
        legend.SetBackgroundOpacity(0.85)
        legend.BorderOff()
        legend.GetEntryTextProperty().SetColor(*palette.TEXT_RGB)
        legend.GetEntryTextProperty().SetFontSize(font)
        height = min(0.06 * len(species), 0.4)
        legend.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
        legend.GetPositionCoordinate().SetValue(0.70, 0.975 - height)
        legend.GetPosition2Coordinate().SetCoordinateSystemToNormalizedViewport()
        legend.GetPosition2Coordinate().SetValue(0.28, height)
        self.renderer.AddViewProp(legend)
        self.legend = legend

    def _add_scale_bar(self, font: int) -> None:
        vtk = self._vtk
        self.scale_data = vtk.vtkPolyData()
        mapper = vtk.vtkPolyDataMapper2D()
        mapper.SetInputData(self.scale_data)
        self.scale_bar = vtk.vtkActor2D()
        self.scale_bar.SetMapper(mapper)
        self.scale_bar.GetProperty().SetColor(*palette.TEXT_RGB)
        self.scale_bar.GetProperty().SetLineWidth(max(2.0, self.size[1] / 400.0))
        self.scale_label = vtk.vtkTextActor()
        tp = self.scale_label.GetTextProperty()
        tp.SetFontSize(font)
        tp.SetColor(*palette.TEXT_RGB)
        tp.SetJustificationToCentered()
        self.scale_bar.SetVisibility(self.show_scale_bar)
        self.scale_label.SetVisibility(self.show_scale_bar)
        self.renderer.AddViewProp(self.scale_bar)
        self.renderer.AddViewProp(self.scale_label)

    # -- per frame
    def show(self, snapshot: dict, t: float | None = None, framing: Framing | None = None,
             label: str = "", reset_camera: bool = True) -> None:
        """Put ``snapshot`` (``x``, ``radius``, ``species``) in the scene.

        ``framing`` fixes the region shown (default: this snapshot and the box);
        ``reset_camera=False`` keeps the current camera (interactive view)."""
        vtk = self._vtk
        if t is None:
            t = float(snapshot.get("t", 0.0))
        x = np.asarray(snapshot["x"], dtype=np.float64).reshape(-1, 3)
        radius = np.asarray(snapshot["radius"], dtype=np.float64).reshape(-1)
        species = np.asarray(snapshot.get("species", np.zeros(len(x))), dtype=np.int64).reshape(-1)
        if framing is None:
            framing = frame_bounds([snapshot], self.meta.get("box"))
        self.framing = framing
        if self.view == "cutaway":
            mid_x = 0.5 * (framing.box_lower[0] + framing.box_upper[0])
            mid_y = 0.5 * (framing.box_lower[1] + framing.box_upper[1])
            keep = ~((x[:, 0] > mid_x) & (x[:, 1] < mid_y))
            x, radius, species = x[keep], radius[keep], species[keep]
        self._set_spheres(x, radius, species)
        self._set_outline(framing)
        name = self.meta.get("case_name", "")
        parts = [p for p in (name, label, format_time(t)) if p]
        self.text.SetInput("   ".join(parts))
        if reset_camera or self.camera is None:
            self.camera = frame_camera(framing.bounds, self.view, self.size)
            self._apply_camera(self.camera)
        if self.show_scale_bar:
            self._set_scale_bar()

    def _set_spheres(self, x: np.ndarray, radius: np.ndarray, species: np.ndarray) -> None:
        vtk, ns = _vtk()
        n = len(x)
        poly = vtk.vtkPolyData()
        points = vtk.vtkPoints()
        points.SetData(ns.numpy_to_vtk(np.ascontiguousarray(x), deep=True))
        poly.SetPoints(points)
        cells = vtk.vtkCellArray()
        cells.SetData(ns.numpy_to_vtkIdTypeArray(np.arange(n + 1, dtype=np.int64), deep=True),
                      ns.numpy_to_vtkIdTypeArray(np.arange(n, dtype=np.int64), deep=True))
        poly.SetVerts(cells)
        # The sphere mapper crashes (VTK 9.7, segfault in Render) on a float64 scale
        # array; float32 is what it uploads anyway.
        r = ns.numpy_to_vtk(np.ascontiguousarray(radius, dtype=np.float32), deep=True)
        r.SetName("radius")
        poly.GetPointData().AddArray(r)
        table = palette.species_rgb_table(int(species.max()) + 1 if n else 1)
        colours = ns.numpy_to_vtk(table[np.clip(species, 0, None)] if n else np.zeros((0, 3), np.uint8),
                                  deep=True, array_type=vtk.VTK_UNSIGNED_CHAR)
        colours.SetName("colour")
        poly.GetPointData().SetScalars(colours)
        self.polydata.ShallowCopy(poly)
        self.spheres.SetVisibility(n > 0)

    def _set_outline(self, framing: Framing) -> None:
        vtk = self._vtk
        (x0, y0, z0), (x1, y1, _) = framing.box_lower, framing.box_upper
        z1 = framing.outline_top
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        pts = vtk.vtkPoints()
        for z in (z0, z1):
            for cx, cy in corners:
                pts.InsertNextPoint(cx, cy, z)
        lines = vtk.vtkCellArray()
        edges = [(k, (k + 1) % 4) for k in range(4)] + [(k, k + 4) for k in range(4)]
        if framing.is_box_closed:
            edges += [(4 + k, 4 + (k + 1) % 4) for k in range(4)]
        for a, b in edges:
            lines.InsertNextCell(2)
            lines.InsertCellPoint(a)
            lines.InsertCellPoint(b)
        poly = vtk.vtkPolyData()
        poly.SetPoints(pts)
        poly.SetLines(lines)
        self.outline_data.ShallowCopy(poly)

    def _apply_camera(self, camera: Camera) -> None:
        cam = self.renderer.GetActiveCamera()
        b = np.asarray(self.framing.bounds)
        diagonal = float(np.linalg.norm(b[1::2] - b[0::2])) or 1.0
        distance = 2.0 * diagonal
        focal = np.asarray(camera.focal_point)
        cam.ParallelProjectionOn()
        cam.SetFocalPoint(*focal)
        cam.SetPosition(*(focal - distance * np.asarray(camera.direction)))
        cam.SetViewUp(*camera.view_up)
        cam.SetParallelScale(camera.parallel_scale)
        cam.SetClippingRange(distance - diagonal, distance + diagonal)

    def _set_scale_bar(self) -> None:
        vtk = self._vtk
        width, height = self.size
        pixels_per_metre = self.camera.pixels_per_metre
        length = nice_length(0.2 * width / pixels_per_metre)
        length_px = length * pixels_per_metre
        x0, y0 = 0.04 * width, 0.05 * height
        tick = 0.012 * height
        pts = vtk.vtkPoints()
        for p in ((x0, y0), (x0 + length_px, y0), (x0, y0 - tick), (x0, y0 + tick),
                  (x0 + length_px, y0 - tick), (x0 + length_px, y0 + tick)):
            pts.InsertNextPoint(p[0], p[1], 0.0)
        lines = vtk.vtkCellArray()
        for a, b in ((0, 1), (2, 3), (4, 5)):
            lines.InsertNextCell(2)
            lines.InsertCellPoint(a)
            lines.InsertCellPoint(b)
        poly = vtk.vtkPolyData()
        poly.SetPoints(pts)
        poly.SetLines(lines)
        self.scale_data.ShallowCopy(poly)
        self.scale_label.SetInput(format_length(length))
        self.scale_label.SetDisplayPosition(int(x0 + length_px / 2), int(y0 + 1.5 * tick))
        self.scale_length = length

    # -- output
    def render(self) -> None:
        self.window.Render()

    def capture(self) -> np.ndarray:
        """Render and return the picture as an (H, W, 3) uint8 array, row 0 at the top."""
        vtk, ns = _vtk()
        self.render()
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(self.window)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.ShouldRerenderOff()  # read the picture just rendered, not a second rendering
        grab.Update()
        image = grab.GetOutput()
        w, h, _ = image.GetDimensions()
        pixels = ns.vtk_to_numpy(image.GetPointData().GetScalars()).reshape(h, w, -1)
        return np.ascontiguousarray(pixels[::-1, :, :3])

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        save_png(self.capture(), path)
        return path

    def close(self) -> None:
        self.window.Finalize()


def save_png(pixels: np.ndarray, path: str | Path) -> Path:
    from PIL import Image

    import io

    from ..io.atomic import write_file
    from .figure_files import PNG_OPTIONS

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    encoded = io.BytesIO()
    Image.fromarray(pixels).save(encoded, format="PNG", **PNG_OPTIONS)
    write_file(path, encoded.getvalue())  # whole or not at all: a full disk leaves no cut image
    return path


# ----------------------------------------------------------------------------- run folders
def open_run(run_folder):
    """A RunFolder for a path (UserError when it is not one), or the RunFolder given."""
    from ..io.run_folder import RunFolder

    return run_folder if isinstance(run_folder, RunFolder) else RunFolder(run_folder)


def load_snapshot(run, index: int) -> dict:
    """Frame ``index`` of ``run`` (a RunFolder), with a UserError for a damaged frame."""
    try:
        return run.load_frame(index)
    except (FileNotFoundError, ValueError) as exc:
        raise UserError(f"cannot read frame {index} of {run.path}: {exc}") from None


def normalise_index(index: int, count: int, path) -> int:
    if count == 0:
        raise UserError(f"{path} lists no frames: the run wrote none yet")
    if not -count <= index < count:
        raise UserError(f"frame {index} does not exist: {path} has {count} frames "
                        f"(0 to {count - 1})")
    return index % count


def parse_size(text: str) -> tuple[int, int]:
    """'1600x1200' -> (1600, 1200)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise UserError(f"size '{text}' is not WIDTHxHEIGHT in pixels, e.g. 1600x1200") from None
    if w < 16 or h < 16 or w > 16384 or h > 16384:
        raise UserError(f"size '{text}' is out of range (16 to 16384 pixels a side)")
    return w, h


def render_frame(run_folder, index: int, out_path: str | Path | None = None, view: str = "iso",
                 size: tuple[int, int] = DEFAULT_SIZE) -> Path:
    """Render frame ``index`` (negative counts from the end) of a run folder to PNG.

    Default ``out_path``: ``images/frame_NNNNNN_<view>.png`` in the run folder."""
    run = open_run(run_folder)
    index = normalise_index(index, len(run.frames()), run.path)
    snap = load_snapshot(run, index)
    if out_path is None:
        out_path = run.images_dir() / f"frame_{index:06d}_{view}.png"
    scene = SnapshotScene(run.meta, size=size, view=view)
    check_opengl(scene)
    scene.show(snap)
    return scene.save(out_path)


def initial_index(frames: list[tuple[float, Path]]) -> int:
    """The first frame of the soaking (t >= 0), else the first frame."""
    for k, (t, _) in enumerate(frames):
        if t >= 0:
            return k
    return 0


def initial_and_final(run, size: tuple[int, int], view: str, labels: tuple[str, str]):
    """Pictures of a run's initial bed (first frame with t >= 0) and its last: each
    framed on its own bed, so each fills its picture, and the pair side by side framed
    alike, at one scale, so their heights compare.  Returns ((initial, final), pair)
    as (H, W, 3) arrays; a run with one frame gets that frame as both."""
    frames = run.frames()
    first, last = initial_index(frames), len(frames) - 1
    snaps = [load_snapshot(run, first)]
    snaps.append(snaps[0] if last == first else load_snapshot(run, last))
    scene = SnapshotScene(run.meta, size=size, view=view)
    check_opengl(scene)
    box = run.meta.get("box")
    framings = [frame_bounds([snap], box) for snap in snaps]
    own = []
    for snap, label, framing in zip(snaps, labels, framings):
        scene.show(snap, framing=framing, label=label)
        own.append(scene.capture())
    together = frame_bounds(snaps, box)
    alike = []
    for snap, label, framing, picture in zip(snaps, labels, framings, own):
        # A bed that holds the other's extent (a swollen one, as a rule) is framed
        # alike as on its own: the same scene, so the same picture, not drawn again.
        if framing == together:
            alike.append(picture)
        else:
            scene.show(snap, framing=together, label=label)
            alike.append(scene.capture())
    scene.close()
    return tuple(own), side_by_side(alike)


def render_defaults(run_folder, size: tuple[int, int] = DEFAULT_SIZE, view: str = "front") -> list[Path]:
    """The pictures every run gets, in ``images/``: ``initial.png`` (first frame with
    t >= 0) and ``final.png`` (last frame), each framed on its own bed, and
    ``initial_final.png``, the two side by side at one scale (initial_and_final).
    Returns the paths written; a run with no frame yet gets none (logged)."""
    run = open_run(run_folder)
    frames = run.frames() if run.pvd.is_file() else []
    if not frames:
        log.warning("render: %s has no frame yet; no picture made", run.path)
        return []
    (initial, final), pair = initial_and_final(run, size, view, ("initial", "final"))
    out = run.images_dir()
    return [save_png(initial, out / "initial.png"), save_png(final, out / "final.png"),
            save_png(pair, out / "initial_final.png")]


def side_by_side(images: list[np.ndarray], gap: int = 8) -> np.ndarray:
    """Join equal-height pictures left to right with a thin grey gap."""
    height = max(im.shape[0] for im in images)
    parts = []
    for k, im in enumerate(images):
        if k:
            parts.append(np.full((height, gap, 3), 200, dtype=np.uint8))
        pad = np.full((height, im.shape[1], 3), 255, dtype=np.uint8)
        pad[: im.shape[0]] = im
        parts.append(pad)
    return np.concatenate(parts, axis=1)


def check_opengl(scene: SnapshotScene) -> None:
    """Raise a UserError naming the missing system libraries when VTK has no OpenGL."""
    if not scene.window.SupportsOpenGL():
        raise UserError(
            "VTK could not open an OpenGL context for offscreen rendering. On Debian/Ubuntu "
            "install the EGL and Mesa libraries: apt-get install libegl1 libegl-mesa0 "
            "libgl1-mesa-dri")
