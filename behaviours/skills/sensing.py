"""Turning raw readings into what the estimators use: wheel travel from encoder ticks, and range
beams (in the robot frame) from sonars and depth fiducials."""

from __future__ import annotations

import numpy as np

from ...hal.interfaces import EncoderReading, SonarReading
from ...hal.kinematics import metres_per_tick
from ...hal.profiles import CameraSpec, RobotProfile
from .depth_fiducials import DepthFiducial
from .localization import Beams


def wheel_travel(previous: EncoderReading, now: EncoderReading, profile: RobotProfile) -> tuple[float, float]:
    """Metres each wheel has rolled between two encoder readings."""
    per_tick = metres_per_tick(profile.drive)
    return (now.left_ticks - previous.left_ticks) * per_tick, (now.right_ticks - previous.right_ticks) * per_tick


def sonar_beams(reading: SonarReading, profile: RobotProfile) -> Beams:
    mounts = {m.name: m for m in profile.sonars}
    rows = [(mounts[n].x, mounts[n].y, mounts[n].theta, r) for n, r in zip(reading.names, reading.ranges, strict=True)]
    if not rows:
        return Beams.empty()
    x, y, a, r = (np.array(col, float) for col in zip(*rows, strict=True))
    n = len(r)
    return Beams(x, y, a, r, np.full(n, profile.sonar.max_range), np.full(n, profile.sonar.beam_width / 2))


def fiducial_beams(fiducials: list[DepthFiducial], camera: CameraSpec) -> Beams:
    if not fiducials:
        return Beams.empty()
    n = len(fiducials)
    return Beams(
        np.full(n, camera.x),
        np.full(n, camera.y),
        np.array([f.bearing for f in fiducials]),
        np.array([f.range for f in fiducials]),
        np.full(n, camera.depth_max * 0.98),
        np.zeros(n),
    )


def observation_beams(sonars: SonarReading, frame, profile: RobotProfile, use_fiducials: bool = True) -> Beams:
    """All the beams one tick offers the filter: the sonars, and the depth fiducials when a frame
    with depth came (a dropped frame gives the sonars alone)."""
    beams = sonar_beams(sonars, profile)
    if use_fiducials and frame is not None and frame.depth is not None:
        from .depth_fiducials import extract_fiducials

        beams = Beams.concat(beams, fiducial_beams(extract_fiducials(frame.depth, frame.spec), frame.spec))
    return beams
