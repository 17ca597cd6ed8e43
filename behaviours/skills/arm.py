"""Arm skill: the design document's inverse kinematics, the servo calibration tables, reachability.

The document's convention (its Figure 6): x is forward from the shoulder and z is measured
*downwards* from it; phi0 is link 1's angle below the horizontal and phi1 link 2's further bend:

    phi0 = atan(z / x) - acos((x^2 + z^2 + L1^2 - L2^2) / (2 L1 sqrt(x^2 + z^2)))
    phi1 = pi - acos((L1^2 + L2^2 - x^2 - z^2) / (2 L1 L2))

with phi1 > 0 choosing one of the two solutions. atan(z/x) is taken as atan2(z, x) so that targets
behind the shoulder (the funnel) come out in the right quadrant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...hal.profiles import ArmSpec


@dataclass(frozen=True)
class ArmPulses:
    shoulder_us: float
    elbow_us: float


def inverse_kinematics(arm: ArmSpec, x: float, z_down: float) -> tuple[float, float] | None:
    """(phi0, phi1) that put the gripper tip at (x, z_down) from the shoulder, or None out of reach."""
    r2 = x * x + z_down * z_down
    r = math.sqrt(r2)
    if r < 1e-9 or r > arm.l1 + arm.l2 or r < abs(arm.l1 - arm.l2):
        return None
    a = (r2 + arm.l1**2 - arm.l2**2) / (2 * arm.l1 * r)
    b = (arm.l1**2 + arm.l2**2 - r2) / (2 * arm.l1 * arm.l2)
    phi0 = math.atan2(z_down, x) - math.acos(max(-1.0, min(1.0, a)))
    phi1 = math.pi - math.acos(max(-1.0, min(1.0, b)))
    if phi1 <= 0:
        return None
    return phi0, phi1


def _interp(table: list[tuple[float, float]], angle: float) -> float | None:
    pairs = sorted(table, key=lambda p: p[1])
    pulses, angles = zip(*pairs, strict=True)
    if not angles[0] - 1e-9 <= angle <= angles[-1] + 1e-9:
        return None
    import numpy as np  # on first use: checking a mission loads this module, and needs no numpy

    return float(np.interp(angle, angles, pulses))


def pulses_for(arm: ArmSpec, phi0: float, phi1: float) -> ArmPulses | None:
    """Servo pulses for joint angles through the calibration tables; None outside the servos' range."""
    shoulder = _interp(arm.shoulder_table, phi0)
    elbow = _interp(arm.elbow_table, phi1)
    if shoulder is None or elbow is None:
        return None
    return ArmPulses(shoulder, elbow)


def reach(arm: ArmSpec, x_robot: float, z_robot: float) -> ArmPulses | None:
    """Pulses that put the tip at a point of the robot frame (x forward, z up from the floor), or
    None when the point is out of the arm's reach or its servos' range."""
    angles = inverse_kinematics(arm, x_robot - arm.shoulder_x, arm.shoulder_z - z_robot)
    return pulses_for(arm, *angles) if angles is not None else None
