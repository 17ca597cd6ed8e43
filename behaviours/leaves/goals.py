"""Goal leaves: the next exploration goal, and where to release a tower at the site."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ...engine.context import need
from ...engine.registry import Leaf, LeafArgs, Status, arg, register
from ...maps.model import BLOCK_SIZE_M
from .access import block_memory, exploration_log, robot_map, robot_profile
from .places import cspace, footprint_cspace, reachable, site

if TYPE_CHECKING:
    from ..skills.planning import CSpace


@register
class ChooseExplorationGoal(Leaf):
    """Pick the next exploration goal: a free pose far from every goal explored so far, where the robot
    can turn round clear of the walls and the loose blocks it remembers. Fails when there is none."""

    kind = "ChooseExplorationGoal"
    reads = {"pose": "pose"}
    writes = {"goal": "pose"}
    category = "planning"

    def step(self) -> Status:
        from ..skills.planning import exploration_goal

        pose = self.read("pose")
        here = (pose[0], pose[1]) if pose else (self.ctx.prior_map.start.x, self.ctx.prior_map.start.y)
        log = exploration_log(self.ctx)
        log.settle(here)
        start = tuple(pose) if pose else (here[0], here[1], self.ctx.prior_map.start.theta)
        space = cspace(self.ctx)
        loose = [(b.x, b.y) for b in block_memory(self.ctx).blocks]
        goal = exploration_goal(
            space,
            log.explored(),
            here,
            self.ctx.rng,
            reachable(self.ctx, start),
            keep_away=loose,
            keep_away_m=space.outer + BLOCK_SIZE_M / 2,
        )
        if goal is None:
            return Status.FAILURE
        log.choose(goal)
        self.write("goal", list(goal))
        return Status.SUCCESS


class SiteArgs(LeafArgs):
    drive_out: float = arg(0.4, unit="m", description="room to leave ahead of the stop, for the release", gt=0)
    beside_last: bool = arg(
        False,
        description="aim beside the last tower released, in line with it (a wall): the goal is then a pose "
        "`back_in` ahead of the stop, to reverse straight into it",
    )
    spacing: float = arg(0.12, unit="m", description="with beside_last: centre to centre, across the columns", gt=0)
    back_in: float = arg(0.4, unit="m", description="with beside_last: how far to reverse into the stop", gt=0)


class StopArgs(LeafArgs):
    drive_out: float = arg(0.4, unit="m", description="the strip ahead of the stop kept clear, for the release", gt=0)


@register
class StopClearOfBlocks(Leaf):
    """Succeed while no loose block the robot remembers lies under the goal's base, its hopper or
    the strip it drives out along to release; fail when one does (then choose the stop again)."""

    kind = "StopClearOfBlocks"
    Args = StopArgs
    reads = {"goal": "pose"}
    category = "planning"

    def step(self) -> Status:
        from ..skills.planning import stop_clear_of

        goal = self.read("goal")
        if goal is None:
            return Status.FAILURE
        profile = robot_profile(self.ctx)
        back = -profile.hopper.x if profile.hopper is not None else 0.0
        loose = [(b.x, b.y) for b in block_memory(self.ctx).blocks]
        clear = stop_clear_of(tuple(goal), loose, profile.footprint_side / 2, back, self.args.drive_out)
        return Status.SUCCESS if clear else Status.FAILURE


@register
class ChooseSite(Leaf):
    """Set the goal to the construction site: the map's, or the roomiest free point. Succeeds."""

    kind = "ChooseSite"
    Args = SiteArgs
    reads = {"pose": "pose"}
    writes = {"goal": "pose"}
    category = "planning"

    def step(self) -> Status:
        from ..skills.planning import deploy_stops, in_mask, stop_clear_of

        space = cspace(self.ctx)
        x, y = site(self.ctx)
        pose = self.read("pose") or [x, y, 0.0]
        approach = math.atan2(y - pose[1], x - pose[0])
        # Stop past the site by the hopper's offset, so that the hopper (behind the base) is over it,
        # facing a way with room to drive out and leave the tower; of those the planner can reach,
        # the nearest the site, then the nearest the approach heading.
        profile = robot_profile(self.ctx)
        back = -profile.hopper.x if profile.hopper is not None else 0.0
        released = self.ctx.world.released_towers
        mask = reachable(self.ctx, pose)
        if self.args.beside_last and released:
            goal = self._beside(space, mask, released[-1], back)
            if goal is not None:
                self.write("goal", goal)
                return Status.SUCCESS
        towers = [(tx, ty) for tx, ty, _ in released]
        loose = [(b.x, b.y) for b in block_memory(self.ctx).blocks]  # blocks seen round the site
        half = profile.footprint_side / 2
        stops = deploy_stops(space, (x, y), back, self.args.drive_out, approach, 0.45, towers)
        reached = [list(p) for p in stops if in_mask(mask, space, p[0], p[1])]
        if profile.channel is not None:  # a wall is laid under the base: the stop whose wall ends nearest
            laid = max(need(self.ctx.devices.channel, "channel").count(), 1)
            reached.sort(key=lambda p: _wall_reach(p, (x, y), half, laid))
        goal = None
        for max_offset in (0.2, 0.3, 0.45):  # farther off for a stop clear of the loose blocks seen
            near = [p for p in reached if self._offset(p, (x, y), back) <= max_offset + 1e-6]
            clear = [p for p in near if stop_clear_of(p, loose, half, back, self.args.drive_out)]
            goal = next(iter(clear), None) or goal or next(iter(near), None)  # a block by it only when none is clear
            if clear or (goal is not None and max_offset >= 0.3 and not towers):
                break  # past 0.3 m a tower does not count: only towers crowding the site send it farther
        if goal is None:
            goal = list(stops[0]) if stops else [x, y, approach]
        goal = [float(v) for v in goal]
        self.write("goal", goal)
        return Status.SUCCESS

    @staticmethod
    def _offset(stop: list[float], site: tuple[float, float], back: float) -> float:
        """How far from the site the release puts the tower: the hopper, `back` behind the stop."""
        return math.hypot(stop[0] - back * math.cos(stop[2]) - site[0], stop[1] - back * math.sin(stop[2]) - site[1])

    def _beside(self, space: CSpace, mask, last: tuple[float, float, float], back: float) -> list[float] | None:
        """A pose from which reversing straight back `back_in` puts the hopper beside the last tower,
        its columns in line with the last's (the hopper's columns lie across the base): the same
        heading, shifted sideways, whichever side is free. Turning near a tower would sweep the hopper
        into it, hence the straight reverse; it is checked against the walls only (it passes the
        tower by a few centimetres, which the planner's margin would refuse)."""
        from ..skills.planning import in_mask

        x, y, h = last
        c, s = math.cos(h), math.sin(h)
        walls = footprint_cspace(self.ctx, robot_map(self.ctx).walls_grid())
        for side in (1.0, -1.0):
            tx, ty = x - side * self.args.spacing * s, y + side * self.args.spacing * c
            stop = (tx + back * c, ty + back * s, h)
            start = (stop[0] + self.args.back_in * c, stop[1] + self.args.back_in * s, h)
            out = (stop[0] + self.args.drive_out * c, stop[1] + self.args.drive_out * s, h)
            if (
                space.valid(*start)
                and in_mask(mask, space, start[0], start[1])
                and walls.motion_valid(start, stop)
                and walls.motion_valid(stop, out)
            ):
                return [float(v) for v in start]
        return None


def _wall_reach(stop: list[float], site: tuple[float, float], half: float, blocks: int) -> float:
    """How far from the site the farther end of the wall a channel of `blocks` lays at `stop` lies:
    its blocks in a row from the base's rear edge forward."""
    first = -half + BLOCK_SIZE_M / 2
    c, s = math.cos(stop[2]), math.sin(stop[2])
    ends = (first, first + (blocks - 1) * BLOCK_SIZE_M)
    return max(math.hypot(stop[0] + u * c - site[0], stop[1] + u * s - site[1]) for u in ends)
