"""The trace's own channels (`shelterbot.*`): one pydantic model per message, its JSON schema made
from the same model, so a field in a message cannot be missing from the schema a client reads.

HAL readings are recorded from their dataclasses (`hal.interfaces`); their schemas come from the
dataclass through pydantic, with every number nullable because NaN is recorded as null.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter


class TraceMessage(BaseModel):
    """A message of one of the trace's own channels; `SCHEMA` is its schema name."""

    model_config = ConfigDict(extra="forbid")
    SCHEMA: ClassVar[str] = ""  # its schema name: set per class below


class TickStatus(TraceMessage):
    """Node statuses of one tick: all of them (`full`) or those that changed, by node id."""

    tick: int
    tree: int = Field(description="which /shelterbot/tree message the ids belong to")
    full: bool = Field(description="a snapshot of every node, not only the changes")
    status: dict[int, str] = Field(description="node id -> success, failure, running or invalid")
    ticked: list[int] | None = Field(None, description="the ids ticked this tick, when that changed")
    halt: bool | None = Field(None, description="recorded after halting the tree (nothing was ticked)")


class TreeNode(BaseModel):
    id: int
    parent: int = Field(description="the parent's id; -1 for the root")
    name: str
    kind: str
    file: str
    line: int


class Tree(TraceMessage):
    """The shape of a mission's tree, written when the mission starts (and again on a switch)."""

    tree: int
    mission: str
    nodes: list[TreeNode]


class Blackboard(TraceMessage):
    """The blackboard values that changed this tick, with their declared types."""

    tick: int
    values: dict[str, Any]
    types: dict[str, str]


class Event(TraceMessage):
    """A run event (start, switch, pause, resume, fault, stop, ...) with its details."""

    model_config = ConfigDict(extra="allow")
    tick: int
    event: str


class Path(TraceMessage):
    """A planner's answer: the path it found (x, y, theta per waypoint) or why it found none."""

    planner: str
    ok: bool
    reason: str
    seconds: float
    path: list[list[float]]


class Particles(TraceMessage):
    """A thinned sample of the particle filter: x, y, theta (and weight) per particle."""

    particles: list[list[float]]


class Command(TraceMessage):
    """A command sent to an actuator: the method called and its arguments."""

    model_config = ConfigDict(extra="allow")
    command: str
    args: list[Any]


class CameraRead(TraceMessage):
    """A camera read: the frame's time and sequence number, or that no fresh frame came."""

    t: float
    dropped: bool
    seq: int | None


class CameraFrame(TraceMessage):
    """A camera frame exactly: RGB as PNG and depth as float32 metres, both base64."""

    t: float
    seq: int
    rgb_png: str
    depth_f32: str | None
    shape: list[int] | None = None


class LocalizationError(TraceMessage):
    """The simulator's truth against the robot's estimate: how far off the estimate is."""

    error_m: float = Field(description="distance from the estimated position to the true one")
    heading_error_rad: float = Field(description="the estimated heading minus the true one, in -pi..pi")


class Value(TraceMessage):
    """A reading that is not a dataclass, as it came."""

    value: Any


for _model in (
    TickStatus,
    Tree,
    Blackboard,
    Event,
    Path,
    Particles,
    Command,
    CameraRead,
    CameraFrame,
    LocalizationError,
    Value,
):
    _model.SCHEMA = f"shelterbot.{_model.__name__}"


def schema_name(model: type) -> str:
    """The schema name a model's channel is registered under."""
    return getattr(model, "SCHEMA", None) or f"shelterbot.{model.__name__}"


def _nullable_numbers(node: Any) -> Any:
    if isinstance(node, dict):
        if node.get("type") in ("number", "integer"):
            return {"anyOf": [node, {"type": "null"}]}
        return {k: _nullable_numbers(v) for k, v in node.items()}
    if isinstance(node, list):
        return [_nullable_numbers(v) for v in node]
    return node


@functools.cache
def json_schema(model: type) -> dict[str, Any]:
    """The JSON schema of a model's messages (a pydantic model or a dataclass), titled by its name."""
    schema = TypeAdapter(model).json_schema()
    schema.pop("title", None)
    if dataclasses.is_dataclass(model):
        schema = _nullable_numbers(schema)
    schema = {k: v for k, v in schema.items() if k != "properties" or v}
    return {"title": schema_name(model), **schema}


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    return str(value)


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple | list):
        return [_finite(v) for v in value]
    return value


def to_json(message: Any) -> bytes:
    """The JSON bytes of a message: a TraceMessage, a reading dataclass or a plain dict."""
    if isinstance(message, BaseModel):  # pydantic's own serializer: NaN and infinities become null
        return message.model_dump_json(exclude_unset=True, fallback=_jsonable).encode()
    if dataclasses.is_dataclass(message):
        body = {f.name: _finite(getattr(message, f.name)) for f in dataclasses.fields(message)}
    else:
        body = message
    return json.dumps(body, default=_jsonable, separators=(",", ":")).encode()
