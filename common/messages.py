"""Foxglove's well-known message shapes as plain JSON values: timestamps and poses."""

from __future__ import annotations

import math
from typing import Any


def stamp(t: float) -> dict[str, int]:
    """A Foxglove `time` from seconds."""
    sec = math.floor(t)
    return {"sec": int(sec), "nsec": int((t - sec) * 1e9)}


def foxglove_pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> dict[str, Any]:
    """A Foxglove `Pose`: a position and a yaw about z, as a quaternion."""
    half = theta / 2
    return {
        "position": {"x": x, "y": y, "z": z},
        "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)},
    }


def pose_in_frame(t: float, x: float, y: float, theta: float) -> dict[str, Any]:
    """A `foxglove.PoseInFrame` message in the map frame."""
    return {"timestamp": stamp(t), "frame_id": "map", "pose": foxglove_pose(x, y, 0.0, theta)}
