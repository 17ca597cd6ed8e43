"""The HAL container a mission runs against: a clock plus the devices a backend provides."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .clock import Clock, SimClock


@dataclass
class Hal:
    """A backend's devices by name (`drive`, `sonars`, ...) and the clock they all share.

    `stop_all` is what the engine calls on every exit path: each device that can stop is told to,
    even when another one's stop raised.
    """

    clock: Clock
    devices: dict[str, Any] = field(default_factory=dict)
    name: str = "hal"
    world: Any = None  # the simulated world behind a sim backend: truth for scoring and tests, never for skills

    def health(self) -> str | None:
        """Why the backend cannot go on (the board is gone, its readings are stale), or None; the
        engine ends the run with a fault on a reason."""
        return None

    def waiting(self) -> str | None:
        """Why the backend has no readings just now but expects them back (a link reconnecting), or
        None; the engine skips ticks meanwhile, with the actuators stopped."""
        return None

    def stats(self) -> dict[str, Any]:
        """Figures of the link to the robot for the run's summary (frames, corrupt frames, ...)."""
        return {}

    def stop_all(self) -> list[str]:
        """Tell every device to stop; returns what went wrong on the way (one line per device)."""
        return _call_each(self.devices, "stop")

    def close(self) -> list[str]:
        """Stop everything, close every device, then the link to the robot; returns what went wrong."""
        try:
            return self.stop_all() + _call_each(self.devices, "close")
        finally:
            self.disconnect()

    def disconnect(self) -> None:
        """Close the link to the robot (a port, a ROS node), if the backend has one."""


def _call_each(devices: dict[str, Any], method: str) -> list[str]:
    problems = []
    for name, device in devices.items():
        call = getattr(device, method, None)
        if callable(call):
            try:
                call()
            except Exception as exc:  # one device's failure must not keep the others running
                problems.append(f"{name}.{method}: {type(exc).__name__}: {exc}")
    return problems


def clock_only_hal(realtime: bool = False) -> Hal:
    """A backend with a clock and no devices: enough for missions made only of built-in leaves."""
    from .clock import WallClock

    return Hal(WallClock() if realtime else SimClock(), name="clock")
