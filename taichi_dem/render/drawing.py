"""A run's default renders and plots, drawn on both cores.

``Drawer`` starts a second process when the run starts; it imports the drawing
libraries (VTK, matplotlib) while the bed is prepared and soaked, at the lowest
priority (nice 19), so that it takes only what the soak leaves of the cores (all of
them on a team of workers, step.py, whose barriers wait for a worker the system has
preempted), and at the end it draws its share (the renders and one chart) while this
process draws the other charts.  A failure in either is a warning, never fatal: the
run is complete by then.  Where the second process cannot start or dies, this process
draws everything itself.

The second process draws only once it has its imports, which it gets from the cores
the run leaves idle.  Where it still has not when this process has drawn its own
share, the cores are busy with other work, beside which a process at nice 19 draws
slowly: this process stops it and draws that share too, at once where the run gave it
several times what its imports cost (STARVED_AFTER_S), else after waiting about that
cost (IMPORTS_WAIT_S) for a short run's imports to end.  A process that has seen its
second process starve starts no other (a run server's later runs, batch/task.py, on a
host that other work keeps busy), and a batch whose runs fill the cores does not start
one at all: its worker draws each run in one process (``draw_in_worker``).
"""
from __future__ import annotations

import concurrent.futures
import multiprocessing
import sys
import time
from pathlib import Path

# How long this process waits for the second process to finish its imports before
# drawing that share itself: about what the imports cost here (VTK and matplotlib,
# 1.9 s on the 2-core machine of BENCHMARKS.md), so that waiting never costs much more
# than not waiting.
IMPORTS_WAIT_S = 2.0
# A second process still importing this long after it started had several times what
# its imports cost and did not get it: the cores are busy, and waiting is lost time.
STARVED_AFTER_S = 4 * IMPORTS_WAIT_S


def _import_drawing() -> None:
    """Runs in the second process while the soak runs: the imports a drawing needs
    (the render and plot modules import VTK and matplotlib on first use)."""
    import os

    if hasattr(os, "nice"):
        os.nice(19)
    render_on_one_thread()
    from . import figure_files, plots, snapshots  # noqa: F401

    snapshots._vtk()
    figure_files.pyplot()


def render_on_one_thread() -> None:
    """Mesa's software renderer on one thread in this process (unless set already):
    a drawing shares the machine with a soak or with other runs."""
    import os

    os.environ.setdefault("LP_NUM_THREADS", "1")


def _render_defaults(out: str) -> None:
    from .snapshots import render_defaults

    render_defaults(Path(out))


def _plot_run(out: str, charts: tuple[str, ...]) -> None:
    from .plots import plot_run

    plot_run(Path(out), charts)


def _draw_share(share: tuple, out: str, messages=None) -> None:
    """Draw one process's share: its (job, arguments) in order, each failure a warning
    (on ``messages``, default stderr)."""
    for job, arguments in share:
        try:
            job(out, *arguments)
        except Exception as exc:  # drawing must not lose a finished run
            _warn(job.__name__.strip("_"), exc, messages)


def _warn(name: str, exc: BaseException, messages=None) -> None:
    print(f"taichi-dem: warning: {name} failed: {exc}", file=messages or sys.stderr, flush=True)


class Drawer:
    """The renders (when ``renders``) and plots (when ``plots``) of one run folder.

    With a second process the work is split in two shares of about equal time: the
    second process draws the renders and the diagnostics chart, this one the
    indices and bed charts (timed in docs/visualisation.md)."""

    # Set when a second process of this process was found starved (draw): from then
    # on this process draws alone, as the cores it would run on are busy.
    starved_here = False

    def __init__(self, renders: bool, plots: bool, second_process: bool = True, prepare=_import_drawing,
                 messages=None):
        """``prepare``: what the second process runs first (its imports; a test may
        give another picklable callable); ``messages``: the stream this process
        writes its warnings to (default stderr)."""
        self.messages = messages
        there = ([(_render_defaults, ())] if renders else []) + ([(_plot_run, (("diagnostics",),))] if plots else [])
        here = [(_plot_run, (("indices", "bed"),))] if plots else []
        self.shares = [tuple(there), tuple(here)]
        self.pool = None
        self.imported = None  # the second process's imports (a future)
        self.started = time.monotonic()
        if second_process and there and here and not Drawer.starved_here:
            try:
                self.pool = concurrent.futures.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
                self.imported = self.pool.submit(prepare)
            except (OSError, RuntimeError) as exc:
                _warn("starting the drawing process", exc, messages)
                self.pool = None
        self.drew_on = None  # after draw: how many processes drew (1 or 2)

    def draw(self, out: Path) -> None:
        """Draw both shares into ``out``: the first in the second process once it has
        its imports (now, or after this process has drawn the other share), the other
        here; without a second process, when it never got its imports, or when it
        dies, both here."""
        there, here = self.shares
        remote = self._hand_over(there, out)
        _draw_share(here, str(out), self.messages)
        if remote is None and self.pool is not None:
            if time.monotonic() - self.started < STARVED_AFTER_S:  # a short run: its imports may be nearly done
                concurrent.futures.wait([self.imported], timeout=IMPORTS_WAIT_S)
            remote = self._hand_over(there, out)
            if remote is None and not self.imported.done():  # starved (not dead)
                Drawer.starved_here = True
        if remote is None:
            self._stop()  # the cores are busy with other work: this process draws faster
            _draw_share(there, str(out), self.messages)
        self.drew_on = 1 if remote is None else 2
        if remote is not None:
            try:
                remote.result()
            except concurrent.futures.process.BrokenProcessPool:
                self.drew_on = 1
                _draw_share(there, str(out), self.messages)
            except Exception as exc:
                _warn("drawing", exc, self.messages)

    def _hand_over(self, share: tuple, out: Path):
        """The future of ``share`` drawn by the second process, or None where it has
        not finished its imports (or has died)."""
        if self.pool is None or not self.imported.done():
            return None
        try:
            return self.pool.submit(_draw_share, share, str(out))
        except RuntimeError:  # the pool broke (its process died): draw here instead
            return None

    def _stop(self) -> None:
        """End the second process now, even mid-import, and wait until it has ended.
        (The executor has no public way to end a busy process before Python 3.14's
        ``terminate_workers``; its ``_processes`` are multiprocessing processes.)"""
        if self.pool is None:
            return
        processes = list((getattr(self.pool, "_processes", None) or {}).values())
        for process in processes:
            process.terminate()
        self.close()  # the executor sees the ended process and breaks the pool
        for process in processes:
            process.join()

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc) -> None:
        if exc_type is not None:  # the run failed or was stopped: no drawing will come
            self._stop()
        self.close()
