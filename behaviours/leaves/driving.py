"""Drive commands from the leaves: forward and turning speed through the drive, remembered for stall detection."""

from __future__ import annotations

from ...engine.context import need
from ...engine.registry import RunContext
from ..skills.control import wheel_speeds
from .access import robot_profile


def drive(ctx: RunContext, forward: float, turn: float) -> None:
    d = robot_profile(ctx).drive
    need(ctx.devices.drive, "drive").set_velocity(*wheel_speeds(forward, turn, d.wheel_base, d.wheel_radius))
    ctx.world.commanded = (forward, turn)


def stop(ctx: RunContext) -> None:
    need(ctx.devices.drive, "drive").stop()
    ctx.world.commanded = (0.0, 0.0)
