"""Navigation leaves: exploration goals, the construction site, planning, path following, collision
detection and recovery. Thin wrappers over `planning` and `control`."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..engine.context import need
from ..engine.registry import Leaf, LeafArgs, RunContext, Status, arg, register
from .block_memory import CONTACT
from .control import FollowerParams, PathFollower, Pid, StallDetector, wheel_speeds
from .perception import block_memory, robot_map, robot_profile
from .planning import (
    CSpace,
    PlannerConfig,
    construction_site,
    deploy_stops,
    exploration_goal,
    in_mask,
    plan,
    reachable_cells,
)
from .sensing import wheel_travel

TOWER_HALF_M = 0.09  # a released 3x2 tower's half-width, and a little (as the robot's map draws it)
TOWER_HALF_BARE_M = 0.056  # and as it stands: two 5 cm columns side by side


def site(ctx: RunContext) -> tuple[float, float]:
    """The construction site: the map's, or the roomiest free point of the robot's map."""
    return construction_site(cspace(ctx), [(s.x, s.y) for s in ctx.prior_map.sites])


def tower_places(ctx: RunContext) -> list[tuple[float, float]]:
    """The site and the towers released elsewhere: a block near one is a tower's, never one to
    collect (servoing at a tower knocked a column off: traced)."""
    return [site(ctx), *((tx, ty) for tx, ty, _ in ctx.world.released_towers)]


def near_a_tower(places: list[tuple[float, float]], x: float, y: float, radius: float) -> bool:
    """Whether (x, y) lies within `radius` of one of `places` (tower_places' answer, got once)."""
    return any(math.hypot(x - tx, y - ty) <= radius for tx, ty in places)


def footprint_cspace(ctx: RunContext, grid) -> CSpace:
    """The C-space of `grid` for this robot: its square base and the hopper behind it."""
    profile = robot_profile(ctx)
    hopper = profile.hopper
    tail = (hopper.rear_x, hopper.half_width) if hopper is not None else None
    return CSpace(grid, profile.footprint_side, tail=tail)


def cspace(ctx: RunContext) -> CSpace:
    """The C-space of the robot's own map (rebuilt when mapping has grown it)."""
    rmap = robot_map(ctx)
    cached = ctx.world.cspace
    if cached is None or cached.grid is not rmap.grid:
        cached = ctx.world.cspace = footprint_cspace(ctx, rmap.grid)
    return cached


def cspace_with_blocks(
    ctx: RunContext, pose, goal=None, keep_clear: float = 0.22, goal_clear: float = 0.35
) -> CSpace | None:
    """The robot's map with the loose blocks it remembers drawn in as obstacles, or None when it
    remembers none. Left out: those within `keep_clear` of the robot (it may be touching them) and
    those within `goal_clear` of the goal (the base's corners and the hopper reach 0.27 m from its
    centre). A goal that loose blocks make unreachable made the planner plan through every block:
    arena 1015, with blocks lying round the site, bumped one block on the way 40 times in 250 s."""
    keep_out = [(pose[0], pose[1], keep_clear)]
    if goal is not None:
        keep_out.append((goal[0], goal[1], goal_clear))
    squares = block_memory(ctx).obstacles(*keep_out)
    if not squares:
        return None
    return footprint_cspace(ctx, robot_map(ctx).grid.with_polygons(squares))


def reachable(ctx: RunContext, pose) -> object:
    """The cells the planner can drive to from `pose` in the robot's map (2 cm grid)."""
    return reachable_cells(cspace(ctx), tuple(pose))


def drive(ctx: RunContext, forward: float, turn: float) -> None:
    d = robot_profile(ctx).drive
    need(ctx.devices.drive, "drive").set_velocity(*wheel_speeds(forward, turn, d.wheel_base, d.wheel_radius))
    ctx.world.commanded = (forward, turn)


def stop(ctx: RunContext) -> None:
    need(ctx.devices.drive, "drive").stop()
    ctx.world.commanded = (0.0, 0.0)


@register
class ChooseExplorationGoal(Leaf):
    """Pick the next exploration goal: a free pose far from every earlier goal. Succeeds."""

    kind = "ChooseExplorationGoal"
    reads = {"pose": "pose"}
    writes = {"goal": "pose"}
    category = "planning"

    def step(self) -> Status:
        pose = self.read("pose")
        here = (pose[0], pose[1]) if pose else (self.ctx.prior_map.start.x, self.ctx.prior_map.start.y)
        previous = self.ctx.world.exploration_goals
        start = tuple(pose) if pose else (here[0], here[1], self.ctx.prior_map.start.theta)
        goal = exploration_goal(cspace(self.ctx), previous, here, self.ctx.rng, reachable(self.ctx, start))
        if goal is None:
            return Status.FAILURE
        previous.append((goal[0], goal[1]))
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


@register
class ChooseSite(Leaf):
    """Set the goal to the construction site: the map's, or the roomiest free point. Succeeds."""

    kind = "ChooseSite"
    Args = SiteArgs
    reads = {"pose": "pose"}
    writes = {"goal": "pose"}
    category = "planning"

    def step(self) -> Status:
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
        goal = None
        for max_offset in (0.2, 0.45):  # farther off only when the towers standing leave no room near
            stops = deploy_stops(space, (x, y), back, self.args.drive_out, approach, max_offset, towers)
            goal = next((list(p) for p in stops if in_mask(mask, space, p[0], p[1])), None)
            if goal is not None or not towers:
                break
        if goal is None:
            goal = list(stops[0]) if stops else [x, y, approach]
        goal = [float(v) for v in goal]
        self.write("goal", goal)
        return Status.SUCCESS

    def _beside(self, space: CSpace, mask, last: tuple[float, float, float], back: float) -> list[float] | None:
        """A pose from which reversing straight back `back_in` puts the hopper beside the last tower,
        its columns in line with the last's (the hopper's columns lie across the base): the same
        heading, shifted sideways, whichever side is free. Turning near a tower would sweep the hopper
        into it, hence the straight reverse; it is checked against the walls only (it passes the
        tower by a few centimetres, which the planner's margin would refuse)."""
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


class PlanArgs(LeafArgs):
    planner: Literal["rrt", "rrtconnect", "rrtstar", "bfs"] = arg("rrt", description="the planner")
    time_budget: float = arg(0.5, unit="s", description="OMPL's time to solve", gt=0)
    fallback_bfs: bool = arg(True, description="fall back to BFS when RRT fails")
    avoid_blocks: bool = arg(False, description="route round the loose blocks seen (if that fails, plan through them)")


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
        config = PlannerConfig(
            algorithm=self.args.planner, time_budget_s=self.args.time_budget, fallback_bfs=self.args.fallback_bfs
        )
        seed = int(self.ctx.rng.integers(1 << 30))
        result = None
        if self.args.avoid_blocks:
            space = cspace_with_blocks(self.ctx, pose, goal)
            if space is not None:
                result = plan(space, tuple(pose), tuple(goal), config, seed=seed)
        if result is None or not result.ok:
            result = plan(cspace(self.ctx), tuple(pose), tuple(goal), config, seed=seed)
        trace = self.ctx.trace
        if trace is not None:
            trace.channel("/planning/path", "shelterbot.Path").write(
                self.ctx.clock.now(),
                {
                    "planner": result.planner,
                    "ok": result.ok,
                    "reason": result.reason,
                    "seconds": result.seconds,
                    "path": [[round(v, 3) for v in p] for p in result.path or []],
                },
            )
        if not result.ok:
            self.write("plan_failures", self.read("plan_failures") + 1)
            return Status.FAILURE
        self.write("path", [[float(v) for v in p] for p in result.path])
        self.write("planner", result.planner)
        return Status.SUCCESS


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


class FollowArgs(LeafArgs):
    max_speed: float = arg(0.3, unit="m/s", description="top forward speed", gt=0, le=0.5)
    stray_distance: float = arg(0.2, unit="m", description="more than this off the path: strayed", gt=0)
    tolerance: float = arg(0.06, unit="m", description="a waypoint is reached this close", gt=0)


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
        params = FollowerParams(
            max_speed=self.args.max_speed,
            stray_distance=self.args.stray_distance,
            waypoint_tolerance=self.args.tolerance,
        )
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


@register
class DetectCollision(Leaf):
    """Succeed when the robot has hit something: a front bumper, or a stall (driven, but the encoders
    show no motion); fail otherwise. Writes collision."""

    kind = "DetectCollision"
    optional_reads = {"pose": "pose"}
    writes = {"collision": "bool"}
    capabilities = frozenset({"bumpers", "encoders"})
    category = "control"

    def step(self) -> Status:
        ctx = self.ctx
        bump = ctx.read("bumpers")
        enc = ctx.read("encoders")
        last = ctx.world.collision_from
        ctx.world.collision_from = enc
        if ctx.world.stall is None:
            ctx.world.stall = StallDetector()
        stall = ctx.world.stall
        measured = measured_turn = 0.0
        if last is not None and enc.t > last.t:
            profile = robot_profile(ctx)
            dl, dr = wheel_travel(last, enc, profile)
            measured = (dl + dr) / 2 / (enc.t - last.t)
            measured_turn = (dr - dl) / profile.drive.wheel_base / (enc.t - last.t)
        forward, turn = ctx.world.commanded
        stalled = stall.update(enc.t, forward, measured, turn, measured_turn)
        hit = bump.any_front or stalled
        if bump.any_front:
            self._remember_contact(bump)
        self.write("collision", hit)
        return Status.SUCCESS if hit else Status.FAILURE

    def _remember_contact(self, bump) -> None:
        """What the bumper touched (a loose block too near to see, or a wall's end the camera missed):
        remember it as a contact at the middle of the pressed half, so that replanning goes round it,
        not into it again."""
        pose = self.read("pose")
        if pose is None:
            return
        half = robot_profile(self.ctx).footprint_side / 2
        ahead = half + 0.03
        side = 0.0 if bump.front_left and bump.front_right else (half / 2 if bump.front_left else -half / 2)
        x, y, th = pose
        cx = x + ahead * math.cos(th) - side * math.sin(th)
        cy = y + ahead * math.sin(th) + side * math.cos(th)
        block_memory(self.ctx).observe((x, y, th), [(cx, cy, CONTACT)], self.ctx.clock.now(), 0.0)


class RecoverArgs(LeafArgs):
    back_up: float = arg(0.2, unit="m", description="how far to back up (0: only turn)", ge=0)
    speed: float = arg(0.15, unit="m/s", description="backing and turning speed", gt=0)


@register
class RecoverFromCollision(Leaf):
    """The collision state's motion: back up, then turn to a random heading. Runs, then succeeds.
    (Reset the localization after it with ResetLocalization, as the document does.)"""

    kind = "RecoverFromCollision"
    Args = RecoverArgs
    optional_reads = {"pose": "pose"}
    writes = {"collision": "bool"}
    capabilities = frozenset({"drive"})
    category = "control"

    def start(self) -> None:
        now = self.ctx.clock.now()
        angle = float(self.ctx.rng.uniform(0.6, math.pi))
        sign = 1.0 if self.ctx.rng.random() < 0.5 else -1.0
        back = self.args.back_up
        pose = self.read("pose")
        if pose is not None and self.ctx.prior_map is not None:
            back, sign = self._room(pose, back, angle, sign)
        self.back_until = now + back / self.args.speed
        self.turn = 1.2 * sign
        self.turn_until = self.back_until + angle / abs(self.turn)

    def _room(self, pose, back: float, angle: float, sign: float) -> tuple[float, float]:
        """Blind backing up is what knocks over a tower just released behind the robot: back up only
        as far as the robot's map leaves the back of the footprint (the hopper with it) clear, and
        turn the way the map leaves free if only one is."""
        space = cspace(self.ctx).without_margin()
        x, y, th = pose
        free = 0.0
        while free + 0.02 <= back + 1e-9 and space.rear_free(
            x - (free + 0.02) * math.cos(th), y - (free + 0.02) * math.sin(th), th
        ):
            free += 0.02
        bx, by = x - free * math.cos(th), y - free * math.sin(th)
        if not space.turn_valid(bx, by, th, th + sign * angle) and space.turn_valid(bx, by, th, th - sign * angle):
            sign = -sign
        return free, sign

    def step(self) -> Status:
        now = self.ctx.clock.now()
        if now < self.back_until:
            drive(self.ctx, -self.args.speed, 0.0)
            return Status.RUNNING
        if now < self.turn_until:
            drive(self.ctx, 0.0, self.turn)
            return Status.RUNNING
        stop(self.ctx)
        self.ctx.world.stall = None
        self.write("collision", False)
        return Status.SUCCESS

    def halt(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            stop(self.ctx)


class WallArgs(LeafArgs):
    target: float = arg(0.2, unit="m", description="distance from the left side to the wall", gt=0)
    speed: float = arg(0.2, unit="m/s", description="speed along the wall", gt=0, le=0.5)


@register
class FollowWall(Leaf):
    """Follow the wall on the left at `target` metres (the document's second implementation: Find
    Wall, Align With Wall, Wall Ahead, Turn At Wall End). Runs until halted; writes wall_state."""

    kind = "FollowWall"
    Args = WallArgs
    writes = {"wall_state": "str"}
    capabilities = frozenset({"drive", "sonars"})
    category = "control"

    def start(self) -> None:
        from .wallfollow import WallFollower, WallParams

        profile = robot_profile(self.ctx)
        gains = profile.pid.get("wall")
        kp, kd = (gains.kp, gains.kd) if gains else (2.5, 0.4)
        left = sorted((m for m in profile.sonars if m.name.startswith("left")), key=lambda m: -m.x)
        self.names = (left[0].name, left[-1].name)
        spacing = abs(left[0].x - left[-1].x) or 0.2
        self.follower = WallFollower(
            WallParams(target=self.args.target, speed=self.args.speed), Pid(kp, 0.0, kd), Pid(1.5, 0.0, 0.1), spacing
        )
        self.last_t = self.ctx.clock.now()

    def step(self) -> Status:
        from .wallfollow import Readings

        now = self.ctx.clock.now()
        son = self.ctx.read("sonars")
        ahead = min(
            (r for n, r in zip(son.names, son.ranges, strict=True) if n.startswith("front") and r == r),
            default=math.nan,
        )
        known = self.map_ahead()
        if known is not None and known < ahead:  # nearer than the sonar (a lost reading stays lost)
            ahead = known
        readings = Readings(son[self.names[0]], son[self.names[1]], ahead, self.map_left())
        forward, turn = self.follower.command(readings, now - self.last_t)
        self.last_t = now
        if abs(forward) < 0.02 and turn and self.turn_hits_a_tower(math.copysign(1.0, turn)):
            forward, turn = self.make_room(ahead, turn)
        drive(self.ctx, forward, turn)
        self.write("wall_state", self.follower.state)
        return Status.RUNNING

    def halt(self, new_status: Status) -> None:
        stop(self.ctx)

    def map_left(self) -> float | None:
        return None

    def map_ahead(self) -> float | None:
        return None

    def turn_hits_a_tower(self, sign: float) -> bool:
        return False

    def make_room(self, ahead: float, turn: float) -> tuple[float, float]:
        return 0.0, turn


@register
class FollowWallMapped(FollowWall):
    """The document's map-informed wall following: as FollowWall, with the distance error a blend of
    the left sonars' and the map's distance from the left side at the localized pose (smoother, and
    robust to a lost sonar reading), and what the robot's map has ahead counted as a wall ahead: the
    towers it built are there, and no sonar sees a tower (a localized robot following a wall drove
    into its own: traced). Runs until halted."""

    kind = "FollowWallMapped"
    reads = {"pose": "pose"}
    writes = {"wall_state": "str"}

    def map_left(self) -> float | None:
        pose = self.read("pose")
        if pose is None:
            return None
        x, y, th = pose
        half = robot_profile(self.ctx).footprint_side / 2
        grid = robot_map(self.ctx).grid
        return float(grid.clearance(x - half * math.sin(th), y + half * math.cos(th)))

    def map_ahead(self) -> float | None:
        """The map's range ahead of the front face: the nearest of rays along it, corner to corner."""
        pose = self.read("pose")
        if pose is None:
            return None
        x, y, th = pose
        half = robot_profile(self.ctx).footprint_side / 2
        c, s = math.cos(th), math.sin(th)
        side = np.linspace(-half, half, 9)  # 5 cm apart: a tower is 10 cm wide
        return float(robot_map(self.ctx).grid.cast(x + half * c - side * s, y + half * s + side * c, th, 2.0).min())

    def turn_hits_a_tower(self, sign: float) -> bool:
        """Whether turning on the spot `sign`-wise (the next 0.6 rad) sweeps the footprint, hopper and
        all, into a tower the robot built: the follower turns at a wall ahead, and a tower beside it
        lost a column to the hopper's swing (traced)."""
        pose = self.read("pose")
        if pose is None:
            return False
        x, y, th = pose
        return self._touches_a_tower(x, y, th + sign * np.linspace(0.0, 0.6, 7), TOWER_HALF_M + 0.02)

    def make_room(self, ahead: float, turn: float) -> tuple[float, float]:
        """Instead of that turn: back away a little when nothing is behind (the walls, and the towers
        as they stand), else creep on while there is room ahead; with neither, turn after all."""
        x, y, th = self.read("pose")
        bx, by = x - 0.04 * math.cos(th), y - 0.04 * math.sin(th)
        walls = footprint_cspace(self.ctx, robot_map(self.ctx).walls_grid()).without_margin()
        if walls.rear_free(bx, by, th) and not self._touches_a_tower(bx, by, [th], TOWER_HALF_BARE_M + 0.02):
            return -0.08, 0.0
        return (0.05, 0.0) if ahead > 0.12 else (0.0, turn)

    def _touches_a_tower(self, x: float, y: float, headings, half: float) -> bool:
        """Whether the footprint's outline at (x, y), at any of `headings`, comes within `half` of a
        released tower's centre (a square's half-side)."""
        towers = self.ctx.world.released_towers
        if not towers:
            return False
        outline = cspace(self.ctx).without_margin().outline
        for a in headings:
            c, s = math.cos(a), math.sin(a)
            px, py = x + c * outline[:, 0] - s * outline[:, 1], y + s * outline[:, 0] + c * outline[:, 1]
            for tx, ty, _ in towers:
                if (np.maximum(np.abs(px - tx), np.abs(py - ty)) < half).any():
                    return True
        return False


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
    with a clear way in if there is one, else any (a block by a wall leaves the way in less than the
    planner's margin, and servoing still gets it: on construction_map_2011, 1/4 rounds built with
    only clear ways, 4/4 with this); None when there is none."""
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
    clear = (p for p in poses if way_in_clear(ctx, space, (p[2][0], p[2][1]), (bx, by)))
    return next(clear, poses[0])[2]


def way_in_clear(ctx: RunContext, space: CSpace, at: tuple[float, float], block: tuple[float, float]) -> bool:
    """Whether the robot can drive straight from `at` to the block until its jaws close on it, with no
    wall in the way: visual servoing drives at the block and sees no wall (the base's corner met a
    wall's corner beside a block in a gap, again and again: traced)."""
    heading = math.atan2(block[1] - at[1], block[0] - at[0])
    grasp = robot_profile(ctx).footprint_side / 2 + 0.07  # the base's centre to the block, jaws closed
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
        0.6, unit="m", description="blocks this near the site or a released tower are a tower's", gt=0
    )
    retry_after: float = arg(
        90.0, unit="s", description="a block fetched in vain is not fetched again before this", gt=0
    )


@register
class ChooseRememberedBlock(Leaf):
    """Set the goal to a pose facing the nearest block the robot has seen but not collected (out of
    view now: seen past another it went for, or while the hopper was full), `standoff` away; from
    there the camera sees it and block collection takes over. What a bumper met counts too: it may
    be a block too near to see (one in the wall follower's lane was bumped for 120 s, never seen:
    traced). Fails when the memory holds none worth the trip. Each is fetched once per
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
    radius: float = arg(0.6, unit="m", description="blocks this near the construction site belong to a tower", gt=0)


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


@register
class GiveUpBlock(Leaf):
    """Remember that collecting the block last seen failed: where it stands, and when. Succeeds."""

    kind = "GiveUpBlock"
    reads = {"pose": "pose", "block_bearing": "float", "block_distance": "float"}
    category = "planning"

    def step(self) -> Status:
        pose = self.read("pose")
        if pose is not None and self.read("block_distance") is not None:
            bx, by = block_in_view(self, pose)
            self.ctx.world.failed_blocks.append((bx, by, self.ctx.clock.now()))
        return Status.SUCCESS


@register
class BlockNotGivenUp(_BlockInViewCheck):
    """Fail when collecting the block in view has already failed `failures` times within
    `forget_after` (it lies where the arm cannot get at it, say): better find another than try it
    all round. Succeed otherwise."""

    kind = "BlockNotGivenUp"
    Args = GivenUpArgs

    def keep(self, x: float, y: float) -> bool:
        now, a = self.ctx.clock.now(), self.args
        failed = sum(
            1
            for fx, fy, t in self.ctx.world.failed_blocks
            if now - t <= a.forget_after and math.hypot(fx - x, fy - y) <= a.near
        )
        return failed < a.failures
