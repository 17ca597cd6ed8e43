"""The design document's calibration procedures, writing into a robot profile file.

- sonar: the operator places the robot at measured distances from a wall (or lets it back off by
  `drive_step` between readings) and types each distance; a least-squares line maps the board's
  range onto the true one (`sonar.scale`, `sonar.offset`), and the readings' span and scatter give
  the outlier range (`sonar.min_range`, `sonar.max_range`) and `sonar.noise_sd`.
- vision: HSV thresholds per colour, in `calibrate_vision`.
- servo: the pulse/angle table of a joint (`arm.shoulder_table`, `arm.elbow_table`): the arm is
  sent to a series of pulses and the operator types the angle measured at each.

Every procedure takes `ask` (a prompt that returns the operator's answer) and `say`, so it runs the
same in a terminal, through a pseudo-terminal in a test, or from a script.
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..common.errors import UserError
from ..hal.profiles import RobotProfile, load_profile

Ask = Callable[[str], str]
Say = Callable[[str], None]


def save_profile(profile: RobotProfile, path: Path) -> None:
    """Write a profile file (the whole profile, so it loads on its own): written beside it, loaded
    back, and only then put in its place, so an invalid profile is never left behind."""
    data = profile.model_dump(mode="json", exclude_none=True)
    text = f"# robot profile {profile.name}, written by shelterbot calibrate\n" + yaml.safe_dump(
        data, sort_keys=False, default_flow_style=None
    )
    tmp = path.with_name(path.stem + ".part.yaml")
    tmp.write_text(text, encoding="utf-8")
    try:
        load_profile(str(tmp))  # what was written must load
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(path)


def _number(ask: Ask, say: Say, prompt: str) -> float | None:
    while True:
        answer = ask(prompt).strip()
        if not answer:
            return None
        try:
            return float(answer)
        except ValueError:
            say(f"'{answer}' is not a number; type it again, or press Enter to finish")


# ---- sonar ----------------------------------------------------------------------------------


def _sample_sonars(hal: Any, names: tuple[str, ...], samples: int) -> list[float]:
    values = []
    for _ in range(samples):
        reading = hal.devices["sonars"].read()
        values += [reading[n] for n in names if math.isfinite(reading[n])]
        hal.clock.sleep_until(hal.clock.now() + 0.07)
    return values


def _drive_back(hal: Any, profile: RobotProfile, distance: float) -> None:
    """Reverse straight by `distance` metres, measured on the encoders."""
    from ..behaviours.skills.sensing import wheel_travel

    start = hal.devices["encoders"].read()
    speed = -0.1 / profile.drive.wheel_radius
    hal.devices["drive"].set_velocity(speed, speed)
    deadline = hal.clock.now() + 4 * distance / 0.1 + 2
    try:
        while hal.clock.now() < deadline:
            hal.clock.sleep_until(hal.clock.now() + 0.05)
            left, right = wheel_travel(start, hal.devices["encoders"].read(), profile)
            if -(left + right) / 2 >= distance:
                break
    finally:
        hal.devices["drive"].stop()
    hal.clock.sleep_until(hal.clock.now() + 0.5)  # let it settle before the next readings


SCALE_RANGE = (0.5, 2.0)  # a sonar reads its range in metres, give or take: outside this, the fit is not one
MIN_R2 = 0.95


def _check_fit(read: np.ndarray, measured: np.ndarray) -> None:
    """Refuse readings that do not follow the measured distances (a sonar not facing the wall)."""
    hint = "face the sonars square to a wall, measure again at each distance; the profile was not changed"
    if float(np.ptp(read)) < 0.2 * float(np.ptp(measured)):
        what = (
            f"the sonars read {read.min():.3f}-{read.max():.3f} m while the distances went "
            f"{measured.min():.3f}-{measured.max():.3f} m"
        )
        raise UserError.single("sonar", "bad-fit", what, hint)
    scale, offset = np.polyfit(read, measured, 1)
    r2 = 1 - float(np.sum((measured - (scale * read + offset)) ** 2)) / max(
        float(np.sum((measured - measured.mean()) ** 2)), 1e-12
    )
    if not SCALE_RANGE[0] <= scale <= SCALE_RANGE[1] or r2 < MIN_R2:
        what = f"the readings do not follow the distances (scale {scale:.4f}, fit R² {r2:.2f})"
        raise UserError.single("sonar", "bad-fit", what, hint)


def calibrate_sonar(
    hal: Any,
    profile: RobotProfile,
    ask: Ask,
    say: Say,
    sonars: tuple[str, ...] = ("left_front", "left_rear"),
    samples: int = 15,
    drive_step: float | None = None,
) -> RobotProfile:
    unknown = [n for n in sonars if n not in {m.name for m in profile.sonars}]
    if unknown:
        raise UserError.single("--sonars", "bad-sonar", f"the profile has no sonar {unknown[0]}")
    rows: list[tuple[float, float, float]] = []  # (measured, median reading, reading sd)
    say(f"sonar calibration of {', '.join(sonars)}: place the robot so that they face a wall")
    while True:
        measured = _number(ask, say, "measured distance to the wall in metres (Enter to finish): ")
        if measured is None:
            break
        values = _sample_sonars(hal, sonars, samples)
        if len(values) < samples // 2:
            say(f"only {len(values)} valid readings there: too near or too far; try another distance")
        else:
            median = statistics.median(values)
            spread = statistics.pstdev(values)
            rows.append((measured, median, spread))
            say(f"  {measured:.3f} m: the sonars read {median:.3f} m (sd {spread * 1000:.1f} mm, {len(values)} values)")
        if drive_step:
            _drive_back(hal, profile, drive_step)
            say(f"  backed off by {drive_step:.2f} m")
    if len({round(m, 3) for m, _, _ in rows}) < 2:
        raise UserError.single("sonar", "too-few", "calibration needs readings at two distances at least")
    measured = np.array([r[0] for r in rows])
    read = np.array([r[1] for r in rows])
    _check_fit(read, measured)
    scale, offset = np.polyfit(read, measured, 1)
    residual = measured - (scale * read + offset)
    noise = max(float(np.sqrt(np.mean(residual**2))), float(np.mean([r[2] for r in rows])), 0.002)
    sonar = profile.sonar.model_copy(
        update={
            "scale": round(float(scale), 5),
            "offset": round(float(offset), 5),
            "min_range": round(max(0.0, float(measured.min()) * 0.8), 3),
            "max_range": round(max(float(measured.max()) * 1.2, profile.sonar.max_range), 3),
            "noise_sd": round(noise, 4),
        }
    )
    say(
        f"fit: range = {sonar.scale:.4f} x reading {sonar.offset:+.4f} m; residual {noise * 1000:.1f} mm; "
        f"valid from {sonar.min_range:.2f} to {sonar.max_range:.2f} m"
    )
    return profile.model_copy(update={"sonar": sonar})


# ---- servos ---------------------------------------------------------------------------------


def calibrate_servo(
    hal: Any,
    profile: RobotProfile,
    ask: Ask,
    say: Say,
    joint: str = "shoulder",
    pulses: tuple[int, ...] = (600, 1000, 1400, 1800, 2200),
    settle_s: float = 1.5,
) -> RobotProfile:
    if profile.arm is None:
        raise UserError.single("calibrate", "no-arm", f"robot profile {profile.name} has no arm")
    if joint not in ("shoulder", "elbow"):
        raise UserError.single("--joint", "bad-joint", f"no joint '{joint}'", "calibrate shoulder or elbow")
    arm = hal.devices["arm"]
    now = arm.read()
    table = []
    say(f"servo calibration of the {joint}: the arm moves to each pulse; measure the joint's angle")
    for pulse in pulses:
        shoulder, elbow = (pulse, now.elbow_us) if joint == "shoulder" else (now.shoulder_us, pulse)
        arm.command(shoulder, elbow, now.gripper_us)
        hal.clock.sleep_until(hal.clock.now() + settle_s)
        angle = _number(ask, say, f"{joint} at {pulse} us: its angle in degrees (Enter to skip): ")
        if angle is not None:
            table.append((float(pulse), round(math.radians(angle), 4)))
    arm.command(now.shoulder_us, now.elbow_us, now.gripper_us)
    if len(table) < 2:
        raise UserError.single("servo", "too-few", "a pulse/angle table needs two measured pulses at least")
    steps = [b - a for (_, a), (_, b) in itertools.pairwise(table)]
    if not (all(d > 0 for d in steps) or all(d < 0 for d in steps)):
        raise UserError.single(
            "servo", "not-monotonic", "the angles do not rise (or fall) with the pulse: measure again"
        )
    say(f"  {joint}_table: {[[int(p), a] for p, a in table]}")
    return profile.model_copy(update={"arm": profile.arm.model_copy(update={f"{joint}_table": table})})
