"""The run's drive skill for the leaves: made on first use from the HAL's drive and the profile."""

from __future__ import annotations

from ...engine.context import need
from ...engine.registry import RunContext
from ..skills.driving import DriveSkill
from .access import robot_profile


def driving(ctx: RunContext) -> DriveSkill:
    """The DriveSkill every leaf of the run shares (kept in the world model, across a mission switch)."""
    if ctx.world.driving is None:
        ctx.world.driving = DriveSkill(need(ctx.devices.drive, "drive"), robot_profile(ctx).drive)
    return ctx.world.driving


def drive(ctx: RunContext, forward: float, turn: float) -> None:
    """Drive at `forward` m/s and `turn` rad/s."""
    driving(ctx).command(forward, turn)


def stop(ctx: RunContext) -> None:
    driving(ctx).stop()
