"""The HAL container a mission runs against: a clock plus the devices a backend provides."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .clock import Clock, SimClock


@dataclass
class Hal:
    """A backend's devices by name (`drive`, `sonars`, ...) and the clock they all share.

    `stop_all` is what the engine calls on every exit path: each device that can stop, stops.
    """

    clock: Clock
    devices: dict[str, Any] = field(default_factory=dict)
    name: str = "hal"
    world: Any = None  # the simulated world behind a sim backend: truth for scoring and tests, never for skills

    def health(self) -> str | None:
        """Why the backend cannot go on (the board is gone), or None; the engine stops on a reason."""
        return None

    def stats(self) -> dict[str, Any]:
        """Figures of the link to the robot for the run's summary (frames, corrupt frames, ...)."""
        return {}

    def stop_all(self) -> None:
        for device in self.devices.values():
            stop = getattr(device, "stop", None)
            if callable(stop):
                stop()

    def close(self) -> None:
        self.stop_all()
        for device in self.devices.values():
            close = getattr(device, "close", None)
            if callable(close):
                close()


def clock_only_hal(realtime: bool = False) -> Hal:
    """A backend with a clock and no devices: enough for missions made only of built-in leaves."""
    from .clock import WallClock

    return Hal(WallClock() if realtime else SimClock(), name="clock")
