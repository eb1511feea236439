"""Animations of a run: one PNG per frame, and a GIF (Pillow) or an MP4 (imageio with
imageio-ffmpeg, when installed).  Every picture carries the simulated time.

All frames are framed alike (the box and the spheres of the first, the first soaking
and the last frame), so the bed does not jump as it swells.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..errors import UserError
from .snapshots import (SnapshotScene, check_opengl, frame_bounds, initial_index,
                        load_snapshot, save_png, open_run)

log = logging.getLogger(__name__)


def common_framing(run, frames):
    """Framing that holds the first, the first soaking and the last frame."""
    picks = sorted({0, initial_index(frames), len(frames) - 1})
    return frame_bounds([load_snapshot(run, k) for k in picks], run.meta.get("box"))


def render_frames(run_folder, out_dir: str | Path | None = None, view: str = "iso",
                  size: tuple[int, int] = (800, 600), every: int = 1, on_frame=None) -> list[Path]:
    """Render every ``every``-th frame to ``out_dir/frame_NNNNNN.png`` (default
    ``images/animation/`` in the run folder).  ``on_frame(pixels, t)`` is called with
    each picture.  Returns the PNG paths."""
    run = open_run(run_folder)
    frames = run.frames()
    if not frames:
        raise UserError(f"{run.path} lists no frames: nothing to render")
    if every < 1:
        raise UserError(f"--every must be 1 or more, not {every}")
    out_dir = Path(out_dir) if out_dir is not None else run.images_dir() / "animation"
    out_dir.mkdir(parents=True, exist_ok=True)
    framing = common_framing(run, frames)
    scene = SnapshotScene(run.meta, size=size, view=view)
    check_opengl(scene)
    paths = []
    for k in range(0, len(frames), every):
        snap = load_snapshot(run, k)
        scene.show(snap, framing=framing)
        pixels = scene.capture()
        paths.append(save_png(pixels, out_dir / f"frame_{k:06d}.png"))
        if on_frame is not None:
            on_frame(pixels, snap["t"])
    scene.close()
    return paths


def write_gif(pictures: list[np.ndarray], path: str | Path, fps: float = 4.0) -> Path:
    """A looping GIF of (H, W, 3) uint8 pictures, through Pillow."""
    from PIL import Image

    if not pictures:
        raise UserError("no picture to put in the GIF")
    if fps <= 0:
        raise UserError(f"--fps must be positive, not {fps}")
    images = [Image.fromarray(p).quantize(colors=255, method=Image.Quantize.MEDIANCUT) for p in pictures]
    path = Path(path)
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)),
                   loop=0, optimize=False)
    return path


def write_mp4(pictures: list[np.ndarray], path: str | Path, fps: float = 4.0) -> Path:
    """An H.264 MP4 through imageio and imageio-ffmpeg (pip install imageio[ffmpeg])."""
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401  (the ffmpeg binary ships in this wheel)
    except ImportError:
        raise UserError("MP4 needs imageio and imageio-ffmpeg: pip install 'imageio[ffmpeg]'; "
                        "or use --gif") from None
    path = Path(path)
    # H.264 wants even sizes; the picture size is the user's, so pad by one pixel if odd.
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=2) as writer:
        for p in pictures:
            h, w = p.shape[:2]
            if h % 2 or w % 2:
                p = np.pad(p, ((0, h % 2), (0, w % 2), (0, 0)), constant_values=255)
            writer.append_data(p)
    return path


def animate(run_folder, gif: bool = True, mp4: bool = False, fps: float = 4.0, view: str = "iso",
            size: tuple[int, int] = (800, 600), every: int = 1) -> list[Path]:
    """PNG frames in ``images/animation/`` plus ``images/animation.gif`` and/or
    ``images/animation.mp4``.  Returns every path written."""
    run = open_run(run_folder)
    if fps <= 0:
        raise UserError(f"--fps must be positive, not {fps}")
    pictures: list[np.ndarray] = []
    paths = render_frames(run, view=view, size=size, every=every,
                          on_frame=(lambda p, t: pictures.append(p)) if (gif or mp4) else None)
    if gif:
        paths.append(write_gif(pictures, run.images_dir() / "animation.gif", fps=fps))
    if mp4:
        paths.append(write_mp4(pictures, run.images_dir() / "animation.mp4", fps=fps))
    return paths
