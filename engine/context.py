"""What a leaf is given while it runs: the robot profile, the HAL's devices by role (typed), the world
model the skills share, the clock, the trace, the RNG and the mission's parameters."""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:  # annotations only: the engine never imports the skills it holds
    import numpy as np

    from ..behaviours.skills.block_memory import BlockMemory
    from ..behaviours.skills.control import StallDetector
    from ..behaviours.skills.driving import DriveSkill
    from ..behaviours.skills.exploration_log import ExplorationLog
    from ..behaviours.skills.localization import ParticleFilter
    from ..behaviours.skills.mapping import RobotMap
    from ..hal.interfaces import (
        Arm,
        Bumpers,
        Camera,
        CameraFrame,
        Channel,
        Drive,
        EncoderReading,
        Encoders,
        Hopper,
        Sonars,
    )
    from ..hal.profiles import RobotProfile
    from ..maps.cspace import CSpace
    from ..maps.model import PriorMap
    from .blackboard import Blackboard
    from .trace import Trace

log = logging.getLogger("shelterbot")
_LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING, "error": logging.ERROR}
T = TypeVar("T")


@dataclass
class Devices:
    """The HAL's devices by role, each typed by its `hal.interfaces` protocol; None where the backend has none."""

    drive: Drive | None = None
    encoders: Encoders | None = None
    sonars: Sonars | None = None
    bumpers: Bumpers | None = None
    camera: Camera | None = None
    arm: Arm | None = None
    hopper: Hopper | None = None
    channel: Channel | None = None

    @classmethod
    def of(cls, devices: Mapping[str, Any]) -> Devices:
        """The roles of a backend's device mapping; a name that is no role is an error."""
        roles = {f.name for f in fields(cls)}
        unknown = sorted(set(devices) - roles)
        if unknown:
            raise ValueError(f"devices {unknown} have no role (roles: {', '.join(sorted(roles))})")
        return cls(**devices)

    def named(self, role: str) -> Any:
        """The device in `role`, or None (for the reading cache, which is keyed by role)."""
        return getattr(self, role, None)


def need(device: T | None, role: str) -> T:
    """`device`, or a clear error when the backend has no device in `role`."""
    if device is None:
        raise RuntimeError(f"the HAL has no '{role}' device")
    return device


@dataclass
class WorldModel:
    """What the skills know of the world, shared by the leaves and kept across a mission switch."""

    robot_map: RobotMap | None = None  # the prior map, grown by mapping
    cspace: CSpace | None = None  # of the robot's map, for its footprint
    filter: ParticleFilter | None = None
    lost_since: float | None = None  # since when the filter has been lost (s), None while it is not
    odometry_from: EncoderReading | None = None  # the localization's last encoder reading
    depth_frame: CameraFrame | None = None  # the localization's last frame with depth, for mapping
    unmapped_pose: np.ndarray | None = None  # where readings last showed an obstacle the map lacks
    blocks: BlockMemory | None = None  # where blocks have been seen
    driving: DriveSkill | None = None  # the drive skill, with the last command it gave
    collision_from: EncoderReading | None = None  # the collision detector's last encoder reading
    stall: StallDetector | None = None
    exploration: ExplorationLog | None = None  # the exploration goals chosen, and which were reached
    released_towers: list[tuple[float, float, float]] = field(default_factory=list)  # x, y, heading
    fetched_blocks: list[tuple[float, float, float]] = field(default_factory=list)  # x, y, when (s)
    failed_blocks: list[tuple[float, float, float]] = field(default_factory=list)  # x, y, when (s)
    block_seen: tuple[float, float, float] | None = None  # the nearest block when last in view: x, y, when (s)


@dataclass
class RunContext:
    """What leaves may use while they run. Leaves reach the blackboard only through their ports."""

    blackboard: Blackboard
    clock: Any
    profile: RobotProfile | None = None
    devices: Devices = field(default_factory=Devices)
    world: WorldModel = field(default_factory=WorldModel)
    trace: Trace | None = None
    rng: np.random.Generator | None = None
    params: dict[str, Any] = field(default_factory=dict)
    prior_map: PriorMap | None = None  # the map the robot is given (no hidden walls, no blocks)
    tick: int | None = None  # the engine's tick, set before each; None outside a run (then the clock's time)
    _readings: dict[str, tuple[tuple[str, float], Any]] = field(default_factory=dict, repr=False)

    def read(self, role: str) -> Any:
        """A device's reading, taken once per tick and shared by every leaf that asks this tick (on a
        wall clock the time moves during a tick, so the tick, not the time, says which one)."""
        when = ("tick", self.tick) if self.tick is not None else ("time", self.clock.now())
        cached = self._readings.get(role)
        if cached is not None and cached[0] == when:
            return cached[1]
        value = need(self.devices.named(role), role).read()
        self._readings[role] = (when, value)
        return value

    def log(self, level: str, text: str, node: str = "") -> None:
        t = self.clock.now()
        log.log(_LEVELS.get(level, logging.INFO), "%8.2f s  %s", t, text)
        if self.trace is not None:
            self.trace.log(t, level, text, node)

    def leaf_error(self, node: Any, exc: BaseException) -> None:
        """A leaf raised: it fails, the error goes into the trace, and the tree carries on."""
        self.log("error", f"{node.name}: {type(exc).__name__}: {exc}", node.name)
