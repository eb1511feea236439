"""PyVista against the hand-written VTK scene: one render, timed, and lines of code.

    python benchmarks/pyvista_vs_vtk.py --counts 3000 30000        # needs pyvista importable

For each bed (render_bench.lattice_bed, last frame: radii grown 20 %) it renders the
front view at 1600x1200, offscreen (EGL), best of ``--repeat``:

* ``ours``: ``render_frame`` (taichi_dem.render.snapshots: vtkOpenGLSphereMapper
  impostors, legend, box outline, title, scale bar), as the command pays it;
* ``pyvista``: the same picture through PyVista 0.49 (``add_mesh`` with
  ``style="points_gaussian"``, ``render_points_as_spheres``, the mapper's scale array
  ``radius``: its sphere impostors at true radius; ``add_legend``, ``add_text``, the box
  outline; PyVista has no scale bar, so none), camera set to ours so the pictures
  compare;
* ``agree``: the share of pixels that are sphere in one picture and background in the
  other (0: the same spheres in the same places).

Lines of code: non-blank, non-comment lines of :func:`pyvista_picture` and
:func:`pyvista_viewer` (a window with a time slider and arrow keys, what
``taichi-dem view`` does) against the scene and viewer code they would replace.
Results: docs/notes/2026-12-15-pyvista-vs-vtk.md.
"""
from __future__ import annotations

import argparse
import inspect
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from render_bench import best, write_run  # noqa: E402


def code_lines(source: str) -> int:
    """Lines that are not blank, not comments and not inside a docstring."""
    count, in_doc = 0, False
    for line in source.splitlines():
        text = line.strip()
        quotes = text.count('"""')
        if in_doc:
            in_doc = quotes % 2 == 0
            continue
        if text.startswith('"""'):
            in_doc = quotes == 1
            continue
        if text and not text.startswith("#"):
            count += 1
    return count


def pyvista_picture(folder, out_path, size, camera):
    """The front-view picture of the last frame with PyVista (no scale bar: PyVista has none)."""
    import pyvista as pv

    from taichi_dem.render import palette

    snap = folder.load_frame(-1)
    cloud = pv.PolyData(snap["x"])
    cloud["radius"] = snap["radius"].astype(np.float32)
    cloud["colour"] = palette.species_rgb_table(len(folder.species_names))[snap["species"]]
    plotter = pv.Plotter(off_screen=True, window_size=list(size))
    plotter.set_background("white")
    actor = plotter.add_mesh(cloud, style="points_gaussian", render_points_as_spheres=True, emissive=False,
                             scalars="colour", rgb=True)
    actor.mapper.scale_array = "radius"
    actor.mapper.scale_factor = 1.0
    box = folder.meta["box"]
    outline = pv.Box(bounds=[box["lower"][0], box["upper"][0], box["lower"][1], box["upper"][1],
                             box["lower"][2], box["upper"][2]]).outline()
    plotter.add_mesh(outline, color=palette.OUTLINE_RGB)
    plotter.add_text(f"{folder.meta['case_name']}   t = {snap['t']:.2f} s", position="upper_left",
                     color=palette.TEXT_RGB, font_size=12)
    plotter.add_legend([[name, palette.species_hex(k)] for k, name in enumerate(folder.species_names)],
                       face="circle", bcolor="white")
    plotter.enable_parallel_projection()
    plotter.camera.focal_point = camera.focal_point
    plotter.camera.position = tuple(np.asarray(camera.focal_point) - np.asarray(camera.direction))
    plotter.camera.up = camera.view_up
    plotter.camera.parallel_scale = camera.parallel_scale
    plotter.reset_camera_clipping_range()
    plotter.screenshot(str(out_path))
    plotter.close()


def pyvista_viewer(folder):
    """What ``taichi-dem view`` does, with PyVista: a window, a time slider, arrow keys."""
    import pyvista as pv

    from taichi_dem.render import palette

    frames = folder.frames()
    plotter = pv.Plotter(window_size=[1200, 900])
    plotter.set_background("white")
    cloud = pv.PolyData(folder.load_frame(-1)["x"])
    state = {"actor": None, "index": len(frames) - 1}

    def show(index):
        index = int(round(index)) % len(frames)
        snap = folder.load_frame(index)
        cloud.points = snap["x"]
        cloud["radius"] = snap["radius"].astype(np.float32)
        cloud["colour"] = palette.species_rgb_table(len(folder.species_names))[snap["species"]]
        if state["actor"] is None:
            state["actor"] = plotter.add_mesh(cloud, style="points_gaussian", render_points_as_spheres=True,
                                              emissive=False, scalars="colour", rgb=True)
            state["actor"].mapper.scale_array = "radius"
        plotter.add_text(f"t = {frames[index][0]:.2f} s", name="time", color="black")
        state["index"] = index

    show(state["index"])
    slider = plotter.add_slider_widget(show, [0, len(frames) - 1], value=state["index"], title="frame",
                                       fmt="%.0f")
    plotter.add_key_event("Right", lambda: slider.GetRepresentation().SetValue(state["index"] + 1) or
                          show(state["index"] + 1))
    plotter.add_key_event("Left", lambda: slider.GetRepresentation().SetValue(state["index"] - 1) or
                          show(state["index"] - 1))
    plotter.show()


def sphere_mask(path) -> np.ndarray:
    """Pixels that are a sphere (saturated: neither the white background nor grey text)."""
    from PIL import Image

    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return (image.max(axis=2) - image.min(axis=2)) > 60


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[3000, 30000])
    parser.add_argument("--size", default="1600x1200")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--keep", metavar="DIR", help="keep the beds and both pictures in DIR")
    args = parser.parse_args(argv)
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista
    import vtk

    from taichi_dem.io.run_folder import RunFolder
    from taichi_dem.render import interactive, snapshots

    size = snapshots.parse_size(args.size)
    print(f"# front view {args.size}, VTK {vtk.vtkVersion.GetVTKVersion()}, PyVista {pyvista.__version__}, "
          f"{os.cpu_count()} cores, best of {args.repeat}")
    print(f"{'spheres':>8} {'ours s':>7} {'pyvista s':>9} {'pixels differing':>16}")
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or scratch
        for count in args.counts:
            run = write_run(Path(tmp) / f"run_{count}", count)
            folder = RunFolder(run)
            ours, theirs = run / "ours.png", run / "pyvista.png"
            t_ours = best(lambda: snapshots.render_frame(folder, -1, ours, view="front", size=size), args.repeat)
            snap = folder.load_frame(-1)
            camera = snapshots.frame_camera(snapshots.frame_bounds([snap], folder.meta["box"]).bounds, "front",
                                            size)
            t_pv = best(lambda: pyvista_picture(folder, theirs, size, camera), args.repeat)
            a, b = sphere_mask(ours), sphere_mask(theirs)
            print(f"{count:>8} {t_ours:>7.2f} {t_pv:>9.2f} {np.mean(a != b):>16.4f}", flush=True)
    scene_lines = code_lines(inspect.getsource(snapshots.SnapshotScene))
    framing_lines = sum(code_lines(inspect.getsource(f)) for f in (snapshots.frame_camera, snapshots.view_axes))
    viewer_lines = code_lines(inspect.getsource(interactive))
    print(f"lines: pyvista picture {code_lines(inspect.getsource(pyvista_picture))} against SnapshotScene "
          f"{scene_lines} (+ {framing_lines} framing the camera, which both use); pyvista viewer "
          f"{code_lines(inspect.getsource(pyvista_viewer))} against render/interactive.py {viewer_lines}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
