"""What a run shows of its progress while it runs: a bar on a terminal (rich), and a
thermo-style log line every ``output.log_interval`` seconds of wall time.

A log line goes to run.log (the ``taichi_dem`` logger) always, and to stderr whenever
the bar is not shown (stderr is not a terminal: a batch job's log; or ``--no-progress``).
One line per interval, at the first launch boundary after it, one at the end of the
preparation and one at the end of the soak::

    soaking t=1.25 s, end=20 s, step=3075, steps_per_s=1234, kinetic_energy=1.234e-05 J, contacts=4512, bed_height=0.03123 m, measured_at=1.25 s, eta=192 s

``t`` and ``step`` are the simulated time and the step count now (preparing: the
settling time and steps so far), ``end`` the soak's end; ``steps_per_s`` the stepping
rate since the previous line; ``kinetic_energy``, ``contacts`` and ``bed_height`` the bed's measures
(guard.measure) at the last output time (``measured_at``), where the run already takes
them: no extra device work; ``eta`` the wall time left at the soak's mean rate so far
(``preparing``: none, settling ends when the bed is at rest).  ``parse_line`` reads a
line back.
"""
from __future__ import annotations

import logging
import re
import sys
import time as wallclock

log = logging.getLogger("taichi_dem")

# The fields of a line, in order, with their units.
FIELDS = (("t", "s"), ("end", "s"), ("step", ""), ("steps_per_s", ""), ("kinetic_energy", "J"), ("contacts", ""),
          ("bed_height", "m"), ("measured_at", "s"), ("eta", "s"))


def format_line(phase: str, values: dict) -> str:
    """One log line: the phase, then ``key=value [unit]`` fields (those not None),
    comma-separated."""
    parts = []
    for key, unit in FIELDS:
        value = values.get(key)
        if value is None:
            continue
        if isinstance(value, int):
            text = str(value)
        elif key in ("steps_per_s", "eta"):
            text = f"{value:.0f}"
        else:
            text = f"{value:.6g}"
        parts.append(f"{key}={text}{' ' + unit if unit else ''}")
    return f"{phase} " + ", ".join(parts)


def parse_line(line: str) -> tuple[str, dict]:
    """(phase, {key: number}) of a log line (a run.log line's time stamp and level
    may precede it); ValueError if it is none."""
    match = re.search(r"\b(preparing|soaking) (t=.*)$", line)
    if not match:
        raise ValueError(f"not a progress line: {line!r}")
    values = {}
    for part in match.group(2).split(", "):
        key, sep, text = part.partition("=")
        if not sep or key not in dict(FIELDS):
            raise ValueError(f"{part!r} is not a field of a progress line: {line!r}")
        values[key] = float(text.split()[0])
    return match.group(1), values


class RunProgress:
    """The bar and the log lines of one run.  ``bar``: None shows it where stderr is a
    terminal; ``interval``: wall seconds between log lines; ``clock`` the wall clock."""

    def __init__(self, end: float, interval: float, bar: bool | None = None, stream=None, clock=None):
        self.stream = stream if stream is not None else sys.stderr
        self.shows_bar = self.stream.isatty() if bar is None else bar
        self.end = end
        self.interval = interval
        self.clock = clock or wallclock.perf_counter
        self.phase = None
        self.measures: dict = {}
        self._bar = self._task = None
        self._soak_start = None  # (wall, t) when the soak's stepping began

    # ------------------------------------------------------------ phases
    def start(self, phase: str, t: float = 0.0, step: int = 0) -> None:
        """Begin ``preparing`` (settling: no known end) or ``soaking`` (to ``end``)."""
        now = self.clock()
        self.phase = phase
        self._last = (now, step)
        self._last_line = now
        if phase == "soaking":
            self._soak_start = (now, t)
        if self.shows_bar:
            self._start_bar(phase, t)

    def advanced(self, t: float, step: int) -> None:
        """At a launch boundary: the simulated time and step count reached."""
        if self._bar is not None:
            fields = {"t": t, "rate": self._rate(step, self.clock())}
            if self.phase == "soaking":
                self._bar.update(self._task, completed=t, **fields)
            else:
                self._bar.update(self._task, **fields)
        if self.clock() - self._last_line >= self.interval:
            self.emit(t, step)

    def measured(self, measures: dict, t: float) -> None:
        """The bed's measures at an output (or a settling check) at time ``t``."""
        self.measures = {"kinetic_energy": measures.get("kinetic_energy"), "contacts": measures.get("contact_count"),
                         "bed_height": measures.get("bed_height"), "measured_at": t}

    def finish(self, t: float, step: int) -> None:
        """The end of the phase: its last line."""
        self.emit(t, step)
        if self._bar is not None:  # a full bar (settling's end was not known before)
            total = self.end if self.phase == "soaking" else max(t, 1e-12)
            self._bar.update(self._task, total=total, completed=total, t=t)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None

    # ------------------------------------------------------------ lines
    def emit(self, t: float, step: int) -> None:
        now = self.clock()
        values = {"t": t, "step": int(step), "steps_per_s": self._rate(step, now), **self.measures}
        if self.phase == "soaking":
            values["end"] = self.end
            values["eta"] = self._eta(t, now)
        line = format_line(self.phase, values)
        self._last, self._last_line = (now, step), now
        log.info(line)
        if not self.shows_bar:
            print(line, file=self.stream, flush=True)

    def _rate(self, step: int, now: float) -> float:
        wall, steps = self._last
        return (step - steps) / max(now - wall, 1e-9)

    def _eta(self, t: float, now: float) -> float | None:
        wall0, t0 = self._soak_start
        if t <= t0:
            return None
        return max(0.0, (self.end - t) * (now - wall0) / (t - t0))

    def _start_bar(self, phase: str, t: float) -> None:
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

        if self._bar is None:
            self._bar = Progress(TextColumn("{task.description} t = {task.fields[t]:.3f} s"), BarColumn(),
                                 TextColumn("{task.fields[rate]:.0f} steps/s"), TimeRemainingColumn(),
                                 console=_console(self.stream), transient=False)
            self._bar.start()
        total = max(self.end, 1e-12) if phase == "soaking" else None
        self._task = self._bar.add_task(phase, total=total, t=t, rate=0.0, completed=t if total else 0)


def _console(stream):
    from rich.console import Console

    return Console(file=stream)
