"""The replay backend: a recorded run's sensor readings played back, open loop.

Every reading a skill took was recorded with its time (`/hal/<device>`, see `hal.recording`); here
each device answers a read at clock time t with the newest recorded reading at or before t, and the
camera with the recorded frame of the same moment (`/camera/frames`, recorded with
`--record-frames`; without them the 1 Hz JPEGs of `/camera/image` stand in, and the vision sees less).
Commands go nowhere: the recording already holds what they did. The clock is simulated, so a
replay runs as fast as the mission can think. `shelterbot replay` then diffs the new trace against
the recorded one: the first tick where a decision differs.
"""

from __future__ import annotations

import bisect
import math
from typing import Any

from ..common.errors import UserError
from ..engine.trace import TraceData
from .base import Hal
from .clock import SimClock
from .interfaces import ArmState, BumperReading, CameraFrame, EncoderReading, HopperState, SonarReading
from .profiles import RobotProfile
from .recording import decode_jpeg_image, decode_lossless_frame

_READINGS = {
    "encoders": EncoderReading,
    "sonars": SonarReading,
    "bumpers": BumperReading,
    "arm": ArmState,
    "hopper": HopperState,
}


class _Recorded:
    """The newest recorded message at or before the clock's time."""

    def __init__(self, clock: SimClock, rows: list[tuple[float, Any]]):
        self.clock = clock
        self.times = [t for t, _ in rows]
        self.rows = rows

    def latest(self) -> Any | None:
        i = bisect.bisect_right(self.times, self.clock.now() + 1e-9) - 1
        return self.rows[i][1] if i >= 0 else (self.rows[0][1] if self.rows else None)


def _reading(cls: type, message: dict) -> Any:
    values = dict(message)
    for key, value in values.items():
        if isinstance(value, list):
            values[key] = tuple(math.nan if v is None else v for v in value)
        elif value is None:
            values[key] = math.nan
    return cls(**values)


class ReplayDevice(_Recorded):
    def __init__(self, clock: SimClock, rows: list[tuple[float, Any]], cls: type, mounts: tuple = ()):
        super().__init__(clock, rows)
        self.cls = cls
        self.mounts = mounts

    def read(self) -> Any:
        message = self.latest()
        if message is None:
            raise RuntimeError("the recording holds no reading of this device yet")
        return _reading(self.cls, message)

    def __getattr__(self, name: str) -> Any:
        if name.startswith(("set_", "command", "stop")):  # commands go nowhere in an open-loop replay
            return lambda *args, **kwargs: None
        raise AttributeError(name)


class ReplayCamera(_Recorded):
    def __init__(self, clock: SimClock, reads: list, frames: list, jpegs: list, spec: Any):
        super().__init__(clock, reads)
        self.spec = spec
        self.frames = {m["seq"]: m for _, m in frames}
        self.jpegs = jpegs
        self.jpeg_times = [t for t, _ in jpegs]

    def read(self) -> CameraFrame | None:
        i = bisect.bisect_right(self.times, self.clock.now() + 1e-9) - 1
        if i < 0:
            return None
        read = self.rows[i][1]
        if read.get("dropped") or abs(self.times[i] - self.clock.now()) > 1e-6:
            return None  # dropped then, or no read was recorded at this moment
        message = self.frames.get(read["seq"])
        if message is not None:
            rgb, depth = decode_lossless_frame(message)
            return CameraFrame(read["t"], read["seq"], rgb, depth, self.spec)
        j = bisect.bisect_right(self.jpeg_times, self.clock.now() + 1e-9) - 1
        if j < 0 or abs(self.jpeg_times[j] - self.clock.now()) > 1e-6:
            return None
        return CameraFrame(read["t"], read["seq"], decode_jpeg_image(self.jpegs[j][1]), None, self.spec)


def make_replay_hal(data: TraceData, profile: RobotProfile) -> Hal:
    """A HAL that plays `data`'s readings back on a simulated clock."""
    clock = SimClock()
    devices: dict[str, Any] = {}
    for name, cls in _READINGS.items():
        rows = data.topic(f"/hal/{name}")
        if rows:
            mounts = tuple(profile.sonars) if name == "sonars" else ()
            devices[name] = ReplayDevice(clock, rows, cls, mounts)
    if not devices:
        raise UserError.single(
            str(data.path), "no-readings", "this trace holds no HAL readings (/hal/...)", "record it with this version"
        )
    reads = data.topic("/hal/camera")
    if reads and profile.camera is not None:
        devices["camera"] = ReplayCamera(
            clock, reads, data.topic("/camera/frames"), data.topic("/camera/image"), profile.camera
        )
    commanded = {topic.split("/")[2] for topic in data.messages if topic.endswith("/command")}
    for name in commanded - set(devices):  # drive and the like: only commands, which go nowhere
        devices[name] = ReplayDevice(clock, [], object)
    return Hal(clock, devices, name="replay")
