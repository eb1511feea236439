"""``taichi-dem view RUN``: the bed in a VTK window, turned with the mouse, with a time
slider.  Needs a display; on a headless machine it says so and points to
``taichi-dem export-html`` (a browser viewer that works offline).

Mouse: left-drag rotates (trackball), wheel or right-drag zooms, middle- or
shift-drag pans.  Keys: left/right arrows step one frame, ``r`` resets the camera,
``q`` closes.  The scale bar is left out here: it would be wrong after a zoom.
"""
from __future__ import annotations

import os
import sys
from collections import OrderedDict
from pathlib import Path

from ..errors import UserError
from .snapshots import (SnapshotScene, open_run, _vtk, check_opengl, format_time,
                        load_snapshot)
from .animation import common_framing

WINDOW_SIZE = (1200, 900)
CACHE_FRAMES = 8


def has_display() -> bool:
    """Whether a window can be opened: on Linux and the BSDs, an X display is set."""
    if sys.platform.startswith(("win", "darwin")):
        return True
    return bool(os.environ.get("DISPLAY"))


def _window_and_interactor(vtk):
    """An on-screen window and its interactor; X11 classes on Linux, chosen explicitly
    because the package sets VTK's default window to EGL (offscreen) for the renders."""
    if sys.platform.startswith("linux"):
        from vtkmodules.vtkRenderingOpenGL2 import vtkXOpenGLRenderWindow
        from vtkmodules.vtkRenderingUI import vtkXRenderWindowInteractor

        return vtkXOpenGLRenderWindow(), vtkXRenderWindowInteractor()
    return vtk.vtkRenderWindow(), vtk.vtkRenderWindowInteractor()


class FrameCache:
    """The last few frames read, so that sliding back and forth does not re-read."""

    def __init__(self, run, size: int = CACHE_FRAMES):
        self.run, self.size, self.items = run, size, OrderedDict()

    def __getitem__(self, index: int) -> dict:
        if index in self.items:
            self.items.move_to_end(index)
        else:
            self.items[index] = load_snapshot(self.run, index)
            while len(self.items) > self.size:
                self.items.popitem(last=False)
        return self.items[index]


def open_view(run_folder, view: str = "iso", screenshot: str | Path | None = None,
              size: tuple[int, int] = WINDOW_SIZE) -> None:
    """Open the window on the last frame and run its event loop until it is closed.

    ``screenshot``: save the window to this PNG once it is drawn, then close (used by
    the tests under Xvfb)."""
    run = open_run(run_folder)
    frames = run.frames()
    if not frames:
        raise UserError(f"{run.path} lists no frames: nothing to show")
    if not has_display():
        raise UserError("no display to open a window on (DISPLAY is not set). On a headless "
                        f"machine run 'taichi-dem export-html {run.path}' and open the HTML file "
                        "in a browser, or 'taichi-dem render' for PNG pictures")
    vtk, _ = _vtk()
    window, interactor = _window_and_interactor(vtk)
    window.SetWindowName(f"taichi-dem view: {run.meta.get('case_name', run.path.name)}")
    scene = SnapshotScene(run.meta, size=size, view=view, render_window=window, show_scale_bar=False)
    interactor.SetRenderWindow(window)
    interactor.SetInteractorStyle(vtk.vtkInteractorStyleTrackballCamera())
    check_opengl(scene)

    cache = FrameCache(run)
    framing = common_framing(run, frames)
    state = {"index": len(frames) - 1}

    def show(index: int, reset_camera: bool = False) -> None:
        index = max(0, min(len(frames) - 1, index))
        state["index"] = index
        scene.show(cache[index], framing=framing, reset_camera=reset_camera,
                   label=f"frame {index + 1}/{len(frames)}")
        if slider is not None:
            slider.GetRepresentation().SetValue(index)
            slider.GetRepresentation().SetTitleText(format_time(frames[index][0]))
        window.Render()

    slider = None
    if len(frames) > 1:
        rep = vtk.vtkSliderRepresentation2D()
        rep.SetMinimumValue(0)
        rep.SetMaximumValue(len(frames) - 1)
        rep.SetValue(state["index"])
        rep.SetLabelFormat("%.0f")
        rep.GetPoint1Coordinate().SetCoordinateSystemToNormalizedDisplay()
        rep.GetPoint1Coordinate().SetValue(0.15, 0.07)
        rep.GetPoint2Coordinate().SetCoordinateSystemToNormalizedDisplay()
        rep.GetPoint2Coordinate().SetValue(0.85, 0.07)
        for prop in (rep.GetSliderProperty(), rep.GetTubeProperty(), rep.GetCapProperty()):
            prop.SetColor(0.35, 0.35, 0.35)
        rep.GetSelectedProperty().SetColor(0.0, 0.45, 0.70)
        rep.GetTitleProperty().SetColor(0.1, 0.1, 0.1)
        rep.GetLabelProperty().SetColor(0.1, 0.1, 0.1)
        slider = vtk.vtkSliderWidget()
        slider.SetInteractor(interactor)
        slider.SetRepresentation(rep)
        slider.SetAnimationModeToJump()

        def on_slide(widget, _event):
            index = int(round(widget.GetRepresentation().GetValue()))
            if index != state["index"]:
                show(index)

        slider.AddObserver("InteractionEvent", on_slide)

    def on_key(obj, _event):
        key = obj.GetKeySym()
        if key == "Right":
            show(state["index"] + 1)
        elif key == "Left":
            show(state["index"] - 1)
        elif key in ("r", "R"):
            show(state["index"], reset_camera=True)

    interactor.AddObserver("KeyPressEvent", on_key)
    interactor.Initialize()
    if slider is not None:
        slider.EnabledOn()
    show(state["index"], reset_camera=True)

    if screenshot is not None:
        def on_timer(_obj, _event):
            window.Render()
            scene_pixels = scene.capture()
            from .snapshots import save_png

            save_png(scene_pixels, screenshot)
            interactor.TerminateApp()

        interactor.AddObserver("TimerEvent", on_timer)
        interactor.CreateOneShotTimer(300)
    interactor.Start()
    window.Finalize()
