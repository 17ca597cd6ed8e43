"""Foxglove's well-known message types (foxglove-sdk's) built from plain values: times, poses, logs."""

from __future__ import annotations

import math

from foxglove.messages import Log, LogLevel, Pose, PoseInFrame, Quaternion, Timestamp, Vector3

_LOG_LEVELS = {1: LogLevel.Debug, 2: LogLevel.Info, 3: LogLevel.Warning, 4: LogLevel.Error, 5: LogLevel.Fatal}


def stamp(t: float) -> Timestamp:
    """A Foxglove `Timestamp` from seconds."""
    sec = math.floor(t)
    return Timestamp(sec=int(sec), nsec=int((t - sec) * 1e9))


def foxglove_pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> Pose:
    """A Foxglove `Pose`: a position and a yaw about z, as a quaternion."""
    half = theta / 2
    return Pose(
        position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))
    )


def pose_in_frame(t: float, x: float, y: float, theta: float) -> PoseInFrame:
    """A `foxglove.PoseInFrame` message in the map frame."""
    return PoseInFrame(timestamp=stamp(t), frame_id="map", pose=foxglove_pose(x, y, 0.0, theta))


def log_message(t: float, level: int, message: str, name: str = "") -> Log:
    """A `foxglove.Log` message; `level` 1 debug, 2 info, 3 warning, 4 error, 5 fatal."""
    return Log(
        timestamp=stamp(t), level=_LOG_LEVELS.get(level, LogLevel.Info), message=message, name=name, file="", line=0
    )
