"""Path leaves: plan to the goal (RRT, then BFS), turn to face it, follow the path."""

from __future__ import annotations

import math

from ...engine.registry import Leaf, LeafArgs, Status, arg, register, skill_args
from ..skills.control import FollowerParams, PathFollower, Pid
from ..skills.settings import PlannerConfig
from .access import robot_map, robot_profile
from .driving import drive, stop
from .places import cspace, cspace_with_blocks, footprint_cspace

PlanArgs = skill_args(
    "PlanArgs",
    PlannerConfig,
    {"planner": "algorithm", "time_budget": "time_budget_s", "fallback_bfs": "fallback_bfs"},
    avoid_blocks=(bool, arg(False, description="route round the loose blocks seen (if that fails, plan through them)")),
)


@register
class PlanPath(Leaf):
    """Plan from the pose to the goal in the robot's map. Succeeds with a path, fails (counting the
    failure in plan_failures) without one."""

    kind = "PlanPath"
    Args = PlanArgs
    reads = {"pose": "pose", "goal": "pose", "plan_failures": "int"}
    writes = {"path": "path", "planner": "str", "plan_failures": "int"}
    category = "planning"

    def step(self) -> Status:
        pose, goal = self.read("pose"), self.read("goal")
        if pose is None or goal is None:
            return Status.FAILURE
        from ..skills.planning import plan

        config = self.args.skill_params()
        seed = int(self.ctx.rng.integers(1 << 30))
        result = None
        if self.args.avoid_blocks:
            space = cspace_with_blocks(self.ctx, pose, goal)
            if space is not None:
                result = plan(space, tuple(pose), tuple(goal), config, seed=seed)
        if result is None or not result.ok:
            result = plan(cspace(self.ctx), tuple(pose), tuple(goal), config, seed=seed)
        if not result.ok and self._mapped_walls_cut_it_off(pose, goal, result.reason):
            result = plan(cspace(self.ctx), tuple(pose), tuple(goal), config, seed=seed)
        trace = self.ctx.trace
        if trace is not None:
            from ...common.trace_messages import Path as PathMessage  # only a traced round needs it

            trace.channel("/planning/path", PathMessage).write(
                self.ctx.clock.now(),
                PathMessage(
                    planner=result.planner,
                    ok=result.ok,
                    reason=result.reason,
                    seconds=result.seconds,
                    path=[[round(v, 3) for v in p] for p in result.path or []],
                ),
            )
        if not result.ok:
            self.write("plan_failures", self.read("plan_failures") + 1)
            return Status.FAILURE
        self.write("path", [[float(v) for v in p] for p in result.path])
        self.write("planner", result.planner)
        return Status.SUCCESS

    def _mapped_walls_cut_it_off(self, pose, goal, reason: str) -> bool:
        """When the grid search finds the goal out of reach but the prior map (with the towers) has
        a way, the walls the robot mapped close it, and one mapped from a wrong pose is not there:
        forget them all (the real ones are seen and mapped again). Whether it forgot any."""
        from ..skills.planning import NOT_REACHABLE, in_mask, nearest_valid, reachable_cells

        rmap = robot_map(self.ctx)
        if NOT_REACHABLE not in reason or not rmap.segments:
            return False
        prior = footprint_cspace(self.ctx, rmap.without_mapped_walls())
        start = pose if prior.valid(*pose) else nearest_valid(prior, tuple(pose))
        if start is None or not in_mask(reachable_cells(prior, start), prior, goal[0], goal[1]):
            return False
        count = rmap.forget_walls()
        if self.ctx.trace is not None:
            message = f"forgot {count} mapped wall(s): they cut the goal off, and the prior map has a way"
            self.ctx.trace.log(self.ctx.clock.now(), "warning", message, self.name)
        return True


class TurnArgs(LeafArgs):
    tolerance: float = arg(0.05, unit="rad", description="close enough to the goal's heading", gt=0)
    max_rate: float = arg(1.0, unit="rad/s", description="fastest turn", gt=0)
    timeout: float = arg(8.0, unit="s", description="give up after this long", gt=0)


@register
class TurnToGoal(Leaf):
    """Turn on the spot to the goal's heading (a path ends at the goal's position, whatever way the
    robot faces: a release needs the hopper, behind the base, over the site). Runs; succeeds when
    facing it; fails after the timeout."""

    kind = "TurnToGoal"
    Args = TurnArgs
    reads = {"pose": "pose", "goal": "pose"}
    capabilities = frozenset({"drive"})
    category = "control"

    def start(self) -> None:
        self.until = self.ctx.clock.now() + self.args.timeout

    def step(self) -> Status:
        pose, goal = self.read("pose"), self.read("goal")
        if pose is None or goal is None:
            return Status.FAILURE
        error = math.remainder(goal[2] - pose[2], 2 * math.pi)
        if abs(error) <= self.args.tolerance:
            stop(self.ctx)
            return Status.SUCCESS
        if self.ctx.clock.now() > self.until:
            stop(self.ctx)
            return Status.FAILURE
        rate = max(-self.args.max_rate, min(self.args.max_rate, 2.0 * error))
        drive(self.ctx, 0.0, math.copysign(max(abs(rate), 0.25), rate))
        return Status.RUNNING

    def halt(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            stop(self.ctx)


FollowArgs = skill_args(
    "FollowArgs",
    FollowerParams,
    {"max_speed": "max_speed", "stray_distance": "stray_distance", "tolerance": "waypoint_tolerance"},
)


@register
class FollowPath(Leaf):
    """Drive the path with PID on heading and distance. Runs; succeeds at its end; fails when the
    robot strays more than stray_distance from it (strayed = true: replan), a front sonar sees
    something in the way, or it makes no progress for a while (blocked = true)."""

    kind = "FollowPath"
    Args = FollowArgs
    reads = {"pose": "pose", "path": "path"}
    writes = {"strayed": "bool", "blocked": "bool"}
    capabilities = frozenset({"drive"})
    category = "control"

    def start(self) -> None:
        gains = robot_profile(self.ctx).pid
        h, d = gains.get("heading"), gains.get("distance")
        params = self.args.skill_params()
        self.follower = PathFollower(
            [tuple(p) for p in self.read("path")],
            params,
            Pid(h.kp, h.ki, h.kd) if h else Pid(2.0, 0, 0.1),
            Pid(d.kp, d.ki, d.kd) if d else Pid(0.8),
        )
        self.last_t = self.ctx.clock.now()
        self.write("strayed", False)
        self.write("blocked", False)

    def step(self) -> Status:
        now = self.ctx.clock.now()
        pose = self.read("pose")
        sonars = self.ctx.read("sonars")
        front = [r for n, r in zip(sonars.names, sonars.ranges, strict=True) if n.startswith("front") and r == r]
        forward, turn, state = self.follower.command(tuple(pose), now - self.last_t, min(front, default=math.inf))
        self.last_t = now
        if state == "running":
            drive(self.ctx, forward, turn)
            return Status.RUNNING
        stop(self.ctx)
        if state == "done":
            return Status.SUCCESS
        self.write("strayed", state == "strayed")
        self.write("blocked", state in ("blocked", "stuck"))
        return Status.FAILURE

    def halt(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            stop(self.ctx)
