"""Render timings at 3k, 30k and 300k spheres (software EGL, no GPU needed).

    python benchmarks/render_bench.py                 # 3k, 30k, 300k
    python benchmarks/render_bench.py --counts 3000 --glyphs

For each bed size it writes a two-frame run folder to a temporary folder and times,
wall clock, best of ``--repeat``:

* ``frame``: one ``render_frame`` at 1600x1200 (iso view) as a command pays it:
  reading the frame, building the scene and the OpenGL context, drawing, PNG;
* ``next``: one more frame through the same scene (what each animation frame costs);
* ``defaults``: ``render_defaults`` (initial, final and the side-by-side, front view),
  what every run pays at its end;
* ``html``: ``export_html`` with both frames, and the file's size;
* ``glyphs`` (with ``--glyphs``): the same picture with 16-sided polygon spheres
  (vtkGlyph3D), the method the impostors replaced.

Beds are spheres of radius 2 to 4 mm on a jittered lattice in a column twice as tall
as it is wide, two species; the second frame has every radius grown by 20 %.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from taichi_dem.io.run_folder import write_json_atomic  # noqa: E402
from taichi_dem.io.vtk_series import PvdSeries  # noqa: E402


def lattice_bed(count: int, seed: int = 0) -> tuple[dict, dict]:
    """(snapshot, box) of ``count`` spheres on a jittered cubic lattice."""
    rng = np.random.default_rng(seed)
    spacing = 0.008
    side = max(1, int(round((count / 2) ** (1 / 3))))
    layers = int(np.ceil(count / side**2))
    ix, iy, iz = np.meshgrid(np.arange(side), np.arange(side), np.arange(layers), indexing="ij")
    cells = np.stack([ix.ravel(), iy.ravel(), iz.ravel()], axis=1)[:count]
    x = (cells + 0.5) * spacing + rng.uniform(-0.0005, 0.0005, (count, 3))
    radius = rng.uniform(0.002, 0.0035, count)
    species = (radius > 0.00275).astype(np.int32)
    snap = {"x": x, "radius": radius, "species": species, "id": np.arange(count), "mass": np.ones(count),
            "v": np.zeros((count, 3)), "omega": np.zeros((count, 3))}
    box = {"lower": [0.0, 0.0, 0.0], "upper": [side * spacing, side * spacing, 1.3 * layers * spacing]}
    return snap, box


def write_run(path: Path, count: int) -> Path:
    snap, box = lattice_bed(count)
    grown = dict(snap, radius=snap["radius"] * 1.2)
    series = PvdSeries(path / "particles.pvd")
    series.append(0.0, snap)
    series.append(10.0, grown)
    write_json_atomic(path / "run.json", {
        "format": "taichi_dem-run", "version": 1, "case_name": f"bench_{count}", "status": "complete",
        "message": "", "box": box,
        "species": [{"name": "fine", "radius": 0.002, "count": int((snap["species"] == 0).sum())},
                    {"name": "coarse", "radius": 0.003, "count": int((snap["species"] == 1).sum())}],
        "analysis": {}, "time": {"dt": 1e-4, "end": 10.0, "output_interval": 10.0}, "frames": 2})
    return path


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def glyph_render(run: Path, size) -> None:
    """The same iso picture with 16-sided polygon spheres through vtkGlyph3D."""
    from taichi_dem.render import snapshots
    from taichi_dem.io.run_folder import RunFolder

    vtk, ns = snapshots._vtk()
    folder = RunFolder(run)
    snap = folder.load_frame(-1)
    scene = snapshots.SnapshotScene(folder.meta, size=size, view="iso")
    scene.show(snap)
    scene.spheres.SetVisibility(0)
    poly = vtk.vtkPolyData()
    pts = vtk.vtkPoints()
    pts.SetData(ns.numpy_to_vtk(snap["x"], deep=True))
    poly.SetPoints(pts)
    r = ns.numpy_to_vtk(snap["radius"], deep=True)
    r.SetName("radius")
    poly.GetPointData().SetScalars(r)
    sphere = vtk.vtkSphereSource()
    sphere.SetThetaResolution(16)
    sphere.SetPhiResolution(16)
    sphere.SetRadius(1.0)
    glyph = vtk.vtkGlyph3D()
    glyph.SetInputData(poly)
    glyph.SetSourceConnection(sphere.GetOutputPort())
    glyph.SetScaleModeToScaleByScalar()
    glyph.SetScaleFactor(1.0)
    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputConnection(glyph.GetOutputPort())
    mapper.ScalarVisibilityOff()
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    scene.renderer.AddActor(actor)
    scene.save(run / "images" / "glyphs.png")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[3000, 30000, 300000])
    parser.add_argument("--size", default="1600x1200")
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--glyphs", action="store_true", help="also time 16-sided polygon glyphs")
    args = parser.parse_args(argv)
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    from taichi_dem.io.run_folder import RunFolder
    from taichi_dem.render import html_export, snapshots

    size = snapshots.parse_size(args.size)
    import vtk

    print(f"# render timings, {args.size}, VTK {vtk.vtkVersion.GetVTKVersion()}, "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, best of {args.repeat}")
    header = f"{'spheres':>8} {'frame s':>8} {'next s':>7} {'defaults s':>10} {'html s':>7} {'html MB':>8}"
    if args.glyphs:
        header += f" {'glyphs s':>9}"
    print(header)
    with tempfile.TemporaryDirectory() as tmp:
        for count in args.counts:
            run = write_run(Path(tmp) / f"run_{count}", count)
            folder = RunFolder(run)
            t_frame = best(lambda: snapshots.render_frame(folder, -1, view="iso", size=size), args.repeat)
            scene = snapshots.SnapshotScene(folder.meta, size=size, view="iso")
            snaps = [folder.load_frame(0), folder.load_frame(1)]
            scene.show(snaps[0])
            scene.capture()
            t_next = best(lambda: (scene.show(snaps[1]), scene.save(run / "images" / "next.png")), args.repeat)
            scene.close()
            t_defaults = best(lambda: snapshots.render_defaults(folder, size=size), args.repeat)
            out = run / "view.html"
            t_html = best(lambda: html_export.export_html(folder, out=out), 1)
            line = (f"{count:>8} {t_frame:>8.2f} {t_next:>7.2f} {t_defaults:>10.2f} {t_html:>7.2f} "
                    f"{out.stat().st_size / 1e6:>8.2f}")
            if args.glyphs:
                line += f" {best(lambda: glyph_render(run, size), 1):>9.2f}"
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
