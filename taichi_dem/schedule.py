"""Triggers for writers and checks: when, in simulated time, a thing happens."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Every:
    """Fires at t = 0, interval, 2 interval, ... up to and including ``end``."""
    interval: float

    def times(self, end: float) -> list[float]:
        count = int(math.floor(end / self.interval + 1e-9))
        out = [k * self.interval for k in range(count + 1)]
        if end - out[-1] > 1e-9 * max(1.0, end):
            out.append(end)
        return out


def steps_between(t_from: float, t_to: float, dt: float) -> int:
    """Whole steps of dt closest to covering t_from -> t_to (at least one)."""
    return max(1, int(round((t_to - t_from) / dt)))
