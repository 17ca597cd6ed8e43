"""Scripted tours for benchmarks and tests: the robot wanders the arena, steering on the simulator's
truth (never on its own estimates), so that estimators can be measured against that truth."""

from __future__ import annotations

import math

from .world import SimWorld


class ScriptedTour:
    """Drive forward, curving gently; turn in place for a while when a wall comes close ahead."""

    def __init__(self, world: SimWorld, speed_pwm: int = 150, clearance: float = 0.12):
        self.world = world
        self.speed = speed_pwm
        self.clearance = clearance
        self.turning = 0
        self.direction = 1

    def step(self, tick: int) -> None:
        w = self.world
        x, y, th = w.pose
        probe = 0.32
        ahead = float(w.grid.clearance(x + probe * math.cos(th), y + probe * math.sin(th)))
        if self.turning > 0:
            self.turning -= 1
            w.motors.pwm = [-110.0 * self.direction, 110.0 * self.direction]
            return
        if ahead < self.clearance:
            self.turning = 6 + int(w.rng.integers(0, 8))
            self.direction = 1 if w.rng.random() < 0.5 else -1
            w.motors.pwm = [0.0, 0.0]
            return
        bend = 18 * math.sin(tick / 25)
        w.motors.pwm = [self.speed - bend, self.speed + bend]
