"""Reading a trace back: every channel's messages as plain values, whichever encoding wrote them.

The project's channels are JSON. Foxglove's typed channels are protobuf in traces written through
foxglove-sdk and JSON in older traces; both read as the same values (times as `{"sec", "nsec"}`,
enums as integers, bytes as base64), so the viewer, replay, `trace diff` and `trace stats` read both.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from google.protobuf.message import DecodeError
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..common.errors import UserError

TOPIC_TREE = "/shelterbot/tree"
TOPIC_STATUS = "/shelterbot/status"
TOPIC_BLACKBOARD = "/shelterbot/blackboard"
TOPIC_EVENTS = "/shelterbot/events"
TOPIC_LOG = "/log"

_TIMES = ("google.protobuf.Timestamp", "google.protobuf.Duration")
# what the readers (viewer, stats, show, diff, replay) take from a message of each channel: a message
# without it (another tool's channel of the same name) is skipped, not a KeyError further on
_REQUIRED = {
    TOPIC_TREE: ("tree", "nodes"),
    TOPIC_STATUS: ("tick", "tree", "status"),
    TOPIC_BLACKBOARD: ("tick", "values"),
    TOPIC_EVENTS: ("tick", "event"),
    TOPIC_LOG: ("message",),
    "/sim/pose": ("pose",),
    "/localization/pose": ("pose",),
    "/sim/scene": ("entities",),
    "/camera/image": ("data", "format"),
    "/hal/sonars": ("ranges",),
    "/localization/particles": ("particles",),
    "/planning/path": ("path",),
}
_NODE_KEYS = ("id", "parent", "name", "kind", "file", "line")


def _fits(topic: str, message: Any) -> bool:
    """Whether a message has what shelterbot's readers take from its channel."""
    needed = _REQUIRED.get(topic)
    if needed is None:
        return True
    if not isinstance(message, dict) or any(k not in message for k in needed):
        return False
    if topic == TOPIC_TREE:
        nodes = message["nodes"]
        return isinstance(nodes, list) and all(isinstance(n, dict) and all(k in n for k in _NODE_KEYS) for n in nodes)
    if topic in (TOPIC_STATUS, TOPIC_BLACKBOARD):
        return isinstance(message.get("status", message.get("values")), dict) and isinstance(message["tick"], int)
    return True


@dataclass
class TraceData:
    """A trace read back: per channel, (time, message) pairs in order."""

    path: Path
    messages: dict[str, list[tuple[float, Any]]] = field(default_factory=dict)
    schemas: dict[str, str] = field(default_factory=dict)
    complete: bool = False
    error: str = ""
    metadata: dict[str, str] = field(default_factory=dict)  # the run's: mission, seed, hal, map
    skipped: int = 0  # messages in an encoding this reader does not know, left out
    encodings: dict[str, str] = field(default_factory=dict)  # topic -> message encoding

    def topic(self, name: str) -> list[tuple[float, Any]]:
        return self.messages.get(name, [])

    def trees(self) -> list[dict]:
        return [m for _, m in self.topic(TOPIC_TREE)]

    def events(self) -> list[dict]:
        return [m for _, m in self.topic(TOPIC_EVENTS)]

    def status_records(self) -> Iterator[tuple[float, dict, list[str], set[int]]]:
        """Each status record with every node's status and the nodes ticked, rebuilt from the
        snapshots and the changes: (time, record, statuses, ticked). Ids belong to the record's tree
        (a mission switch writes a new one); traces from before `ticked` was recorded give empty sets."""
        sizes = {m["tree"]: len(m["nodes"]) for m in self.trees()}
        current: list[str] = []
        ticked: set[int] = set()
        which = None
        for t, msg in self.topic(TOPIC_STATUS):
            if msg["tree"] != which:
                which = msg["tree"]
                current, ticked = ["invalid"] * sizes.get(which, 0), set()
            current = list(current)
            for key, status in msg["status"].items():
                if int(key) < len(current):
                    current[int(key)] = status
            if "ticked" in msg:
                ticked = set(msg["ticked"])
            yield t, msg, current, ticked

    def statuses(self) -> dict[int, list[str]]:
        """Every node's status at every recorded tick."""
        return {msg["tick"]: status for _, msg, status, _ in self.status_records()}

    def blackboard_at(self, tick: int) -> dict[str, Any]:
        values: dict[str, Any] = {}
        for _, msg in self.topic(TOPIC_BLACKBOARD):
            if msg["tick"] > tick:
                break
            values.update(msg["values"])
        return values


def protobuf_to_plain(message: Any) -> dict[str, Any]:
    """A decoded protobuf message as the plain values a JSON-encoded Foxglove message has."""
    out: dict[str, Any] = {}
    for f in message.DESCRIPTOR.fields:
        value = getattr(message, f.name)
        if f.message_type is not None:
            if f.message_type.full_name in _TIMES:
                convert = _time
            else:
                convert = protobuf_to_plain
            out[f.name] = [convert(v) for v in value] if f.is_repeated else convert(value)
        elif f.type == f.TYPE_BYTES:
            out[f.name] = base64.b64encode(value).decode()
        else:
            out[f.name] = list(value) if f.is_repeated else value
    return out


def _time(value: Any) -> dict[str, int]:
    return {"sec": int(value.seconds), "nsec": int(value.nanos)}


class ProtobufDecoder:
    """Decodes protobuf messages by the FileDescriptorSet their MCAP schema carries."""

    def __init__(self) -> None:
        self._classes: dict[int, Any] = {}

    def add_schema(self, schema_id: int, name: str, data: bytes) -> None:
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

        pool = descriptor_pool.DescriptorPool()
        try:
            for file in descriptor_pb2.FileDescriptorSet.FromString(data).file:
                pool.Add(file)
            self._classes[schema_id] = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
        except (DecodeError, TypeError, KeyError):  # not a schema this reader can use: its messages are skipped
            pass

    def decode(self, schema_id: int, data: bytes) -> dict[str, Any]:
        return protobuf_to_plain(self._classes[schema_id].FromString(data))


def read_trace(path: str | Path) -> TraceData:
    """Read a trace, complete or not: a file cut short (a killed run) yields what was flushed."""
    path = Path(path)
    if not path.is_file():
        what = "no such trace file" if not path.exists() else "not a regular file"
        raise UserError.single(str(path), "file", f"cannot read the trace: {what}", "give a .mcap trace file")
    data = TraceData(path)
    channels: dict[int, tuple[str, str, int]] = {}  # id -> topic, message encoding, schema id
    schemas: dict[int, str] = {}
    protobuf = ProtobufDecoder()
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                    if record.encoding == "protobuf":
                        protobuf.add_schema(record.id, record.name, record.data)
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, record.message_encoding, record.schema_id)
                    data.schemas[record.topic] = schemas.get(record.schema_id, "")
                    data.encodings[record.topic] = record.message_encoding
                elif isinstance(record, Message):
                    topic, encoding, schema_id = channels.get(record.channel_id, (str(record.channel_id), "", 0))
                    try:
                        if encoding == "protobuf":
                            message = protobuf.decode(schema_id, record.data)
                        elif encoding in ("json", ""):
                            message = json.loads(record.data)
                        else:
                            raise ValueError(encoding)
                    except (ValueError, KeyError, DecodeError):  # an encoding this reader does not know: skipped
                        data.skipped += 1
                        continue
                    if not _fits(topic, message):  # another tool's message on a channel of ours
                        data.skipped += 1
                        continue
                    data.messages.setdefault(topic, []).append((record.log_time / 1e9, message))
                elif isinstance(record, Metadata) and record.name == "run":
                    data.metadata.update(record.metadata)
                elif isinstance(record, Footer):
                    data.complete = True
        except (McapError, EOFError, ValueError, OSError) as exc:
            data.error = f"{type(exc).__name__}: {exc}"
        except Exception as exc:  # a torn final record can surface as any decoding error
            data.error = f"{type(exc).__name__}: {exc}"
    data.complete = data.complete and not data.error  # a footer without the closing magic is a cut file
    return data
