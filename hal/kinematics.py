"""A differential base's kinematics: wheel speeds from body speeds and back, wheel travel per
encoder tick, and dead reckoning. Shared by the skills, the backends and the tools."""

from __future__ import annotations

import math

from .profiles import DriveSpec


def wheel_speeds(forward: float, turn: float, wheel_base: float, wheel_radius: float) -> tuple[float, float]:
    """Wheel speeds (rad/s) for a forward (m/s) and a turning (rad/s) speed of the base."""
    return (forward - turn * wheel_base / 2) / wheel_radius, (forward + turn * wheel_base / 2) / wheel_radius


def body_speeds(left: float, right: float, wheel_base: float, wheel_radius: float) -> tuple[float, float]:
    """The base's forward (m/s) and turning (rad/s) speed for wheel speeds (rad/s): `wheel_speeds` undone."""
    return wheel_radius * (left + right) / 2, wheel_radius * (right - left) / wheel_base


def metres_per_tick(drive: DriveSpec) -> float:
    """How far a wheel rolls per encoder tick (m)."""
    return 2 * math.pi * drive.wheel_radius / drive.ticks_per_rev


def dead_reckon(pose: tuple[float, float, float], left_m: float, right_m: float, wheel_base: float):
    """The pose (x, y, theta) after the wheels rolled `left_m` and `right_m`, by the midpoint heading."""
    x, y, th = pose
    ds, dth = (left_m + right_m) / 2, (right_m - left_m) / wheel_base
    return x + ds * math.cos(th + dth / 2), y + ds * math.sin(th + dth / 2), th + dth
