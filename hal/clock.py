"""Clocks the HAL owns. Skills read time only from here, so a simulated run can go faster than real
time and a replayed one is reproducible."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Seconds since an arbitrary start."""

    def sleep_until(self, t: float) -> None:
        """Return once the clock reads at least `t` (a simulated clock simply advances)."""


class SimClock:
    """Simulated time: `sleep_until` advances it at once, stepping the world through `advance`."""

    def __init__(self, start: float = 0.0, advance: Callable[[float], None] | None = None):
        self._t = start
        self._advance = advance
        self._wall_start: float | None = None

    def pace_to_wall(self) -> None:
        """From now on, also wait in real time: the simulation runs no faster than the wall clock."""
        self._wall_start = time.monotonic() - self._t

    def now(self) -> float:
        return self._t

    def sleep_until(self, t: float) -> None:
        if t <= self._t:
            return
        if self._advance is not None:
            self._advance(t)
        self._t = t
        if self._wall_start is not None:
            delay = self._wall_start + t - time.monotonic()
            if delay > 0:
                time.sleep(delay)


class WallClock:
    """Real time from the monotonic clock; used on the robot and for `--realtime` runs."""

    def __init__(self) -> None:
        self._start = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._start

    def sleep_until(self, t: float) -> None:
        delay = t - self.now()
        if delay > 0:
            time.sleep(delay)
