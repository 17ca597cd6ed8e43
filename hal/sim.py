"""The HAL backend over the simulated world: devices that read and command `sim.SimWorld`, and a
simulated clock whose waiting steps the physics. Sensors are sampled when read."""

from __future__ import annotations

import functools
from typing import Literal

import numpy as np

from ..maps.model import ArenaMap
from ..sim.camera import CameraRenderer
from ..sim.faults import Faults
from ..sim.sensors import SonarModel, read_bumpers, read_encoders
from ..sim.world import SimWorld
from .base import Hal
from .clock import SimClock
from .freshness import guard_reads
from .interfaces import ArmState, BumperReading, CameraFrame, DrawnOnUse, EncoderReading, HopperState, SonarReading
from .profiles import RobotProfile


class SimDrive:
    def __init__(self, world: SimWorld):
        self.world = world
        self.drive = world.profile.drive

    def set_pwm(self, left: int, right: int) -> None:
        m = self.drive.pwm_max
        self.world.motors.pwm = [float(max(-m, min(m, left))), float(max(-m, min(m, right)))]

    def set_velocity(self, left: float, right: float) -> None:
        """Open-loop: the PWM that gives this wheel speed in steady state (through the deadband)."""
        self.world.motors.pwm = [self.drive.pwm_for(left), self.drive.pwm_for(right)]

    def stop(self) -> None:
        self.world.motors.pwm = [0.0, 0.0]


class SimEncoders:
    def __init__(self, world: SimWorld):
        self.world = world

    def read(self) -> EncoderReading:
        return read_encoders(self.world)


class SimSonars:
    def __init__(self, world: SimWorld):
        self.model = SonarModel(world)
        self.mounts = self.model.mounts

    def read(self) -> SonarReading:
        return self.model.read()


class SimBumpers:
    def __init__(self, world: SimWorld):
        self.world = world

    def read(self) -> BumperReading:
        return read_bumpers(self.world)


class SimCamera:
    """Takes the scene on read and draws its pixels when they are first used (a frame nobody looks
    at costs no render); a dropped frame (fault injection) reads as None."""

    def __init__(self, world: SimWorld, width: int | None = None, height: int | None = None):
        spec = world.profile.camera
        if width and height:
            spec = spec.at_resolution(width, height)
        self.spec = spec
        self.world = world
        self.renderer = CameraRenderer(world, spec)
        self.seq = 0

    def read(self) -> CameraFrame | None:
        self.seq += 1
        if self.world.rng.random() < self.world.faults.camera_drop:
            return None
        draw = functools.partial(self.renderer.draw, self.renderer.scene())
        return DrawnOnUse(self.world.time, self.seq, self.spec, draw, self.world.profile.has("depth"))


class SimArmDevice:
    def __init__(self, world: SimWorld):
        self.world = world

    def command(self, shoulder_us: float, elbow_us: float, gripper_us: float) -> None:
        self.world.arm.command(shoulder_us, elbow_us, gripper_us)

    def read(self) -> ArmState:
        s, e, g = self.world.arm.pulses
        return ArmState(self.world.time, s, e, g, self.world.held is not None)

    def stop(self) -> None:
        """Hold where the servos are now."""
        self.world.arm.command(*self.world.arm.pulses)


class SimHopper:
    def __init__(self, world: SimWorld):
        self.world = world

    def set_flipper(self, position: Literal["A", "B"]) -> None:
        self.world.hopper.flipper = position

    def set_door(self, open_: bool) -> None:
        self.world.set_door(open_)

    def read(self) -> HopperState:
        h = self.world.hopper
        return HopperState(self.world.time, h.flipper, h.door_open, tuple(len(c) for c in h.columns))


class SimChannel:
    def __init__(self, world: SimWorld):
        self.world = world

    def set_rear_wall(self, open_: bool) -> None:
        self.world.set_rear_wall(open_)

    def count(self) -> int:
        return len(self.world.channel)


def make_sim_hal(
    arena: ArenaMap,
    profile: RobotProfile,
    seed: int = 0,
    faults: Faults | None = None,
    camera_size: tuple[int, int] | None = None,
) -> Hal:
    """A HAL whose devices are the simulated robot's, with the world reachable as `hal.world`."""
    world = SimWorld(arena, profile, seed, faults)
    devices: dict[str, object] = {
        "drive": SimDrive(world),
        "encoders": SimEncoders(world),
        "sonars": SimSonars(world),
        "bumpers": SimBumpers(world),
    }
    if profile.camera is not None:
        devices["camera"] = SimCamera(world, *(camera_size or (None, None)))
    if profile.arm is not None:
        devices["arm"] = SimArmDevice(world)
    if profile.hopper is not None:
        devices["hopper"] = SimHopper(world)
    if profile.channel is not None:
        devices["channel"] = SimChannel(world)
    clock = SimClock(advance=world.step_until)
    guard_reads(devices, clock, profile.freshness)
    return Hal(clock, devices, name="sim", world=world)


def warm_up_sim(hal: Hal) -> None:
    """Compile every kernel the sim's sensors and camera use (no random number is drawn), for a sim
    that serves a robot against the wall clock: a compile mid-loop would hold its readings."""
    world = hal.world
    x, y, _ = world.pose
    world.segments.cast(np.full((1, 1), x), np.full((1, 1), y), np.zeros((1, 3)), 1.0)  # the sonars
    world.grid.cast(np.full(12, x), np.full(12, y), np.zeros(12), 2.0)  # the fault model's look round
    if "camera" in hal.devices:
        hal.devices["camera"].renderer.warm_up()
