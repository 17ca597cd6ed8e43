"""Freshness of a backend's readings: a reading older than the profile's bound, or one whose source
clock stopped advancing, is a fault that stops the actuators and ends the run."""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass
from typing import Any


class HalFault(RuntimeError):
    """A backend's readings cannot be trusted (stale, stuck, never decoded, or the link is gone)."""


@dataclass
class _Source:
    """One stream of readings: when its newest reading came and when its own clock last advanced."""

    since: float  # when the watch began to expect readings (HAL clock, s)
    arrived: float = -math.inf  # HAL clock time of the newest reading
    stamp: float | None = None  # the source's own clock in the newest reading (s), when it has one
    advanced: float = -math.inf  # HAL clock time at which that stamp last moved on
    count: int = 0
    worst_gap_s: float = 0.0  # the longest wait between two readings, for the run's summary


class FreshnessWatch:
    """Tracks reading streams by name; `check(now)` names the first one past `max_age_s` (thread safe).

    Feed it with `seen(name, now, stamp)` whenever a reading arrives; `stamp` is the source's own clock
    (the board's milliseconds, a ROS header), which must advance for the stream to count as live."""

    def __init__(self, max_age_s: float, describe: str = "the robot"):
        if not max_age_s > 0:
            raise ValueError("the freshness bound must be positive")
        self.max_age_s = max_age_s
        self.describe = describe
        self._sources: dict[str, _Source] = {}
        self._bounds: dict[str, float] = {}
        self._lock = threading.Lock()

    def expect(self, name: str, now: float, max_age_s: float | None = None) -> None:
        """From `now` on, a reading of `name` must come within its bound (the watch's, or `max_age_s`)."""
        with self._lock:
            self._sources[name] = _Source(since=now)
            if max_age_s is not None:
                self._bounds[name] = max_age_s

    def restart(self, now: float) -> None:
        """Expect every stream afresh from `now` (after a reconnection): old readings no longer count."""
        with self._lock:
            for name in self._sources:
                self._sources[name] = _Source(since=now)

    def seen(self, name: str, now: float, stamp: float | None = None) -> None:
        with self._lock:
            src = self._sources.get(name)
            if src is None:
                src = self._sources[name] = _Source(since=now)
            if src.count:  # between two readings (the wait for the first one is the check's business)
                src.worst_gap_s = max(src.worst_gap_s, now - src.arrived)
            if stamp is None or src.stamp is None or stamp != src.stamp:
                src.advanced = now
            src.arrived, src.stamp = now, stamp
            src.count += 1

    def check(self, now: float) -> str | None:
        """Why the readings can no longer be trusted at `now`, in one line, or None while all are fresh."""
        with self._lock:
            for name, src in self._sources.items():
                bound = self._bounds.get(name, self.max_age_s)
                if src.count == 0:
                    waited = now - src.since
                    if waited > bound:
                        return f"no {name} from {self.describe} in {waited:.2f} s (bound {bound:g} s)"
                    continue
                age = now - src.arrived
                if age > bound:
                    return (
                        f"stale {name}: the newest reading from {self.describe} is {age:.2f} s old (bound {bound:g} s)"
                    )
                still = now - src.advanced
                if still > bound:
                    return (
                        f"stuck {name}: {self.describe}'s clock has not advanced for {still:.2f} s "
                        f"(bound {bound:g} s; it reads {src.stamp:g} s)"
                    )
        return None

    def stats(self) -> dict[str, dict[str, float]]:
        """Per stream: readings seen and the longest gap between two (s)."""
        with self._lock:
            return {n: {"readings": s.count, "worst_gap_s": round(s.worst_gap_s, 3)} for n, s in self._sources.items()}


def guard_reads(devices: dict[str, Any], clock: Any, bounds: Any) -> None:
    """Make every device's `read` raise HalFault when its reading is older than the profile's
    `freshness` bounds at `clock`. A camera's None (no new frame) is not a reading and passes."""
    for name, device in devices.items():
        read = getattr(device, "read", None)
        if not callable(read):
            continue
        bound = bounds.camera_max_age_s if name == "camera" else bounds.max_age_s

        @functools.wraps(read)
        def fresh_read(*args: Any, _read=read, _name=name, _bound=bound, **kwargs: Any) -> Any:
            reading = _read(*args, **kwargs)
            t = getattr(reading, "t", None)
            if t is not None:
                age = clock.now() - t
                if age > _bound:
                    raise HalFault(f"stale {_name}: a reading {age:.2f} s old was read (bound {_bound:g} s)")
            return reading

        device.read = fresh_read
