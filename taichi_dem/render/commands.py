"""Sub-commands ``render``, ``animate``, ``view``, ``export-html``, ``plot`` and
``gallery``.  Each is a thin layer over a library call of :mod:`taichi_dem.render`;
heavy imports (VTK, matplotlib) happen when a command runs, not at start-up, so
``taichi-dem --help`` stays fast.  A folder that is not a run folder is a UserError
raised by :class:`taichi_dem.io.run_folder.RunFolder`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from .. import arguments
from ..errors import UserError

VIEW_CHOICES = ("front", "iso", "cutaway")


def _say(paths) -> None:
    for p in paths:
        print(p)


def cmd_render(args) -> int:
    from ..io.run_folder import RunFolder
    from . import snapshots
    from .animation import render_frames

    run = RunFolder(args.run)
    size = args.size
    if args.all:
        _say(render_frames(run, out_dir=args.out, view=args.view or "iso", size=size))
    elif args.frame is not None or args.time is not None:
        index = args.frame if args.frame is not None else run.frame_at_time(args.time)
        _say([snapshots.render_frame(run, index, out_path=args.out, view=args.view or "iso", size=size)])
    else:
        if args.out is not None:
            raise UserError("--out goes with --frame, --time or --all; the initial/final pair "
                            "is written to the run folder's images/")
        _say(snapshots.render_defaults(run, size=size, view=args.view or "front"))
    return 0


def cmd_animate(args) -> int:
    from .animation import animate

    paths = animate(args.run, gif=args.gif or not args.mp4, mp4=args.mp4, fps=args.fps,
                    view=args.view, size=args.size, every=args.every)
    movies = [p for p in paths if p.suffix in (".gif", ".mp4")]
    print(f"{len(paths) - len(movies)} frames in {paths[0].parent}")
    _say(movies)
    return 0


def cmd_view(args) -> int:
    from .interactive import open_view

    open_view(args.run, view=args.view, screenshot=args.screenshot)
    return 0


def cmd_export_html(args) -> int:
    from .html_export import export_html

    _say([export_html(args.run, out=args.out, max_frames=args.max_frames)])
    return 0


def cmd_plot(args) -> int:
    from .plots import plot_run

    paths = plot_run(args.run)
    if not paths:
        print(f"no chart made: {args.run} has no indices.csv or diagnostics.csv with values")
    _say(paths)
    return 0


def cmd_gallery(args) -> int:
    from .gallery import render_gallery

    _say(render_gallery(args.runs, args.out, size=args.size, view=args.view))
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "render", help="render snapshots of a run to PNG (offscreen)",
        description="Render spheres at their true radii, coloured by species, to PNG in the "
                    "run folder's images/. Without --time/--frame/--all: the initial and the "
                    "final bed and the two side by side.")
    p.add_argument("run", type=Path, help="run folder written by 'taichi-dem run'")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--time", type=arguments.non_negative_real,
                       help="render the frame nearest this simulated time (s)")
    which.add_argument("--frame", type=arguments.integer, help="render frame N (negative counts from the end)")
    which.add_argument("--all", action="store_true", help="render every frame (images/animation/)")
    p.add_argument("--view", choices=VIEW_CHOICES, default=None,
                   help="camera: front (x-z plane), iso, cutaway (iso with a quarter removed); "
                        "default iso for single frames, front for the initial/final pair")
    p.add_argument("--size", default="1600x1200", type=arguments.picture_size,
                   help="picture size WIDTHxHEIGHT (default 1600x1200)")
    p.add_argument("--out", type=arguments.output_path, default=None,
                   help="output PNG (one frame) or folder (--all); default in the run folder")
    p.set_defaults(func=cmd_render)

    p = subparsers.add_parser(
        "animate", help="PNG frames and a GIF (or MP4) of a run",
        description="Render every frame to images/animation/ and join them into "
                    "images/animation.gif (default) or images/animation.mp4 (--mp4, needs imageio-ffmpeg).")
    p.add_argument("run", type=Path, help="run folder")
    p.add_argument("--gif", action="store_true", help="write a GIF (the default when --mp4 is not given)")
    p.add_argument("--mp4", action="store_true", help="write an MP4 (needs imageio and imageio-ffmpeg)")
    p.add_argument("--fps", type=arguments.positive_real, default=4.0, help="frames per second (default 4)")
    p.add_argument("--every", type=arguments.positive_int, default=1, help="use every N-th frame (default 1)")
    p.add_argument("--view", choices=VIEW_CHOICES, default="iso")
    p.add_argument("--size", default="800x600", type=arguments.picture_size,
                   help="picture size WIDTHxHEIGHT (default 800x600)")
    p.set_defaults(func=cmd_animate)

    p = subparsers.add_parser(
        "view", help="turn the bed around in a window, with a time slider (needs a display)",
        description="Open a VTK window: drag to rotate, wheel to zoom, the slider or the "
                    "arrow keys to step through time. Without a display use 'taichi-dem export-html'.")
    p.add_argument("run", type=Path, help="run folder")
    p.add_argument("--view", choices=VIEW_CHOICES, default="iso", help="starting camera")
    p.add_argument("--screenshot", type=arguments.output_file, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_view)

    p = subparsers.add_parser(
        "export-html", help="write a self-contained HTML viewer of a run (no network needed)",
        description="One HTML file that a browser opens offline: drag to rotate, wheel to zoom, "
                    "a slider to step through time; spheres at their true radii (WebGL).")
    p.add_argument("run", type=Path, help="run folder")
    p.add_argument("--out", type=arguments.output_file, default=None, help="output file (default RUN/view.html)")
    p.add_argument("--max-frames", type=arguments.positive_int, default=60,
                   help="keep at most this many frames, evenly spaced (default 60)")
    p.set_defaults(func=cmd_export_html)

    p = subparsers.add_parser(
        "plot", help="charts of a run's indices and diagnostics against time",
        description="Write plots/indices.png (S, M1, M2, vbar_p), plots/bed.png and "
                    "plots/diagnostics.png in the run folder; missing tables or columns are skipped.")
    p.add_argument("run", type=Path, help="run folder")
    p.set_defaults(func=cmd_plot)

    p = subparsers.add_parser(
        "gallery", help="render initial and swollen beds of runs into the renders/ gallery",
        description="For each run folder write <case>_initial.png, <case>_swollen.png and "
                    "<case>_initial_swollen.png (front view, 800x600) into --out.")
    p.add_argument("runs", type=Path, nargs="+", help="run folders")
    p.add_argument("--out", type=arguments.output_folder, default=Path("renders"),
                   help="gallery folder (default renders/)")
    p.add_argument("--size", default="800x600", type=arguments.picture_size,
                   help="picture size WIDTHxHEIGHT (default 800x600)")
    p.add_argument("--view", choices=VIEW_CHOICES, default="front")
    p.set_defaults(func=cmd_gallery)
