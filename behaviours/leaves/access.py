"""The run's robot profile, the robot's own map and its block memory, made on first use."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ...engine.registry import RunContext
from ..skills.block_memory import BlockMemory
from ..skills.exploration_log import ExplorationLog

if TYPE_CHECKING:
    from ..skills.mapping import RobotMap


def robot_profile(ctx: RunContext):
    """The mission's robot profile."""
    profile = ctx.profile
    if profile is None:
        raise RuntimeError("no robot profile in this run")
    return profile


def robot_map(ctx: RunContext) -> RobotMap:
    """The robot's own map: the prior map, grown by what mapping adds."""
    if ctx.world.robot_map is None:
        from ...maps.grid import OccupancyGrid
        from ..skills.mapping import RobotMap

        if ctx.prior_map is None:
            raise RuntimeError("this run has no prior map (give the HAL a map)")
        ctx.world.robot_map = RobotMap(OccupancyGrid.from_map(ctx.prior_map, include_hidden=False))
    return ctx.world.robot_map


def exploration_log(ctx: RunContext) -> ExplorationLog:
    """The exploration goals chosen so far, and which were reached."""
    if ctx.world.exploration is None:
        ctx.world.exploration = ExplorationLog()
    return ctx.world.exploration


def block_memory(ctx: RunContext) -> BlockMemory:
    """Where blocks have been seen (DetectBlocks keeps it; planning can route round it)."""
    if ctx.world.blocks is None:
        ctx.world.blocks = BlockMemory()
    return ctx.world.blocks
