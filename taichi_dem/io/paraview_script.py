"""Open a run folder in ParaView: spheres at their true radii coloured by species, the
box, and the force chains when the run wrote them (docs/visualisation.md, "ParaView").

Run with ParaView's own Python (it imports nothing of taichi_dem)::

    pvpython taichi_dem/io/paraview_script.py runs/mixed_sr2            # a window
    pvpython taichi_dem/io/paraview_script.py runs/mixed_sr2 --screenshot last.png

or from the ParaView GUI: View > Python Shell > Run Script, after setting
``RUN_FOLDER`` below.  Sources: ``particles.pvd`` through a Glyph filter (a sphere
of radius 0.5 scaled by 2 x ``radius``: true radii), coloured by ``species`` as
categories with the Okabe-Ito colours and the species names of ``run.json``;
``box.vtp`` as a wireframe; ``contacts.pvd`` (``output.contacts = true``) as lines
coloured by ``normal_force``, the spheres then drawn translucent so the chains show.
The animation runs on the series' output times.  It prints what it opened (``opened
particles: N spheres at t = T``...), the check the tests make.
"""
import argparse
import json
import os
import sys

RUN_FOLDER = ""  # for the GUI's Run Script, which passes no arguments

# taichi_dem.render.palette.OKABE_ITO_HEX, as (r, g, b) in [0, 1]: species 0, 1, ...
SPECIES_RGB = [(0.0, 0.447, 0.698), (0.902, 0.624, 0.0), (0.0, 0.620, 0.451), (0.800, 0.475, 0.655),
               (0.337, 0.706, 0.914), (0.835, 0.369, 0.0), (0.941, 0.894, 0.259), (0.0, 0.0, 0.0)]


def species_names(folder):
    with open(os.path.join(folder, "run.json"), encoding="utf-8") as fh:
        return [s["name"] for s in json.load(fh).get("species", [])]


def label_bar(pv, lut, view, title):
    """Dark text on the white background for the colour legend of ``lut``."""
    bar = pv.GetScalarBar(lut, view)
    bar.Title = title
    bar.ComponentTitle = ""
    bar.TitleColor = bar.LabelColor = [0.1, 0.1, 0.1]


def open_run(folder, screenshot=None, size=(1200, 900)):
    from paraview import simple as pv

    view = pv.GetActiveViewOrCreate("RenderView")
    view.ViewSize = list(size)
    view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView 5.10+: the background is the palette's unless told otherwise
        view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass
    view.OrientationAxesVisibility = 1

    particles = pv.PVDReader(registrationName="particles", FileName=os.path.join(folder, "particles.pvd"))
    times = [float(t) for t in particles.TimestepValues] or [0.0]
    spheres = pv.Glyph(registrationName="spheres", Input=particles, GlyphType="Sphere")
    spheres.ScaleArray = ["POINTS", "radius"]
    spheres.ScaleFactor = 2.0  # the glyph sphere has radius 0.5
    spheres.GlyphMode = "All Points"
    spheres.OrientationArray = ["POINTS", "No orientation array"]
    spheres.GlyphType.ThetaResolution = 16
    spheres.GlyphType.PhiResolution = 12
    sphere_display = pv.Show(spheres, view)
    pv.ColorBy(sphere_display, ("POINTS", "species"))
    lut = pv.GetColorTransferFunction("species")
    lut.InterpretValuesAsCategories = 1
    names = species_names(folder)
    lut.Annotations = [str(v) for k, name in enumerate(names) for v in (k, name)]
    lut.IndexedColors = [c for k in range(len(names)) for c in SPECIES_RGB[k % len(SPECIES_RGB)]]
    sphere_display.SetScalarBarVisibility(view, True)
    label_bar(pv, lut, view, "species")

    opened = {"particles": particles}
    box_path = os.path.join(folder, "box.vtp")
    if os.path.isfile(box_path):
        box = pv.XMLPolyDataReader(registrationName="box", FileName=[box_path])
        box_display = pv.Show(box, view)
        box_display.SetRepresentationType("Wireframe")
        pv.ColorBy(box_display, ("CELLS", None))
        box_display.AmbientColor = box_display.DiffuseColor = [0.25, 0.25, 0.25]
        opened["box"] = box
    contacts_path = os.path.join(folder, "contacts.pvd")
    if os.path.isfile(contacts_path):
        contacts = pv.PVDReader(registrationName="contacts", FileName=contacts_path)
        chain_display = pv.Show(contacts, view)
        pv.ColorBy(chain_display, ("CELLS", "normal_force"))
        chain_display.LineWidth = 3.0
        chain_display.RescaleTransferFunctionToDataRange(True, False)
        chain_display.SetScalarBarVisibility(view, True)
        label_bar(pv, pv.GetColorTransferFunction("normal_force"), view, "normal force (N)")
        sphere_display.Opacity = 0.3
        opened["contacts"] = contacts

    scene = pv.GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.AnimationTime = times[-1]
    view.CameraPosition = [0.0, -1.0, 0.0]
    view.CameraFocalPoint = [0.0, 0.0, 0.0]
    view.CameraViewUp = [0.0, 0.0, 1.0]
    view.CameraParallelProjection = 1
    pv.Render(view)  # the first render resets the camera to everything shown ...
    spheres.UpdatePipeline(times[-1])
    view.ResetCamera(*spheres.GetDataInformation().GetBounds())  # ... so frame the bed after it
    pv.Render(view)
    for name, source in opened.items():
        source.UpdatePipeline(times[-1])
        info = source.GetDataInformation()
        print(f"opened {name}: {info.GetNumberOfPoints()} points, {info.GetNumberOfCells()} cells "
              f"at t = {times[-1]:g} s ({len(times)} output times)" if name != "box" else
              f"opened {name}: {info.GetNumberOfPoints()} points, {info.GetNumberOfCells()} cells")
    spheres.UpdatePipeline(times[-1])
    print(f"opened spheres: {spheres.GetDataInformation().GetNumberOfPoints()} glyph points")
    if screenshot:
        pv.SaveScreenshot(screenshot, view, ImageResolution=list(size))
        print(f"wrote {screenshot}")
    return view


def main(argv=None):
    parser = argparse.ArgumentParser(description="Open a taichi_dem run folder in ParaView")
    parser.add_argument("run_folder", nargs="?", default=RUN_FOLDER)
    parser.add_argument("--screenshot", help="write a PNG of the last output time and exit")
    args = parser.parse_args(argv)
    if not args.run_folder or not os.path.isfile(os.path.join(args.run_folder, "particles.pvd")):
        sys.exit(f"give a run folder holding particles.pvd (got {args.run_folder!r})")
    view = open_run(args.run_folder, args.screenshot)
    if not args.screenshot:
        from paraview import simple as pv

        pv.Interact(view)


if __name__ == "__main__":
    main()
