"""Triggers and samples: when, in simulated time, an operation (a writer or a check)
acts, and what it is handed then.

A trigger answers two questions: at which times up to the end does it fire
(``times``), and does it fire at a given time (``fires``).  The Simulation advances
to the next time any operation's trigger fires, takes one ``Sample`` of the bed, and
hands it to each operation that fires then (simulation.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

TIME_TOLERANCE = 1e-9  # relative: times this close are the same output time


@dataclass(frozen=True)
class Every:
    """Fires at t = 0, interval, 2 interval, ... up to and including ``end``."""
    interval: float

    def times(self, end: float) -> list[float]:
        count = int(math.floor(end / self.interval + TIME_TOLERANCE))
        out = [k * self.interval for k in range(count + 1)]
        if end - out[-1] > TIME_TOLERANCE * max(1.0, end):
            out.append(end)
        return out

    def fires(self, t: float, end: float) -> bool:
        multiple = t / self.interval
        scale = max(1.0, abs(t))
        return (abs(multiple - round(multiple)) * self.interval <= TIME_TOLERANCE * scale
                or abs(t - end) <= TIME_TOLERANCE * max(1.0, end))


def merged_times(triggers, end: float) -> list[float]:
    """Every time up to ``end`` at which one of the triggers fires, in order."""
    times = sorted(t for trigger in triggers for t in trigger.times(end))
    out: list[float] = []
    for t in times:
        if not out or t - out[-1] > TIME_TOLERANCE * max(1.0, end):
            out.append(t)
    return out


def steps_between(t_from: float, t_to: float, dt: float) -> int:
    """Whole steps of dt closest to covering t_from -> t_to (at least one)."""
    return max(1, int(round((t_to - t_from) / dt)))


@dataclass
class Sample:
    """The bed at one output time, taken once and shared by every operation firing
    then: soaking time, steps, dt, the snapshot (state.py), the overlapping pairs and
    the bed's measures (guard.measure).

    ``time`` is the simulated time the steps reached (whole steps of dt: 0.499824 s
    where dt does not divide the interval); ``output_time`` is the trigger's time it
    stands for (0.5 s), the one the tables and the series are indexed by (default:
    ``time``)."""
    time: float
    step: int
    dt: float
    snapshot: dict
    contacts: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    measures: dict = field(default_factory=dict)
    output_time: float | None = None

    def __post_init__(self):
        if self.output_time is None:
            self.output_time = self.time

    def row(self) -> dict:
        """The table row of this sample: t (the output time), t_simulated, step, dt
        and the measures."""
        return {"t": self.output_time, "t_simulated": self.time, "step": self.step, "dt": self.dt,
                **self.measures}
