"""The collision state's leaves: detect a bump or a stall, then back up and turn."""

from __future__ import annotations

import math

from ...engine.registry import Leaf, LeafArgs, Status, arg, register
from ..skills.block_memory import CONTACT
from ..skills.control import StallDetector
from .access import block_memory, robot_profile
from .driving import drive, driving, stop
from .places import cspace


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
        from ..skills.sensing import wheel_travel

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
        forward, turn = driving(ctx).commanded if ctx.devices.drive is not None else (0.0, 0.0)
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


MIN_TURN_RAD = 0.3  # a clear turn shorter than this is not worth making: stand still instead
ESCAPE_BACK_M = 0.5  # how far a robot that cannot turn backs up, at most, to where it can


def turns_freely(space, x: float, y: float) -> bool:
    """Whether the robot at (x, y) can face every heading in `space` (turn on the spot any way)."""
    import numpy as np

    headings = np.linspace(-math.pi, math.pi, 72, endpoint=False)
    return bool(space.all_valid(np.full(72, float(x)), np.full(72, float(y)), headings))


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
            back, sign, angle = self._room(pose, back, angle, sign)
        self.back_until = now + back / self.args.speed
        self.turn = 1.2 * sign
        self.turn_until = self.back_until + angle / abs(self.turn)

    def _room(self, pose, back: float, angle: float, sign: float) -> tuple[float, float, float]:
        """Blind backing up or turning is what knocks over a tower released beside the robot: back up
        only as far as the robot's map leaves the back of the footprint (the hopper with it) clear;
        turn the way the map leaves free if only one is. If neither is, back up further, to where the
        planner can turn the robot any way, and else turn only as far as is clear."""
        planning = cspace(self.ctx)
        space = planning.without_margin()
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        free = max(self._clear_backing(space, pose, 0.0, back), default=0.0)
        bx, by = x - free * c, y - free * s
        if space.turn_valid(bx, by, th, th + sign * angle):
            return free, sign, angle
        if space.turn_valid(bx, by, th, th - sign * angle):
            return free, -sign, angle
        steps = self._clear_backing(space, pose, free, ESCAPE_BACK_M)
        escape = next((d for d in steps if turns_freely(planning, x - d * c, y - d * s)), None)
        if escape is not None:
            return escape, sign, angle
        partial = angle - 0.1
        while partial >= MIN_TURN_RAD:  # the farthest clear turn, either way
            for way in (sign, -sign):
                if space.turn_valid(bx, by, th, th + way * partial):
                    return free, way, partial
            partial -= 0.1
        return free, sign, 0.0

    @staticmethod
    def _clear_backing(space, pose, start: float, most: float):
        """The distances past `start`, in 2 cm steps up to `most`, that the robot can back up to from
        `pose` with the back of its bare footprint clear, nearest first, up to the first that is not."""
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        d = start
        while d + 0.02 <= most + 1e-9 and space.rear_free(x - (d + 0.02) * c, y - (d + 0.02) * s, th):
            d += 0.02
            yield d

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
