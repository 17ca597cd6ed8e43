"""Robot profiles: a robot's physical figures and the capabilities that missions are checked against."""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..common.errors import Location, UserError, did_you_mean
from ..common.yamlsrc import load_yaml_file, validation_diagnostics
from ..maps.model import BLOCK_SIZE_M

CAPABILITIES = (
    "drive",
    "encoders",
    "sonars",
    "bumpers",
    "camera",
    "depth",
    "arm",
    "gripper",
    "hopper",
    "drive_over",
)

DEVICE_OF_CAPABILITY = {  # the HAL device role that provides each capability
    "drive": "drive",
    "encoders": "encoders",
    "sonars": "sonars",
    "bumpers": "bumpers",
    "camera": "camera",
    "depth": "camera",
    "arm": "arm",
    "gripper": "arm",
    "hopper": "hopper",
    "drive_over": "channel",
}


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class DriveSpec(_Spec):
    wheel_radius: float = Field(gt=0)
    wheel_base: float = Field(gt=0)
    ticks_per_rev: int = Field(gt=0)
    pwm_max: int = Field(255, gt=0)
    max_wheel_speed: float = Field(gt=0, description="rad/s at full PWM")
    deadband_pwm: int = Field(0, ge=0)
    motor_time_constant_s: float = Field(0.1, gt=0)
    traction_force_n: float = Field(30.0, gt=0)
    speed_limit: float = Field(0.4, gt=0)

    def pwm_for(self, wheel_speed: float) -> float:
        """Open loop: the PWM that gives this wheel speed (rad/s) in steady state, past the deadband."""
        if abs(wheel_speed) < 1e-6:
            return 0.0
        frac = min(1.0, abs(wheel_speed) / self.max_wheel_speed)
        return math.copysign(self.deadband_pwm + frac * (self.pwm_max - self.deadband_pwm), wheel_speed)


class SonarMount(_Spec):
    name: str
    x: float
    y: float
    theta: float


class SonarModel(_Spec):
    min_range: float = Field(0.15, ge=0)
    max_range: float = Field(6.0, gt=0)
    beam_width: float = Field(0.35, ge=0)
    noise_sd: float = Field(0.01, ge=0)
    noise_rel: float = Field(0.01, ge=0)
    ranging_time_s: float = Field(0.07, gt=0)
    dropout: float = Field(0.0, ge=0, le=1)
    # the board's range (m) to the true range: range = scale * reported + offset (`calibrate sonar`)
    scale: float = Field(1.0, gt=0)
    offset: float = 0.0


class CameraSpec(_Spec):
    x: float
    y: float
    z: float
    pitch: float = Field(0.0, description="downward tilt")
    hfov: float = Field(gt=0, lt=3.1)
    vfov: float = Field(gt=0, lt=3.1)
    width: int = Field(160, gt=0)
    height: int = Field(120, gt=0)
    depth_min: float = Field(0.8, ge=0)
    depth_max: float = Field(3.5, gt=0)
    depth_noise: float = Field(0.003, ge=0)
    pixel_noise: float = Field(3.0, ge=0)

    @property
    def fx(self) -> float:
        return (self.width / 2) / math.tan(self.hfov / 2)

    @property
    def fy(self) -> float:
        return (self.height / 2) / math.tan(self.vfov / 2)

    def at_resolution(self, width: int, height: int) -> CameraSpec:
        return self.model_copy(update={"width": width, "height": height})


class ArmSpec(_Spec):
    shoulder_x: float
    shoulder_z: float
    l1: float = Field(gt=0)
    l2: float = Field(gt=0)
    max_rate: float = Field(3.0, gt=0, description="rad/s")
    shoulder_table: list[tuple[float, float]] = Field(min_length=2, description="[pulse_us, angle] pairs")
    elbow_table: list[tuple[float, float]] = Field(min_length=2)
    gripper_open_us: float
    gripper_closed_us: float
    grip_zone: float = Field(0.035, gt=0)
    funnel_x: float
    funnel_z: float
    funnel_radius: float = Field(0.09, gt=0)


class HopperSpec(_Spec):
    columns: int = Field(2, ge=1)
    column_height: int = Field(3, ge=1)
    x: float
    column_spacing: float = Field(0.052, gt=0)
    flipper_a_us: float
    flipper_b_us: float
    door_closed_us: float
    door_open_us: float
    flipper_delay_s: float = Field(2.0, ge=0)

    def flipper_us(self, position: str) -> float:
        """The flipper's pulse (us) for side A or B: `flipper_at` undone."""
        return self.flipper_a_us if position == "A" else self.flipper_b_us

    def door_us(self, open_: bool) -> float:
        """The door's pulse (us), open or closed: `door_open_at` undone."""
        return self.door_open_us if open_ else self.door_closed_us

    def flipper_at(self, pulse_us: float) -> str:
        """The flipper position a servo pulse puts it in: the nearer of A and B."""
        return "A" if abs(pulse_us - self.flipper_a_us) <= abs(pulse_us - self.flipper_b_us) else "B"

    def door_open_at(self, pulse_us: float) -> bool:
        return abs(pulse_us - self.door_open_us) < abs(pulse_us - self.door_closed_us)

    @property
    def rear_x(self) -> float:
        """Where the hopper's door is, behind the base (robot frame): its walls hold a block's
        depth behind the columns' centre, and a little."""
        return self.x - BLOCK_SIZE_M / 2 - 0.01

    @property
    def half_width(self) -> float:
        """Half the hopper's width across the base: the columns, a block's half-width, the walls."""
        return self.column_spacing / 2 + BLOCK_SIZE_M / 2 + 0.004


class ChannelSpec(_Spec):
    width: float = Field(0.09, gt=0)
    capacity: int = Field(8, ge=1)
    rear_wall_closed_us: float
    rear_wall_open_us: float

    def rear_wall_open_at(self, pulse_us: float) -> bool:
        return abs(pulse_us - self.rear_wall_open_us) < abs(pulse_us - self.rear_wall_closed_us)


class VisionSpec(_Spec):
    """Block detection settings: the robot's vision calibration."""

    blur_kernel: int = Field(5, ge=1)
    min_area: int = Field(10, ge=1)
    block_radius: float = Field(0.025, gt=0)
    c_rad_per_px: float = Field(gt=0, description="c in A = c P: radians per pixel of block radius")
    max_block_height: float = Field(0.12, gt=0)
    colours: dict[str, list[tuple[tuple[int, int, int], tuple[int, int, int]]]]
    decide_together: list[list[str]] = Field(
        default_factory=list,
        description="colours detected as one mask, each blob taking the colour most of its pixels have",
    )


class FreshnessSpec(_Spec):
    """How old a reading may be before the backend counts it as a fault and stops the robot."""

    max_age_s: float = Field(0.3, gt=0, description="sensor readings (encoders, sonars, bumpers, arm), s")
    camera_max_age_s: float = Field(1.0, gt=0, description="camera frames, s")


class Ros2Topics(_Spec):
    """Topic names for `--hal ros2`, relative to the namespace (REP-103/105 frames and units)."""

    cmd_vel: str = "cmd_vel"  # geometry_msgs/Twist, published
    odom: str = "odom"  # nav_msgs/Odometry
    sonar_prefix: str = "sonar/"  # sensor_msgs/Range per sonar: PREFIX + the sonar's name
    bumper_prefix: str = "bumper/"  # std_msgs/Bool per bumper: PREFIX + front_left, front_right
    gripper_switch: str = "gripper/switch"  # std_msgs/Bool
    image: str = "camera/color/image_raw"  # sensor_msgs/Image (rgb8/bgr8), or CompressedImage on IMAGE/compressed
    depth: str = "camera/depth/image_raw"  # sensor_msgs/Image, 32FC1 metres or 16UC1 millimetres
    arm_command: str = "arm/command"  # std_msgs/Float64MultiArray [shoulder_us, elbow_us, gripper_us], published
    arm_state: str = "arm/state"  # std_msgs/Float64MultiArray [shoulder_us, elbow_us, gripper_us, holding]
    hopper_command: str = "hopper/command"  # std_msgs/Float64MultiArray [flipper_us, door_us], published
    hopper_state: str = "hopper/state"  # std_msgs/Float64MultiArray [flipper_us, door_us, column counts...]


class Ros2Spec(_Spec):
    """How `--hal ros2` talks to the robot: topic names and the sensors' QoS."""

    topics: Ros2Topics = Ros2Topics()
    sensor_qos: Literal["sensor_data", "reliable"] = "sensor_data"
    compressed_image: bool = Field(False, description="read the camera as sensor_msgs/CompressedImage")
    connect_s: float = Field(10.0, gt=0, description="how long to wait for the first message on every topic")


class PidGains(_Spec):
    kp: float
    ki: float = 0.0
    kd: float = 0.0


class RobotProfile(BaseModel):
    """A robot: its name, what it can do, and the figures the HAL and the simulator use."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    name: str
    description: str = ""
    capabilities: list[str]
    footprint_side: float = Field(0.378, gt=0)
    mass_kg: float = Field(6.0, gt=0)
    drive: DriveSpec | None = None
    sonars: list[SonarMount] = []
    sonar: SonarModel = SonarModel()
    bumpers: list[str] = []
    camera: CameraSpec | None = None
    arm: ArmSpec | None = None
    hopper: HopperSpec | None = None
    channel: ChannelSpec | None = None
    vision: VisionSpec | None = None
    pid: dict[str, PidGains] = {}
    freshness: FreshnessSpec = FreshnessSpec()
    ros2: Ros2Spec = Ros2Spec()
    source: str = Field("", exclude=True)

    def has(self, capability: str) -> bool:
        return capability in self.capabilities


def bundled_profiles() -> dict[str, Path]:
    folder = resources.files("shelterbot.hal.robots")
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith((".yaml", ".yml"))}


def load_profile(name_or_path: str, relative_to: Path | None = None) -> RobotProfile:
    """A bundled profile by name (`rss2015`), or a profile file by path (relative to `relative_to`)."""
    if name_or_path.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
        if not path.is_absolute() and relative_to is not None:
            path = relative_to / path
        if not path.exists():
            raise UserError.single(name_or_path, "unknown-robot", f"robot profile file {path} does not exist")
    else:
        profiles = bundled_profiles()
        if name_or_path not in profiles:
            hint = did_you_mean(name_or_path, profiles) or f"bundled profiles: {', '.join(sorted(profiles))}"
            raise UserError.single("<robot>", "unknown-robot", f"no robot profile named '{name_or_path}'", hint)
        path = profiles[name_or_path]
    data, errors = load_yaml_file(path)
    if errors:
        raise UserError(errors)
    return _validate(data, str(path))


def _validate(data: Any, display: str) -> RobotProfile:
    try:
        profile = RobotProfile.model_validate(data)
    except ValidationError as exc:
        fields = list(RobotProfile.model_fields)
        raise UserError(
            validation_diagnostics(data, exc, "the robot profile", fields, Location(display, 1, 1))
        ) from None
    unknown = [c for c in profile.capabilities if c not in CAPABILITIES]
    if unknown:
        raise UserError.single(
            display, "robot-profile", f"unknown capabilities {unknown}", f"known: {', '.join(CAPABILITIES)}"
        )
    needs = {"drive": "drive", "camera": "camera", "arm": "arm", "hopper": "hopper", "drive_over": "channel"}
    missing = [
        f"'{section}'" for cap, section in needs.items() if profile.has(cap) and getattr(profile, section) is None
    ]
    if missing:
        raise UserError.single(
            display, "robot-profile", f"the profile lists capabilities without their figures: add {', '.join(missing)}"
        )
    profile.source = display
    return profile
