"""Sensor models over the simulated world: sonars by batched ray casting with beam spread, noise,
range limits and dropouts; bumpers from contacts; encoder ticks quantised from the wheels' travel."""

from __future__ import annotations

import math

import numpy as np

from ..hal.interfaces import BumperReading, EncoderReading, SonarReading
from .world import BLOCK, STACK, WALL, SimWorld

BEAM_RAYS = 5


class SonarModel:
    """All of a profile's sonars in one batched cast. A sonar reports its nearest echo within the beam."""

    def __init__(self, world: SimWorld):
        self.world = world
        p = world.profile
        self.mounts = tuple(p.sonars)
        self.names = tuple(m.name for m in self.mounts)
        spread = np.linspace(-p.sonar.beam_width / 2, p.sonar.beam_width / 2, BEAM_RAYS)
        self.local = np.array([[m.x, m.y, m.theta] for m in self.mounts])
        self.spread = spread

    def read(self) -> SonarReading:
        w = self.world
        model = w.profile.sonar
        px, py, th = w.pose
        c, s = math.cos(th), math.sin(th)
        ox = px + c * self.local[:, 0] - s * self.local[:, 1]
        oy = py + s * self.local[:, 0] + c * self.local[:, 1]
        angles = th + self.local[:, 2][:, None] + self.spread[None, :]
        dist = w.segments.cast(ox[:, None], oy[:, None], angles, model.max_range + 0.5).min(axis=1)
        noise = w.rng.normal(0.0, 1.0, dist.shape) * (model.noise_sd + model.noise_rel * dist)
        ranges = dist + noise
        lost = w.rng.random(dist.shape) < min(1.0, model.dropout + w.faults.sonar_dropout)
        ranges[(dist < model.min_range) | (dist > model.max_range) | lost] = np.nan
        return SonarReading(w.time, self.names, tuple(float(r) for r in ranges))


def read_bumpers(world: SimWorld) -> BumperReading:
    """Front bumpers close when something touches the front face; the gripper switch when a block is
    in the jaws."""
    h = world.profile.footprint_side / 2
    left = right = False

    def visit(arbiter) -> None:
        nonlocal left, right
        others = [s for s in arbiter.shapes if s.body is not world.body]
        if not others or others[0].collision_type not in (WALL, BLOCK, STACK):
            return
        for point in arbiter.contact_point_set.points:
            rx, ry = world.to_robot(*point.point_a)
            if rx > h - 0.03:
                if ry >= 0:
                    left = True
                else:
                    right = True

    world.body.each_arbiter(visit)
    return BumperReading(world.time, left, right, world.gripper_switch)


def read_encoders(world: SimWorld) -> EncoderReading:
    left, right = world.encoder_ticks
    return EncoderReading(world.time, math.floor(left), math.floor(right))
