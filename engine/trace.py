"""Tick traces in MCAP: what every node did and every blackboard value that changed, per tick.

One file per run. Messages are JSON; the tree's shape is written once per mission, node statuses
as changes (with a full snapshot at the start and every `snapshot_every` ticks), blackboard values
as changes with their types (the clock keys `tick`, `round_elapsed_s` and `round_remaining_s`
are left out: the message times give them). Behaviours and HAL backends add channels of their own
through `Trace.channel`. The writer flushes a chunk at least every `flush_every_s` seconds of wall
time, so a run killed with `kill -9` loses at most that much, and `read_trace` reads the rest.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from ..common.errors import UserError
from ..common.messages import foxglove_pose, pose_in_frame, stamp  # noqa: F401  (re-exported)
from .builder import BuiltTree
from .registry import Status

_NAMES = {status: status.name.lower() for status in Status}  # success, failure, running, invalid
TOPIC_TREE = "/shelterbot/tree"
TOPIC_STATUS = "/shelterbot/status"
TOPIC_BLACKBOARD = "/shelterbot/blackboard"
TOPIC_EVENTS = "/shelterbot/events"
TOPIC_LOG = "/log"

_LEVELS = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}
FOXGLOVE_LOG_SCHEMA = {
    "title": "foxglove.Log",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
        },
        "level": {"type": "integer", "description": "1 debug, 2 info, 3 warning, 4 error, 5 fatal"},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer"},
    },
}


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    return str(value)


def _encode(obj: Any) -> bytes:
    return json.dumps(obj, default=_jsonable, separators=(",", ":")).encode()


class TraceChannel:
    """One channel of the trace; `write(t, message)` records a JSON-serialisable dict at time t."""

    def __init__(self, trace: Trace, channel_id: int):
        self.trace = trace
        self.channel_id = channel_id
        self.sequence = 0

    def write(self, t: float, message: Any) -> None:
        self.trace.write(self, t, message)


class Trace:
    """Writes one run's MCAP file."""

    def __init__(
        self,
        path: str | Path,
        snapshot_every: int = 100,
        flush_every_s: float = 0.5,
        blackboard: bool = True,
        metadata: dict[str, str] | None = None,
    ):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")  # closed by close(), on every exit path
        self._writer = Writer(self._file, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="shelterbot")
        if metadata:
            self._writer.add_metadata("run", {k: str(v) for k, v in metadata.items()})
        self._channels: dict[str, TraceChannel] = {}
        self.snapshot_every = snapshot_every
        self.flush_every_s = flush_every_s
        self._flushed = time.monotonic()
        self.record_blackboard = blackboard
        self._last: list[str] = []
        self._last_ticked: list[int] = []
        self._tree_index = -1
        self.closed = False
        self._status = self.channel(TOPIC_STATUS, "shelterbot.TickStatus")
        self._tree = self.channel(TOPIC_TREE, "shelterbot.Tree")
        self._board = self.channel(TOPIC_BLACKBOARD, "shelterbot.Blackboard")
        self._events = self.channel(TOPIC_EVENTS, "shelterbot.Event")
        self._log = self.channel(TOPIC_LOG, "foxglove.Log", FOXGLOVE_LOG_SCHEMA)

    def channel(self, topic: str, schema_name: str, schema: dict | None = None) -> TraceChannel:
        """The channel for `topic`, registered on first use (the API for behaviours and backends)."""
        existing = self._channels.get(topic)
        if existing is not None:
            return existing
        body = schema or {"title": schema_name, "type": "object"}
        schema_id = self._writer.register_schema(schema_name, "jsonschema", json.dumps(body).encode())
        channel_id = self._writer.register_channel(topic, "json", schema_id)
        ch = TraceChannel(self, channel_id)
        self._channels[topic] = ch
        return ch

    def write(self, channel: TraceChannel, t: float, message: Any) -> None:
        if self.closed:
            return
        stamp = max(int(t * 1e9), 0)
        self._writer.add_message(channel.channel_id, stamp, _encode(message), stamp, channel.sequence)
        channel.sequence += 1

    # ---- what the engine records -------------------------------------------------------------

    def tree(self, t: float, mission: str, built: BuiltTree) -> None:
        self._tree_index += 1
        self._tree.write(t, {"tree": self._tree_index, "mission": mission, "nodes": built.describe()})
        self._last = []
        self._last_ticked = []

    def event(self, t: float, tick: int, event: str, **detail: Any) -> None:
        self._events.write(t, {"tick": tick, "event": event, **detail})

    def log(self, t: float, level: str, message: str, name: str = "") -> None:
        self._log.write(
            t,
            {
                "timestamp": stamp(t),
                "level": _LEVELS.get(level, 2),
                "message": message,
                "name": name,
                "file": "",
                "line": 0,
            },
        )

    def tick(
        self,
        t: float,
        tick: int,
        built: BuiltTree,
        changes: dict[str, Any],
        types: dict,
        halt: bool = False,
        ticked: set[int] | None = None,
    ) -> None:
        """Record one tick: the statuses that changed and which nodes were ticked, if that changed.

        `halt` marks the record made after halting the tree at the end of a tick (nothing ticked)."""
        statuses = [n.status for n in built.nodes]
        visited = sorted(ticked or ())
        full = not self._last or tick % self.snapshot_every == 0
        if full:
            everything = {i: _NAMES[st] for i, st in enumerate(statuses)}
            record = {"tick": tick, "tree": self._tree_index, "full": True, "status": everything, "ticked": visited}
            self._status.write(t, record)
        else:
            pairs = enumerate(zip(statuses, self._last, strict=True))
            diff = {i: _NAMES[st] for i, (st, old) in pairs if st is not old}
            if diff or visited != self._last_ticked:
                record = {"tick": tick, "tree": self._tree_index, "full": False, "status": diff}
                if visited != self._last_ticked:
                    record["ticked"] = visited
                if halt:
                    record["halt"] = True
                self._status.write(t, record)
        self._last = statuses
        self._last_ticked = visited
        if changes and self.record_blackboard:
            self._board.write(t, {"tick": tick, "values": changes, "types": {k: types[k].type for k in changes}})
        now = time.monotonic()
        if now - self._flushed >= self.flush_every_s:
            self._flushed = now
            self._writer.flush()

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.finish()
        finally:
            self._file.close()


# ---- reading --------------------------------------------------------------------------------


@dataclass
class TraceData:
    """A trace read back: per channel, (time, message) pairs in order."""

    path: Path
    messages: dict[str, list[tuple[float, Any]]] = field(default_factory=dict)
    schemas: dict[str, str] = field(default_factory=dict)
    complete: bool = False
    error: str = ""
    metadata: dict[str, str] = field(default_factory=dict)  # the run's: mission, seed, hal, map
    skipped: int = 0  # messages that were not JSON (a foreign channel's), left out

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


def read_trace(path: str | Path) -> TraceData:
    """Read a trace, complete or not: a file cut short (a killed run) yields what was flushed."""
    path = Path(path)
    if not path.is_file():
        what = "no such trace file" if not path.exists() else "not a regular file"
        raise UserError.single(str(path), "file", f"cannot read the trace: {what}", "give a .mcap trace file")
    data = TraceData(path)
    channels: dict[int, str] = {}
    schemas: dict[int, str] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = record.topic
                    data.schemas[record.topic] = schemas.get(record.schema_id, "")
                elif isinstance(record, Message):
                    topic = channels.get(record.channel_id, str(record.channel_id))
                    try:
                        message = json.loads(record.data)
                    except ValueError:  # a foreign channel's binary message: skipped, the rest is read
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
    return data
