"""Typed HAL interfaces, one per device. Every reading carries the HAL clock's time `t`.

Skills depend on these protocols only; the sim, serial and replay backends implement them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, Protocol

from .profiles import CameraSpec, SonarMount

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True)
class EncoderReading:
    t: float
    left_ticks: int
    right_ticks: int


@dataclass(frozen=True)
class SonarReading:
    """Ranges in metres in the profile's sonar order; NaN where a reading is invalid or lost."""

    t: float
    names: tuple[str, ...]
    ranges: tuple[float, ...]

    def __getitem__(self, name: str) -> float:
        return self.ranges[self.names.index(name)]


@dataclass(frozen=True)
class BumperReading:
    t: float
    front_left: bool
    front_right: bool
    gripper: bool = False

    @property
    def any_front(self) -> bool:
        return self.front_left or self.front_right


@dataclass(frozen=True)
class CameraFrame:
    """An RGB frame (H x W x 3, uint8, RGB order) and a depth frame (H x W metres, NaN where invalid),
    with the intrinsics and mounting pose they were taken with."""

    t: float
    seq: int
    rgb: np.ndarray
    depth: np.ndarray | None
    spec: CameraSpec

    @property
    def fx(self) -> float:
        return self.spec.fx

    @property
    def cx(self) -> float:
        return self.spec.width / 2

    @property
    def has_depth(self) -> bool:
        """Whether the frame carries a depth image (asked without drawing a frame drawn on use)."""
        return self.depth is not None


class DrawnOnUse(CameraFrame):
    """A CameraFrame whose images are drawn by `draw()` -> (rgb, depth) the first time either is
    read; `draw` must give the same images whenever it is called (a simulated camera's scene)."""

    def __init__(self, t: float, seq: int, spec: CameraSpec, draw: Callable[[], tuple], has_depth: bool):
        for name, value in (("t", t), ("seq", seq), ("spec", spec), ("_draw", draw), ("_has_depth", has_depth)):
            object.__setattr__(self, name, value)

    @property
    def has_depth(self) -> bool:
        return self._has_depth

    def __getattr__(self, name: str) -> Any:  # only for what is not set yet: the images
        if name not in ("rgb", "depth"):
            raise AttributeError(name)
        rgb, depth = self._draw()
        object.__setattr__(self, "rgb", rgb)
        object.__setattr__(self, "depth", depth if self._has_depth else None)
        return getattr(self, name)


@dataclass(frozen=True)
class ArmState:
    t: float
    shoulder_us: float
    elbow_us: float
    gripper_us: float
    holding: bool


@dataclass(frozen=True)
class HopperState:
    t: float
    flipper: Literal["A", "B"]
    door_open: bool
    columns: tuple[int, ...]  # blocks per column, as far as the backend knows (the sim does)


class Drive(Protocol):
    def set_pwm(self, left: int, right: int) -> None:
        """PWM per wheel, -pwm_max..pwm_max."""

    def set_velocity(self, left: float, right: float) -> None:
        """Wheel speeds in rad/s (the backend turns them into PWM)."""

    def stop(self) -> None: ...


class Encoders(Protocol):
    def read(self) -> EncoderReading: ...


class Sonars(Protocol):
    mounts: tuple[SonarMount, ...]

    def read(self) -> SonarReading: ...


class Bumpers(Protocol):
    def read(self) -> BumperReading: ...


class Camera(Protocol):
    spec: CameraSpec

    def read(self) -> CameraFrame | None:
        """The newest frame, or None when no new frame came (a dropped frame)."""


class Arm(Protocol):
    def command(self, shoulder_us: float, elbow_us: float, gripper_us: float) -> None: ...

    def read(self) -> ArmState: ...

    def stop(self) -> None: ...


class Hopper(Protocol):
    def set_flipper(self, position: Literal["A", "B"]) -> None: ...

    def set_door(self, open_: bool) -> None: ...

    def read(self) -> HopperState: ...


class Channel(Protocol):
    """The drive-over design's walled channel under the base."""

    def set_rear_wall(self, open_: bool) -> None: ...

    def count(self) -> int: ...
