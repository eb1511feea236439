"""A run's default renders and plots, drawn on both cores.

``Drawer`` starts a second process when the run starts; it imports the drawing
libraries (VTK, matplotlib) while the bed is prepared and soaked, at the lowest
priority (nice 19), so that it takes only what the soak leaves of the cores (all of
them on a team of workers, step.py, whose barriers wait for a worker the system has
preempted), and at the end it draws its share (the renders and one chart) while this
process draws the other charts.  A failure in either is a warning, never fatal: the
run is complete by then.  Where the second process cannot start or dies, this process
draws everything itself.
"""
from __future__ import annotations

import concurrent.futures
import multiprocessing
import sys
from pathlib import Path


def _import_drawing() -> None:
    """Runs in the second process while the soak runs: the imports a drawing needs
    (the render and plot modules import VTK and matplotlib on first use)."""
    import os

    if hasattr(os, "nice"):
        os.nice(19)
    os.environ.setdefault("LP_NUM_THREADS", "1")  # Mesa's software renderer: one core each
    from . import figure_files, plots, snapshots  # noqa: F401

    snapshots._vtk()
    figure_files.pyplot()


def _render_defaults(out: str) -> None:
    from .snapshots import render_defaults

    render_defaults(Path(out))


def _plot_run(out: str, charts: tuple[str, ...]) -> None:
    from .plots import plot_run

    plot_run(Path(out), charts)


def _draw_share(share: tuple, out: str) -> None:
    """Draw one process's share: its (job, arguments) in order, each failure a warning."""
    for job, arguments in share:
        try:
            job(out, *arguments)
        except Exception as exc:  # drawing must not lose a finished run
            _warn(job.__name__.strip("_"), exc)


def _warn(name: str, exc: BaseException) -> None:
    print(f"taichi-dem: warning: {name} failed: {exc}", file=sys.stderr)


class Drawer:
    """The renders (when ``renders``) and plots (when ``plots``) of one run folder.

    With a second process the work is split in two shares of about equal time: the
    second process draws the renders and the diagnostics chart, this one the
    indices and bed charts (timed in docs/visualisation.md)."""

    def __init__(self, renders: bool, plots: bool, second_process: bool = True):
        there = ([(_render_defaults, ())] if renders else []) + ([(_plot_run, (("diagnostics",),))] if plots else [])
        here = [(_plot_run, (("indices", "bed"),))] if plots else []
        self.shares = [tuple(there), tuple(here)]
        self.pool = None
        if second_process and there and here:
            try:
                self.pool = concurrent.futures.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
                self.pool.submit(_import_drawing)
            except (OSError, RuntimeError) as exc:
                _warn("starting the drawing process", exc)
                self.pool = None

    def draw(self, out: Path) -> None:
        """Draw both shares into ``out``: the first in the second process, the other
        here; without a second process (or when it dies), both here."""
        there, here = self.shares
        remote = None
        if self.pool is not None:  # started only when both shares have work
            try:
                remote = self.pool.submit(_draw_share, there, str(out))
            except RuntimeError:  # the pool broke (its process died): draw here instead
                remote = None
        if remote is None:
            _draw_share(there, str(out))
        _draw_share(here, str(out))
        if remote is not None:
            try:
                remote.result()
            except concurrent.futures.process.BrokenProcessPool:
                _draw_share(there, str(out))
            except Exception as exc:
                _warn("drawing", exc)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
