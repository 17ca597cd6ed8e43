"""Leaves about blocks away from the camera: approach poses, remembered blocks, blocks given up."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ...engine.registry import Leaf, LeafArgs, RunContext, Status, arg, register
from .access import block_memory, robot_profile
from .places import cspace, near_a_tower, reachable, tower_places

if TYPE_CHECKING:
    from ..skills.planning import CSpace


def block_in_world(ctx: RunContext, pose, bearing: float, distance: float) -> tuple[float, float]:
    """Where a block seen at `bearing` (rad) and `distance` (m) from the camera stands in the world."""
    camera = robot_profile(ctx).camera
    x, y, th = pose
    cx, cy = x + camera.x * math.cos(th), y + camera.x * math.sin(th)
    a = th + bearing
    return cx + distance * math.cos(a), cy + distance * math.sin(a)


def block_in_view(leaf: Leaf, pose) -> tuple[float, float]:
    """Where the block in view stands in the world, from the leaf's block_bearing and block_distance ports."""
    return block_in_world(leaf.ctx, pose, leaf.read("block_bearing"), leaf.read("block_distance"))


class StandoffArgs(LeafArgs):
    standoff: float = arg(0.55, unit="m", description="how far from the block to stop, facing it", gt=0.2)


@register
class ChooseBlockApproach(Leaf):
    """Set the goal to a pose facing the block in view from `standoff` away, one the planner can reach
    (nearest the robot first): from there visual servoing has a clear, short way in. Fails when there
    is none (the block lies where the robot cannot get to it)."""

    kind = "ChooseBlockApproach"
    Args = StandoffArgs
    reads = {"pose": "pose", "block_bearing": "float", "block_distance": "float"}
    writes = {"goal": "pose"}
    category = "planning"

    def step(self) -> Status:
        pose = self.read("pose")
        if pose is None:
            return Status.FAILURE
        best = facing_pose(
            self.ctx,
            pose,
            *block_in_view(self, pose),
            self.args.standoff,
        )
        if best is None:
            return Status.FAILURE
        self.write("goal", best)
        return Status.SUCCESS


def facing_pose(ctx: RunContext, pose, bx: float, by: float, standoff: float, mask=None) -> list[float] | None:
    """A pose facing (bx, by) from about `standoff` away that the planner can reach from `pose` (the
    cells of `mask`, reachable_cells' from `pose` when not given), the nearest the robot first: one
    with a clear way in if there is one, else any for a gripper robot (its jaws reach past the
    planner's margin) and none for a channel robot (its base must pass over the block); None when
    there is none."""
    from ..skills.planning import in_mask

    space = cspace(ctx)
    mask = reachable(ctx, pose) if mask is None else mask
    poses = []
    for r in (standoff, standoff + 0.1, standoff + 0.2):
        for k in range(24):
            a = k * math.pi / 12
            px, py = bx + r * math.cos(a), by + r * math.sin(a)
            facing = math.atan2(by - py, bx - px)
            if space.valid(px, py, facing) and in_mask(mask, space, px, py):
                poses.append((r, math.hypot(px - pose[0], py - pose[1]), [float(px), float(py), float(facing)]))
    if not poses:
        return None
    poses.sort(key=lambda p: (p[0], p[1]))  # the nearest standoff first, then the nearest to the robot
    clear = (p[2] for p in poses if way_in_clear(ctx, space, (p[2][0], p[2][1]), (bx, by)))
    return next(clear, None if robot_profile(ctx).channel is not None else poses[0][2])


def way_in_clear(ctx: RunContext, space: CSpace, at: tuple[float, float], block: tuple[float, float]) -> bool:
    """Whether the robot can drive straight from `at` to the block until its jaws close on it (a
    channel robot: until the base is over it), with no wall in the way (visual servoing drives at
    the block and sees no wall)."""
    heading = math.atan2(block[1] - at[1], block[0] - at[0])
    profile = robot_profile(ctx)
    # the base's centre to the block at the end: jaws closed, or the channel taking it in
    grasp = 0.05 if profile.channel is not None else profile.footprint_side / 2 + 0.07
    run = math.hypot(block[0] - at[0], block[1] - at[1]) - grasp
    if run <= 0:
        return True
    end = (at[0] + run * math.cos(heading), at[1] + run * math.sin(heading), heading)
    return space.motion_valid((at[0], at[1], heading), end)


class WayArgs(LeafArgs):
    within: float = arg(0.8, unit="m", description="servo straight in only to a block nearer than this", gt=0)


@register
class ClearWayToBlock(Leaf):
    """Succeed when the block in view is nearer than `within` and the straight way in to it is clear
    of the walls in the robot's map (so visual servoing can go from here); fail otherwise (first
    drive to face it from a better place). Without a pose, judge by distance alone."""

    kind = "ClearWayToBlock"
    Args = WayArgs
    reads = {"pose": "pose", "block_bearing": "float", "block_distance": "float"}
    category = "planning"

    def step(self) -> Status:
        distance = self.read("block_distance")
        if distance is None or distance >= self.args.within:
            return Status.FAILURE
        pose = self.read("pose")
        if pose is None:
            return Status.SUCCESS
        block = block_in_view(self, pose)
        return Status.SUCCESS if way_in_clear(self.ctx, cspace(self.ctx), (pose[0], pose[1]), block) else Status.FAILURE


class RememberedArgs(StandoffArgs):
    site_radius: float = arg(
        0.3, unit="m", description="blocks this near the site or a released tower are a tower's", gt=0
    )
    retry_after: float = arg(
        90.0, unit="s", description="a block fetched in vain is not fetched again before this", gt=0
    )


@register
class ChooseRememberedBlock(Leaf):
    """Set the goal to a pose facing the nearest block the robot has seen but not collected (out of
    view now: seen past another it went for, or while the hopper was full), `standoff` away; from
    there the camera sees it and block collection takes over. What a bumper met counts too: it may
    be a block too near to see. Fails when the memory holds none worth the trip. Each is fetched once per
    `retry_after`: a block not there any more is forgotten when the camera looks at its place and
    misses it."""

    kind = "ChooseRememberedBlock"
    Args = RememberedArgs
    reads = {"pose": "pose"}
    writes = {"goal": "pose"}
    category = "planning"

    def step(self) -> Status:
        pose = self.read("pose")
        if pose is None:
            return Status.FAILURE
        ctx, a = self.ctx, self.args
        now = ctx.clock.now()
        fetched = ctx.world.fetched_blocks = [f for f in ctx.world.fetched_blocks if now - f[2] <= a.retry_after]
        failed = [f for f in ctx.world.failed_blocks if now - f[2] <= a.retry_after]
        avoid = [(x, y) for x, y, _ in failed + fetched]
        bounds = ctx.prior_map.bounds
        towers = tower_places(ctx)
        candidates = sorted(
            (
                b
                for b in block_memory(ctx).blocks
                if bounds.xmin < b.x < bounds.xmax
                and bounds.ymin < b.y < bounds.ymax  # not a far detection's range error
                and not near_a_tower(towers, b.x, b.y, a.site_radius)
                and all(math.hypot(b.x - x, b.y - y) > 0.25 for x, y in avoid)
            ),
            key=lambda b: math.hypot(b.x - pose[0], b.y - pose[1]),
        )
        mask = reachable(ctx, pose) if candidates else None
        for b in candidates[:3]:  # the nearest few: each try checks up to 72 poses round the block
            goal = facing_pose(ctx, pose, b.x, b.y, a.standoff, mask)
            fetched.append((b.x, b.y, now))
            if goal is not None:
                self.write("goal", goal)
                return Status.SUCCESS
        return Status.FAILURE


class AwayArgs(LeafArgs):
    radius: float = arg(
        0.3, unit="m", description="blocks this near the site or a released tower belong to a tower", gt=0
    )


class _BlockInViewCheck(Leaf):
    """Succeed when the block in view passes `keep` (where it stands in the world), fail when not;
    without a pose there is nothing to judge by, so succeed."""

    reads = {"pose": "pose", "block_bearing": "float", "block_distance": "float"}
    category = "planning"

    def keep(self, x: float, y: float) -> bool:
        raise NotImplementedError

    def step(self) -> Status:
        pose = self.read("pose")
        if pose is None:
            return Status.SUCCESS
        return Status.SUCCESS if self.keep(*block_in_view(self, pose)) else Status.FAILURE


@register
class BlockAwayFromSite(_BlockInViewCheck):
    """Succeed when the block in view stands away from the construction site and the towers released
    elsewhere (fail when it is part of a tower, which must not be collected again)."""

    kind = "BlockAwayFromSite"
    Args = AwayArgs

    def keep(self, x: float, y: float) -> bool:
        return not near_a_tower(tower_places(self.ctx), x, y, self.args.radius)


class GivenUpArgs(LeafArgs):
    failures: int = arg(2, description="failed collections of one block before it is left alone", ge=1)
    near: float = arg(0.25, unit="m", description="a block seen this near a failed one is the same block", gt=0)
    forget_after: float = arg(150.0, unit="s", description="a failure counts this long (blocks get pushed)", gt=0)
    rest: float = arg(0.0, unit="s", description="a block whose collection failed is left this long at least", ge=0)


@register
class GiveUpBlock(Leaf):
    """Remember that collecting the block last seen failed: where it stood when last seen (the robot
    has moved since), and when. Succeeds."""

    kind = "GiveUpBlock"
    reads = {"pose": "pose", "block_bearing": "float", "block_distance": "float"}
    category = "planning"

    def step(self) -> Status:
        now, seen = self.ctx.clock.now(), self.ctx.world.block_seen
        if seen is not None:
            self.ctx.world.failed_blocks.append((seen[0], seen[1], now))
            return Status.SUCCESS
        pose = self.read("pose")
        if pose is not None and self.read("block_distance") is not None:
            bx, by = block_in_view(self, pose)
            self.ctx.world.failed_blocks.append((bx, by, now))
        return Status.SUCCESS


@register
class BlockNotGivenUp(_BlockInViewCheck):
    """Fail when collecting the block in view failed within `rest`, or `failures` times within
    `forget_after` (it lies where the arm cannot get at it, say): better collect another than try it
    again at once, or all round. Succeed otherwise."""

    kind = "BlockNotGivenUp"
    Args = GivenUpArgs

    def keep(self, x: float, y: float) -> bool:
        now, a = self.ctx.clock.now(), self.args
        ages = [now - t for fx, fy, t in self.ctx.world.failed_blocks if math.hypot(fx - x, fy - y) <= a.near]
        return all(age > a.rest for age in ages) and sum(age <= a.forget_after for age in ages) < a.failures


class FailedLatelyArgs(LeafArgs):
    failures: int = arg(2, description="failed collections, of any blocks, that count as failing on and on", ge=1)
    within: float = arg(30.0, unit="s", description="how recent those failures must be", gt=0)


@register
class CollectionsFailedLately(Leaf):
    """Succeed when `failures` collections, of any blocks, failed within the last `within` seconds
    (a doubted pose, false detections, a crowded corner): then all collection had better rest. Fail otherwise."""

    kind = "CollectionsFailedLately"
    Args = FailedLatelyArgs
    category = "planning"

    def step(self) -> Status:
        now, a = self.ctx.clock.now(), self.args
        recent = sum(now - t <= a.within for _, _, t in self.ctx.world.failed_blocks)
        return Status.SUCCESS if recent >= a.failures else Status.FAILURE
