"""A run's default renders and plots, drawn on both cores.

``Drawer`` starts a second process when the run starts; it imports the drawing
libraries (VTK, matplotlib) while the bed is prepared and soaked, at the lowest
priority (nice 19), so that it takes only what the soak leaves of the cores (all of
them on a team of workers, step.py, whose barriers wait for a worker the system has
preempted), and at the end it draws the renders while this process draws the plots.
A failure in either is a warning, never fatal: the run is complete by then. Where the second process cannot start or dies, this process draws
everything itself.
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


def _plot_run(out: str) -> None:
    from .plots import plot_run

    plot_run(Path(out))


def _warn(name: str, exc: BaseException) -> None:
    print(f"taichi-dem: warning: {name} failed: {exc}", file=sys.stderr)


class Drawer:
    """The renders (when ``renders``) and plots (when ``plots``) of one run folder."""

    def __init__(self, renders: bool, plots: bool, second_process: bool = True):
        self.jobs = [job for job, wanted in ((_render_defaults, renders), (_plot_run, plots)) if wanted]
        self.pool = None
        if second_process and len(self.jobs) > 1:
            try:
                self.pool = concurrent.futures.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
                self.pool.submit(_import_drawing)
            except (OSError, RuntimeError) as exc:
                _warn("starting the drawing process", exc)
                self.pool = None

    def draw(self, out: Path) -> None:
        """Draw every job into ``out``: the first in the second process, the others here."""
        remote = None
        local = list(self.jobs)
        if self.pool is not None and local:
            job = local.pop(0)
            try:
                remote = (job, self.pool.submit(job, str(out)))
            except RuntimeError:  # the pool broke (its process died): draw here instead
                local.insert(0, job)
        for job in local:
            self._here(job, out)
        if remote is not None:
            job, future = remote
            try:
                future.result()
            except concurrent.futures.process.BrokenProcessPool:
                self._here(job, out)
            except Exception as exc:
                _warn(job.__name__.strip("_"), exc)

    def _here(self, job, out: Path) -> None:
        try:
            job(str(out))
        except Exception as exc:  # drawing must not lose a finished run
            _warn(job.__name__.strip("_"), exc)

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
