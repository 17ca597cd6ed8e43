"""Driving a differential base by forward and turning speed, remembering the last command (stall
detection compares it with the wheels' motion)."""

from __future__ import annotations

from ...hal.interfaces import Drive
from ...hal.kinematics import wheel_speeds
from ...hal.profiles import DriveSpec


class DriveSkill:
    """Forward (m/s) and turning (rad/s, counter-clockwise) speed through a HAL drive."""

    def __init__(self, drive: Drive, spec: DriveSpec):
        self.drive, self.spec = drive, spec
        self.commanded: tuple[float, float] = (0.0, 0.0)  # the last command: forward, turn

    def command(self, forward: float, turn: float) -> None:
        self.drive.set_velocity(*wheel_speeds(forward, turn, self.spec.wheel_base, self.spec.wheel_radius))
        self.commanded = (forward, turn)

    def stop(self) -> None:
        self.drive.stop()
        self.commanded = (0.0, 0.0)

    def driven(self, dt: float) -> float:
        """Metres forward the last command drives in `dt` seconds (by the command, not the wheels)."""
        return self.commanded[0] * dt
