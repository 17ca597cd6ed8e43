"""Scripted tours for benchmarks and tests: the robot wanders the arena, steering on the simulator's
truth (never on its own estimates), so that estimators can be measured against that truth. The
tour keeps clear of walls, as a mission's path follower would: it does not scrape along them."""

from __future__ import annotations

import math

from .world import SimWorld


class ScriptedTour:
    """Drive forward, curving gently; when a wall comes close ahead or beside, turn in place towards
    the side with more room until the way ahead is clear."""

    def __init__(self, world: SimWorld, speed_pwm: int = 150, margin: float = 0.30):
        self.world = world
        self.speed = speed_pwm
        self.margin = margin  # clearance of the robot's centre (half-side 0.19 plus room)
        self.turning = 0
        self.direction = 1

    def _clear(self, distance: float, bearing: float) -> float:
        x, y, th = self.world.pose
        a = th + bearing
        return float(self.world.grid.clearance(x + distance * math.cos(a), y + distance * math.sin(a)))

    def step(self, tick: int) -> None:
        w = self.world
        if self.turning > 0:
            self.turning -= 1
            w.motors.pwm = [-110.0 * self.direction, 110.0 * self.direction]
            if self.turning == 0 and self._clear(0.35, 0.0) < self.margin:
                self.turning = 3  # not clear yet: keep turning the same way
            return
        ahead = min(self._clear(0.15, 0.0), self._clear(0.35, 0.0))
        if ahead < self.margin:
            left, right = self._clear(0.4, 1.2), self._clear(0.4, -1.2)
            self.direction = 1 if left >= right else -1
            self.turning = 5 + int(w.rng.integers(0, 6))
            w.motors.pwm = [0.0, 0.0]
            return
        bend = 18 * math.sin(tick / 25)
        w.motors.pwm = [self.speed - bend, self.speed + bend]
