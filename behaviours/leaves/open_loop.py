"""Open-loop driving leaves: the simplest motion primitives, for scripted missions and tests."""

from __future__ import annotations

from ...engine.context import need
from ...engine.registry import Leaf, LeafArgs, Status, arg, register
from ...hal.kinematics import wheel_speeds
from .access import robot_profile


class DriveArgs(LeafArgs):
    forward: float = arg(0.0, unit="m/s", description="forward speed", ge=-0.5, le=0.5)
    turn: float = arg(0.0, unit="rad/s", description="turning speed, counter-clockwise positive", ge=-3.0, le=3.0)
    seconds: float = arg(description="how long to drive", ge=0)


@register
class Drive(Leaf):
    """Drive at a set forward and turning speed for a time, then stop and succeed (open loop)."""

    kind = "Drive"
    Args = DriveArgs
    capabilities = frozenset({"drive"})
    category = "control"

    def start(self) -> None:
        d = robot_profile(self.ctx).drive
        speeds = wheel_speeds(self.args.forward, self.args.turn, d.wheel_base, d.wheel_radius)
        need(self.ctx.devices.drive, "drive").set_velocity(*speeds)
        self.end_time = self.ctx.clock.now() + self.args.seconds

    def step(self) -> Status:
        if self.ctx.clock.now() < self.end_time:
            return Status.RUNNING
        need(self.ctx.devices.drive, "drive").stop()
        return Status.SUCCESS

    def halt(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            need(self.ctx.devices.drive, "drive").stop()
