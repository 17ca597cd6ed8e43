"""The arm's mechanics in simulation: servo pulses to joint angles through the profile's tables,
servo rate limits, and forward kinematics of the gripper tip in the robot frame."""

from __future__ import annotations

import math

import numpy as np

from ..hal.profiles import ArmSpec


def pulse_to_angle(table: list[tuple[float, float]], pulse_us: float) -> float:
    pulses, angles = zip(*sorted(table), strict=True)
    return float(np.interp(pulse_us, pulses, angles))


def _clamp(value: float, limit: float) -> float:
    return -limit if value < -limit else limit if value > limit else value


def angle_to_pulse(table: list[tuple[float, float]], angle: float) -> float:
    pairs = sorted(table, key=lambda p: p[1])
    pulses, angles = zip(*pairs, strict=True)
    return float(np.interp(angle, angles, pulses))


def tip_position(arm: ArmSpec, phi0: float, phi1: float) -> tuple[float, float]:
    """Gripper tip (x forward, z up) in the robot frame.

    The design document's convention: phi0 is link 1's angle below the horizontal (towards the
    ground) and phi1 link 2's further bend, so link 2 points phi0 + phi1 below the horizontal."""
    ex = arm.shoulder_x + arm.l1 * math.cos(phi0)
    ez = arm.shoulder_z - arm.l1 * math.sin(phi0)
    return ex + arm.l2 * math.cos(phi0 + phi1), ez - arm.l2 * math.sin(phi0 + phi1)


class SimArm:
    """Joint angles that follow the commanded pulses at the servos' top rate."""

    def __init__(self, arm: ArmSpec):
        self.spec = arm
        self.target = [
            angle_to_pulse(arm.shoulder_table, 2.0),
            angle_to_pulse(arm.elbow_table, 2.4),
            arm.gripper_open_us,
        ]
        self.phi0 = pulse_to_angle(arm.shoulder_table, self.target[0])
        self.phi1 = pulse_to_angle(arm.elbow_table, self.target[1])
        self.gripper_us = arm.gripper_open_us
        self.gripper_rate_us = abs(arm.gripper_open_us - arm.gripper_closed_us) / 0.3  # about 0.3 s to close

        self._goal = (self.phi0, self.phi1)
        self.moving = False
        self._tip = tip_position(arm, self.phi0, self.phi1)

    def command(self, shoulder_us: float, elbow_us: float, gripper_us: float) -> None:
        self.target = [float(shoulder_us), float(elbow_us), float(gripper_us)]
        self._goal = (
            pulse_to_angle(self.spec.shoulder_table, shoulder_us),
            pulse_to_angle(self.spec.elbow_table, elbow_us),
        )
        self.moving = True

    def step(self, dt: float) -> None:
        """Move each servo towards its goal at its top rate (plain floats: this runs every physics step)."""
        if not self.moving:
            return
        rate = self.spec.max_rate * dt
        d0, d1 = self._goal[0] - self.phi0, self._goal[1] - self.phi1
        dg = self.target[2] - self.gripper_us
        self.phi0 += _clamp(d0, rate)
        self.phi1 += _clamp(d1, rate)
        self.gripper_us += _clamp(dg, self.gripper_rate_us * dt)
        self.moving = abs(d0) > rate or abs(d1) > rate or abs(dg) > self.gripper_rate_us * dt
        self._tip = tip_position(self.spec, self.phi0, self.phi1)

    @property
    def pulses(self) -> tuple[float, float, float]:
        return (
            angle_to_pulse(self.spec.shoulder_table, self.phi0),
            angle_to_pulse(self.spec.elbow_table, self.phi1),
            self.gripper_us,
        )

    @property
    def closed(self) -> bool:
        """Past the midpoint between open and closed."""
        mid = (self.spec.gripper_open_us + self.spec.gripper_closed_us) / 2
        return (self.gripper_us - mid) * (self.spec.gripper_closed_us - mid) > 0

    def tip(self) -> tuple[float, float]:
        """The gripper tip (x forward, z up) in the robot frame, as of the last step."""
        return self._tip
