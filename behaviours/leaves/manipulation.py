"""Block collection and shelter construction: visual servoing to a block, the arm's grasp
sequence, the hopper's flipper and the tower's release. Leaves over the arm skill (`arm.py`), the
vision skill and the HAL's arm, hopper and drive."""

from __future__ import annotations

import math
from typing import Literal

from ...engine.context import need
from ...engine.registry import Leaf, LeafArgs, Status, arg, register
from ..skills.control import Pid
from ..skills.grasp import Grasp, pose_pulses, pose_target, settled
from .access import robot_profile
from .driving import drive, driving, stop
from .places import TOWER_HALF_M, near_a_tower, tower_in_the_way, tower_places


class ArmPoseArgs(LeafArgs):
    pose: Literal["ready", "carry", "stow", "funnel"] = arg("ready", description="where to put the gripper")
    gripper: Literal["open", "closed", "keep"] = arg("keep", description="the gripper at that pose")


@register
class MoveArm(Leaf):
    """Move the gripper to a named pose by the document's inverse kinematics and the servo
    calibration tables; runs until the servos read back the commanded pulses, then succeeds. Fails
    when the pose is out of reach."""

    kind = "MoveArm"
    Args = ArmPoseArgs
    capabilities = frozenset({"arm", "gripper"})
    category = "manipulation"

    def start(self) -> None:
        arm = robot_profile(self.ctx).arm
        device = need(self.ctx.devices.arm, "arm")
        gripper = {"open": arm.gripper_open_us, "closed": arm.gripper_closed_us, "keep": device.read().gripper_us}[
            self.args.gripper
        ]
        self.target = pose_pulses(arm, self.args.pose, gripper)
        if self.target is not None:
            device.command(*self.target)

    def step(self) -> Status:
        if self.target is None:
            return Status.FAILURE
        return Status.SUCCESS if settled(need(self.ctx.devices.arm, "arm").read(), self.target) else Status.RUNNING


class ApproachArgs(LeafArgs):
    speed: float = arg(0.12, unit="m/s", description="approach speed while the block is in view", gt=0, le=0.3)
    creep: float = arg(0.05, unit="m/s", description="speed once aligned, until the gripper's switch", gt=0, le=0.2)
    aligned_within: float = arg(0.06, unit="rad", description="bearing that counts as centred", gt=0)
    blind_distance: float = arg(0.6, unit="m", description="creep straight on once the block is this near", gt=0)
    kp: float = arg(1.6, description="turn rate per radian of bearing", gt=0)
    tower_radius: float = arg(
        0.3, unit="m", description="blocks this near the site or a released tower are a tower's: not servoed at", gt=0
    )


class ApproachBlockArgs(ApproachArgs):
    slow_within: float = arg(
        0.08, unit="m", description="once aligned, creep from this far short of the jaws (by the pose estimate)", ge=0
    )
    overshoot: float = arg(
        0.15, unit="m", description="once aligned, give up this far past where the block should meet the jaws", gt=0
    )


@register
class ApproachBlock(Leaf):
    """Visual servoing, the document's two states: Align With Block (PID on the blob's bearing while
    approaching slowly) and Block Aligned (straight on, the block now below the camera's view, at the
    approach speed by the pose estimate and then creeping, until the gripper's bump switch closes). Runs;
    succeeds on the switch; fails when the block is lost from view before it was aligned, when a
    front bumper closes first, when it drove `overshoot` past where the block should have met the
    jaws, or when driving on would hit a tower released beside the block. Put a timeout round it."""

    kind = "ApproachBlock"
    Args = ApproachBlockArgs
    optional_reads = {"pose": "pose"}
    writes = {"block_visible": "bool"}
    capabilities = frozenset({"camera", "drive", "gripper"})
    category = "manipulation"

    uses_gripper = True

    def start(self) -> None:
        self.aligned = False
        self.pid = Pid(self.args.kp, 0.0, 0.05, limit=0.8)
        self.last_t = self.ctx.clock.now()
        self.missed = 0
        self.ahead = 0.0  # the block's distance ahead when last seen (m)
        self.aligned_at: tuple[float, float] | None = None  # where the robot was when it aligned
        self.to_jaws = 0.0  # the block's distance ahead of the open jaws then (m)
        self.blind = 0.0  # metres driven since it aligned, by the drive's commands

    def _tower_ahead(self, distance: float) -> bool:
        pose = self.read("pose")
        towers = self.ctx.world.released_towers
        if pose is None or not towers:
            return False
        return tower_in_the_way(pose, distance, robot_profile(self.ctx).footprint_side / 2, towers)

    def _blind_speed(self) -> float:
        """The aligned robot's speed: the approach speed while, by the pose estimate since it aligned,
        the block is more than `slow_within` short of the open jaws; the creep from there, or without a pose."""
        pose = self.read("pose")
        if pose is None or self.aligned_at is None:
            return self.args.creep
        left = self.to_jaws - math.hypot(pose[0] - self.aligned_at[0], pose[1] - self.aligned_at[1])
        return self.args.speed if left > self.args.slow_within else self.args.creep

    def step(self) -> Status:
        ctx = self.ctx
        now = ctx.clock.now()
        dt, self.last_t = now - self.last_t, now
        bumpers = ctx.read("bumpers")
        if self.uses_gripper and bumpers.gripper:
            stop(ctx)
            return Status.SUCCESS
        if bumpers.any_front:  # the base hit something before the block reached the jaws
            stop(ctx)
            return Status.FAILURE
        if self._tower_ahead(self.args.blind_distance if self.aligned else self.ahead):
            stop(ctx)  # servoing on would push the base's corner into a tower standing by the block
            return Status.FAILURE
        if self.aligned:
            self.blind += driving(ctx).driven(dt)
            if self.blind > self.to_jaws + self.args.overshoot:  # no block met the jaws: pushed aside, or none
                stop(ctx)
                return Status.FAILURE
            drive(ctx, self._blind_speed(), 0.0)
            return Status.RUNNING
        frame = ctx.read("camera")
        if frame is None:  # a dropped frame is no news: the last command stands (counted as misses, four
            return Status.RUNNING  # in a row gave the block up: 0.8% a tick at 30% drops)
        found = self._loose_in_view(frame)
        if not found:
            self.missed += 1
            if self.missed > 3:
                stop(ctx)
                return Status.FAILURE
            return Status.RUNNING
        self.missed = 0
        x, y = found[0].position_in_robot(frame.spec)
        self.ahead = math.hypot(x, y)
        bearing = math.atan2(y, x)  # from the robot's centre, not the camera
        turn = self.pid(bearing, dt)
        near = self.ahead < self.args.blind_distance
        if near and abs(bearing) < self.args.aligned_within:
            self.aligned = True
            pose = self.read("pose")
            self.aligned_at = None if pose is None else (pose[0], pose[1])
            self.to_jaws = self.ahead - pose_target(robot_profile(ctx).arm, "ready")[0]
            drive(ctx, self._blind_speed(), 0.0)
            return Status.RUNNING
        forward = self.args.speed if abs(bearing) < 0.3 else 0.0
        drive(ctx, forward if not near else self.args.creep, turn)
        return Status.RUNNING

    def _loose_in_view(self, frame) -> list:
        """The loose blocks the detector finds in the frame (a tower's left out); written to block_visible."""
        from ..skills.block_detection import detect_blocks  # OpenCV on first use, not on import

        found = detect_blocks(frame.rgb, frame.depth, frame.spec, robot_profile(self.ctx).vision)
        found = self._loose(found, frame.spec) if found else found
        self.write("block_visible", bool(found))
        return found

    def _loose(self, found: list, spec) -> list:
        """The blocks in `found` that are not a tower's (the detector's nearest block can change
        during the approach; a tower must never become the target). Without a pose, all of them."""
        pose = self.read("pose")
        if pose is None:
            return found
        towers = tower_places(self.ctx)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        loose = []
        for b in found:
            bx, by = b.position_in_robot(spec)
            if not near_a_tower(towers, pose[0] + c * bx - s * by, pose[1] + s * bx + c * by, self.args.tower_radius):
                loose.append(b)
        return loose

    def halt(self, new_status: Status) -> None:
        stop(self.ctx)


class GraspArgs(LeafArgs):
    hold_s: float = arg(0.4, unit="s", description="time for the jaws to close", gt=0)


@register
class GraspBlock(Leaf):
    """The grasp sequence after the approach: close on the block, lift, move over the funnel,
    release. Runs; succeeds when the block went in (the gripper switch saw it held through the lift),
    counting it in blocks_stored and in its column; fails otherwise."""

    kind = "GraspBlock"
    Args = GraspArgs
    reads = {"blocks_stored": "int", "column_counts": "list", "flipper": "str"}
    optional_reads = {"pose": "pose"}
    writes = {"blocks_stored": "int", "column_counts": "list", "last_release_s": "float"}
    capabilities = frozenset({"arm", "gripper", "hopper"})
    category = "manipulation"

    def start(self) -> None:
        arm = need(self.ctx.devices.arm, "arm")
        self.grasp = Grasp(arm, robot_profile(self.ctx).arm, self.args.hold_s, self.ctx.clock.now())

    def step(self) -> Status:
        now = self.ctx.clock.now()
        event = self.grasp.step(now, lambda: self.ctx.read("bumpers").gripper)
        if event == "dropped":
            return Status.FAILURE
        if event == "lifted":
            self._forget_the_block()
        if event != "released":
            return Status.RUNNING
        counts = list(self.read("column_counts") or [0, 0])
        counts[0 if self.read("flipper") == "A" else 1] += 1
        self.write("column_counts", counts)
        self.write("blocks_stored", self.read("blocks_stored") + 1)
        self.write("last_release_s", now)
        return Status.SUCCESS

    def _forget_the_block(self) -> None:
        """It is in the jaws now, not on the floor: out of the block memory (ahead of the base)."""
        pose = self.read("pose")
        if pose is not None:
            from .access import block_memory

            ahead = robot_profile(self.ctx).footprint_side / 2 + 0.08
            block_memory(self.ctx).forget_near(pose[0] + ahead * math.cos(pose[2]), pose[1] + ahead * math.sin(pose[2]))


class FlipperArgs(LeafArgs):
    delay: float = arg(2.0, unit="s", description="wait after the release before changing side", ge=0)


@register
class SwitchFlipper(Leaf):
    """The document's flipper rule: `delay` after a release it has not switched for, change to the
    other column (A: right, B: left), then succeed; runs until then. Repeated beside the tasks, it
    is the hopper's servo code: the robot drives on while the block settles."""

    kind = "SwitchFlipper"
    Args = FlipperArgs
    reads = {"flipper": "str", "last_release_s": "float", "flipper_switched_s": "float"}
    writes = {"flipper": "str", "flipper_switched_s": "float"}
    capabilities = frozenset({"hopper"})
    category = "manipulation"

    def step(self) -> Status:
        released = self.read("last_release_s")
        if released <= self.read("flipper_switched_s") or self.ctx.clock.now() - released < self.args.delay:
            return Status.RUNNING
        side = "B" if self.read("flipper") == "A" else "A"
        need(self.ctx.devices.hopper, "hopper").set_flipper(side)
        self.write("flipper", side)
        self.write("flipper_switched_s", released)
        return Status.SUCCESS


class DeployArgs(LeafArgs):
    distance: float = arg(0.35, unit="m", description="how far to drive forward with the door open", gt=0)
    speed: float = arg(0.1, unit="m/s", description="how fast", gt=0, le=0.3)


class _ReleaseDrivingOn(Leaf):
    """Open something at the back, drive forward a set distance (what was held stays behind), close
    it again: the shared motion of both designs' construction."""

    def set_open(self, open_: bool) -> None:
        raise NotImplementedError

    def finished(self) -> None:
        """Book-keeping once closed again."""

    def start(self) -> None:
        self.set_open(True)
        self.until = self.ctx.clock.now() + self.args.distance / self.args.speed

    def step(self) -> Status:
        if self.ctx.clock.now() < self.until:
            drive(self.ctx, self.args.speed, 0.0)
            return Status.RUNNING
        stop(self.ctx)
        self.set_open(False)
        self.finished()
        return Status.SUCCESS

    def halt(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            stop(self.ctx)


@register
class DeployTower(_ReleaseDrivingOn):
    """Construct: open the hopper's door, drive forward a set distance (the stacks stay standing
    behind), close the door. Runs, then succeeds; empties the hopper's counts."""

    kind = "DeployTower"
    Args = DeployArgs
    writes = {"blocks_stored": "int", "column_counts": "list", "towers_built": "int"}
    reads = {"towers_built": "int"}
    optional_reads = {"pose": "pose"}
    capabilities = frozenset({"hopper", "drive"})
    category = "manipulation"

    def set_open(self, open_: bool) -> None:
        need(self.ctx.devices.hopper, "hopper").set_door(open_)
        if open_:
            self.tower_at = self._tower_position()

    def _tower_position(self) -> tuple[float, float] | None:
        pose = self.read("pose")
        hopper = robot_profile(self.ctx).hopper
        if pose is None or hopper is None:
            return None
        return pose[0] + hopper.x * math.cos(pose[2]), pose[1] + hopper.x * math.sin(pose[2])

    def finished(self) -> None:
        self.write("blocks_stored", 0)
        self.write("column_counts", [0, 0])
        self.write("towers_built", self.read("towers_built") + 1)
        if self.tower_at is not None and self.ctx.prior_map is not None:
            from .access import robot_map

            x, y = self.tower_at
            heading = self.read("pose")[2]
            self.ctx.world.released_towers.append((x, y, heading))  # for ChooseSite's beside_last
            r = TOWER_HALF_M
            robot_map(self.ctx).add_obstacle([(x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)])


class DriveOverArgs(ApproachArgs):
    centred_within: float = arg(
        0.008, unit="m", description="the block's offset from the channel's centre line that counts as lined up", gt=0
    )
    overshoot: float = arg(
        0.12, unit="m", description="creep this far past where the block was when it came near, then give up", gt=0
    )
    slow_within: float = arg(
        0.1,
        unit="m",
        description="below the view, drive at the approach speed until the block is this far short of the channel",
        ge=0,
    )


CHANNEL_TAKES_AT_M = 0.05  # a block is taken in once it is this far ahead of the robot's centre (and on its line)


@register
class DriveOverBlock(ApproachBlock):
    """The alternate design's collection: line up on the block in view and drive over it until the
    channel under the base takes it in. Near the block it turns on the spot until the block is on
    the channel's centre line, and it steers on while the block is in view. Runs; succeeds when the
    channel's count goes up; fails when the block is lost from view before it was lined up, when a
    front bumper closes (a skirt pushes the block), or when it drove past the block's place."""

    kind = "DriveOverBlock"
    Args = DriveOverArgs
    uses_gripper = False
    writes = {"block_visible": "bool", "blocks_stored": "int"}
    reads = {"blocks_stored": "int"}
    capabilities = frozenset({"camera", "drive", "drive_over"})

    def start(self) -> None:
        super().start()
        self.count = need(self.ctx.devices.channel, "channel").count()
        self.crept = 0.0  # metres driven on, lined up, since the block came near
        self.near_at: float | None = None  # the block's distance when it first came near
        self.target: tuple[float, float] | None = None  # where the block was last seen (robot frame)
        self.crept_when_seen = 0.0  # the creep count at that sighting

    def _same_block(self, seen: list[tuple[float, float]]) -> tuple[float, float] | None:
        """The nearest block seen; once near, only the one followed, where it was or nearer (a blob
        cut by the frame's lower edge reads farther than it is, and another block must not take its
        place as it slides below the view)."""
        if self.target is None or self.target[0] >= self.args.blind_distance:
            return seen[0]
        tx, ty = self.target
        best = None
        for x, y in seen:
            near = min(x, tx)
            lateral = near * y / x if x > 0 else math.inf  # on the same bearing, at the nearer distance
            if abs(lateral - ty) < 0.04 and (best is None or abs(lateral - ty) < abs(best[1] - ty)):
                best = (near, lateral)
        return best

    def step(self) -> Status:
        ctx = self.ctx
        if need(ctx.devices.channel, "channel").count() > self.count:
            stop(ctx)
            self.write("blocks_stored", self.read("blocks_stored") + 1)
            return Status.SUCCESS
        now = ctx.clock.now()
        dt, self.last_t = now - self.last_t, now
        if ctx.read("bumpers").any_front or self._tower_ahead(self.ahead):
            stop(ctx)
            return Status.FAILURE
        frame = ctx.read("camera")
        if frame is None:  # no news: the last command stands
            return Status.RUNNING
        found = self._loose_in_view(frame)
        target = self._same_block([b.position_in_robot(frame.spec) for b in found]) if found else None
        if target is not None:
            self.missed = 0
            x, y = self.target = target
            self.crept_when_seen = self.crept
            self.ahead = math.hypot(x, y)
            turn = self.pid(math.atan2(y, x), dt)
            if self.ahead >= self.args.blind_distance:
                drive(ctx, self.args.speed if abs(math.atan2(y, x)) < 0.3 else 0.0, turn)
                return Status.RUNNING
            if self.near_at is None:
                self.near_at = self.ahead
            self.aligned = abs(y) <= self.args.centred_within
            drive(ctx, self.args.creep if self.aligned else 0.0, turn)  # off the line: turn on the spot
            return self._creeping(dt)
        if not self.aligned:
            self.missed += 1
            if self.missed > 3:
                stop(ctx)
                return Status.FAILURE
            return Status.RUNNING
        drive(ctx, self._lined_up_speed(), 0.0)  # below the view now: straight on over it
        return self._creeping(dt)

    def _lined_up_speed(self) -> float:
        """Below the view: the approach speed while the block, by its last sighting and the creep
        since, is more than `slow_within` short of where the channel takes it; the creep from there."""
        left = self.target[0] - (self.crept - self.crept_when_seen) - CHANNEL_TAKES_AT_M
        return self.args.speed if left > self.args.slow_within else self.args.creep

    def _creeping(self, dt: float) -> Status:
        """Count the creep; fail once it went past where the block was when it came near (the channel
        should have taken it by then: what was followed was no block, or the block was pushed aside)."""
        if self.aligned:
            self.crept += driving(self.ctx).driven(dt)
        if self.near_at is not None and self.crept > self.near_at + self.args.overshoot:
            stop(self.ctx)
            return Status.FAILURE
        return Status.RUNNING


class ReleaseArgs(LeafArgs):
    distance: float = arg(0.5, unit="m", description="how far to drive forward with the rear wall up", gt=0)
    speed: float = arg(0.1, unit="m/s", description="how fast", gt=0, le=0.3)


@register
class ReleaseChannel(_ReleaseDrivingOn):
    """The alternate design's construction: lift the channel's rear wall, drive forward (the blocks
    stay behind as a one-block-high wall), lower the wall. Runs, then succeeds."""

    kind = "ReleaseChannel"
    Args = ReleaseArgs
    writes = {"blocks_stored": "int"}
    capabilities = frozenset({"drive", "drive_over"})
    category = "manipulation"

    def set_open(self, open_: bool) -> None:
        need(self.ctx.devices.channel, "channel").set_rear_wall(open_)

    def finished(self) -> None:
        self.write("blocks_stored", 0)
