"""`shelterbot teleop`: drive the robot from the keyboard in a terminal.

Keys: `w` forward, `s` back, `a` turn left, `d` turn right, space stop, `+`/`-` faster/slower,
`q` quit. While it moves it prints a line at every step (10 a second): the command, the odometry
from the encoders, and the particle filter's pose on the prior map (sonars, and the depth fiducials
when there is a camera with depth), so an operator sees at once whether the filter keeps up; while
it stands still, only when the estimate moves or every few seconds. The pose starts where the
operator says (`--start`); without it, the simulated robot starts at the map's start and a real one
is localized over the whole map, its odometry counted from where it stands. On `q`, Ctrl-C or the
end of input every actuator stops and the terminal is given back as it was.
"""

from __future__ import annotations

import math
import os
import select
import sys
import termios
import tty
from collections.abc import Callable
from typing import Any, TextIO

import numpy as np

from ..behaviours.skills.localization import LocalizationParams, ParticleFilter
from ..behaviours.skills.sensing import observation_beams, wheel_travel
from ..hal.kinematics import dead_reckon, wheel_speeds
from ..maps.grid import OccupancyGrid

KEYS = {"w": (1, 0), "s": (-1, 0), "a": (0, 1), "d": (0, -1), " ": (0, 0)}


class Teleop:
    """The driving loop, apart from the terminal (so it can be tested with any input)."""

    def __init__(
        self,
        hal: Any,
        profile: Any,
        prior_map: Any,
        seed: int = 0,
        speed: float = 0.2,
        turn: float = 0.8,
        start: tuple[float, float, float] | None = None,
    ):
        """`start` is where the robot stands on the map; None: unknown, localized over the whole map."""
        self.hal = hal
        self.profile = profile
        self.speed = speed
        self.turn = turn
        self.command = (0, 0)
        grid = OccupancyGrid.from_map(prior_map, include_hidden=False)
        self.filter = ParticleFilter(grid, LocalizationParams(particles=500), np.random.default_rng(seed))
        if start is None:
            self.odometry = [0.0, 0.0, 0.0]  # from where it stands
            self.filter.reset_uniform()
        else:
            self.odometry = list(start)
            self.filter.reset_at(tuple(start))
        self._last = None

    def key(self, key: str) -> bool:
        """Apply one key; False means quit."""
        if key == "q":
            return False
        if key in KEYS:
            self.command = KEYS[key]
        elif key == "+":
            self.speed = min(self.speed * 1.25, self.profile.drive.speed_limit)
        elif key == "-":
            self.speed = max(self.speed / 1.25, 0.05)
        return True

    def step(self) -> str:
        """Send the command, read the sensors, update odometry and the filter; return the status line."""
        d = self.profile.drive
        forward, turning = self.command
        v, w = forward * self.speed, turning * self.turn
        self.hal.devices["drive"].set_velocity(*wheel_speeds(v, w, d.wheel_base, d.wheel_radius))
        enc = self.hal.devices["encoders"].read()
        if self._last is not None:
            dl, dr = wheel_travel(self._last, enc, self.profile)
            self.odometry = list(dead_reckon(tuple(self.odometry), dl, dr, d.wheel_base))
            self.filter.predict(dl, dr, d.wheel_base)
        self._last = enc
        camera = self.hal.devices.get("camera")
        frame = camera.read() if camera is not None else None
        beams = observation_beams(self.hal.devices["sonars"].read(), frame, self.profile)
        self.filter.update(beams, enc.t)
        pose, _ = self.filter.estimate()
        x, y, th = self.odometry
        lost = " LOST" if self.filter.is_lost(enc.t) else ""
        name = {(1, 0): "forward", (-1, 0): "back", (0, 1): "left", (0, -1): "right"}.get(self.command, "stop")
        return (
            f"t={enc.t:7.2f}  {name:<7} v={self.speed:.2f}  odom x={x:6.3f} y={y:6.3f} th={math.degrees(th):7.1f}"
            f"  pose x={pose[0]:6.3f} y={pose[1]:6.3f} th={math.degrees(pose[2]):7.1f}{lost}"
        )

    def stop(self) -> None:
        self.hal.stop_all()


QUIET_MOVE_M, QUIET_TURN_RAD, QUIET_S = 0.02, math.radians(2), 5.0


class _Quiet:
    """Whether a status line is worth printing: always while driving; standing still, when the
    estimate moved or after QUIET_S seconds."""

    def __init__(self) -> None:
        self.pose: np.ndarray | None = None
        self.t = -math.inf

    def worth(self, teleop: Teleop, t: float) -> bool:
        pose, _ = teleop.filter.estimate()
        moved = self.pose is None or (
            math.hypot(*(pose[:2] - self.pose[:2])) > QUIET_MOVE_M
            or abs(math.remainder(pose[2] - self.pose[2], math.tau)) > QUIET_TURN_RAD
        )
        if teleop.command != (0, 0) or moved or t - self.t >= QUIET_S:
            self.pose, self.t = pose.copy(), t
            return True
        return False


def run_terminal(teleop: Teleop, stdin: TextIO, write: Callable[[str], None], rate_hz: float = 10.0) -> None:
    """Read keys from `stdin` (unbuffered where it is a terminal), step at `rate_hz`, print lines."""
    fd = stdin.fileno()
    saved = termios.tcgetattr(fd) if os.isatty(fd) else None
    clock = teleop.hal.clock
    try:
        if saved is not None:
            tty.setcbreak(fd)  # keys arrive one at a time, without Enter, still echo-free
        write("teleop: w/s forward/back, a/d turn, space stop, +/- speed, q quit")
        period = 1 / rate_hz
        next_step = clock.now()
        going = True
        quiet = _Quiet()
        while going:
            while select.select([fd], [], [], 0)[0]:  # the keys pressed since the last step
                data = os.read(fd, 64).decode(errors="ignore")
                if not data:  # end of input
                    going = False
                    break
                going = all(teleop.key(k) for k in data) and going
                if not going:
                    break
            if not going:
                break
            line = teleop.step()
            if quiet.worth(teleop, clock.now()):
                write(line)
            next_step += period
            clock.sleep_until(next_step)  # the HAL's clock: real time on the robot, paced in the sim
    finally:
        teleop.stop()
        if saved is not None:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)
        write("teleop: stopped")


def main(
    hal: Any, profile: Any, prior_map: Any, seed: int = 0, start: tuple[float, float, float] | None = None
) -> None:
    teleop = Teleop(hal, profile, prior_map, seed, start=start)

    def write(line: str) -> None:
        sys.stdout.write(line + "\n")  # a terminal in cbreak mode still turns \n into \r\n
        sys.stdout.flush()

    try:
        run_terminal(teleop, sys.stdin, write)
    except KeyboardInterrupt:
        pass
