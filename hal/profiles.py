"""Robot profiles: a robot's physical figures and the capabilities that missions are checked against."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from ..engine.errors import Location, UserError, did_you_mean
from ..engine.yamlsrc import load_yaml_file, validation_diagnostics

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


class RobotProfile(BaseModel):
    """A robot: its name, what it can do, and (for the HAL and the simulator) its figures."""

    model_config = ConfigDict(extra="allow")

    name: str
    description: str = ""
    capabilities: list[str]
    source: str = ""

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
    profile.source = display
    return profile
