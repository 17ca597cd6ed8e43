"""Tick traces in MCAP, written through foxglove-sdk: what every node did and every blackboard
value that changed, per tick, and the same channels served live when a `LiveServer` is given.

The project's channels are JSON with schemas made from their pydantic models (`trace_messages`);
Foxglove's types go through foxglove-sdk's typed channels. The tree's shape is written once per
mission, node statuses as changes (a full snapshot at the start and every `snapshot_every` ticks),
blackboard values as changes with their types (the clock keys are left out: message times give
them). Behaviours and backends add channels through `Trace.channel` and `Trace.foxglove_channel`.
A chunk is flushed at least every `flush_every_s` of wall time, so `kill -9` loses at most that.
"""

from __future__ import annotations

import json
import time
from itertools import compress
from operator import attrgetter, is_not
from pathlib import Path
from typing import Any

import foxglove
from foxglove.channels import LogChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from ..common.messages import log_message
from ..common.trace_messages import Blackboard, Event, TickStatus, Tree, TreeNode, json_schema, schema_name, to_json
from .builder import BuiltTree
from .registry import Status
from .trace_read import (  # noqa: F401  (re-exported: the trace's readers import them from here)
    TOPIC_BLACKBOARD,
    TOPIC_EVENTS,
    TOPIC_LOG,
    TOPIC_STATUS,
    TOPIC_TREE,
    TraceData,
    read_trace,
)

_NAMES = {status: status.name.lower() for status in Status}  # success, failure, running, invalid
_status_of = attrgetter("status")
_LEVELS = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}


def _nanoseconds(t: float) -> int:
    return max(int(t * 1e9), 0)


class TraceChannel:
    """One JSON channel of the trace; `write(t, message)` records a message of its model at time t."""

    def __init__(self, trace: Trace, topic: str, targets: list[foxglove.Channel]):
        self.trace = trace
        self.topic = topic
        self.targets = targets

    def write(self, t: float, message: Any) -> None:
        if self.trace.closed:
            return
        data, stamp = to_json(message), _nanoseconds(t)
        for target in self.targets:
            target.log(data, log_time=stamp)
        if self.trace.live is not None:
            self.trace.live.remember(self.topic, self.targets[-1], data, stamp)


class FoxgloveChannel(TraceChannel):
    """One channel of a Foxglove type (foxglove-sdk's typed channel); `write` takes its message."""

    def write(self, t: float, message: Any) -> None:
        if self.trace.closed:
            return
        stamp = _nanoseconds(t)
        for target in self.targets:
            target.log(message, log_time=stamp)
        if self.trace.live is not None:
            self.trace.live.remember(self.topic, self.targets[-1], message, stamp)


class Trace:
    """One run's trace: an MCAP file at `path` (None: no file) and, with `live`, a live server."""

    def __init__(
        self,
        path: str | Path | None,
        snapshot_every: int = 100,
        flush_every_s: float = 0.5,
        blackboard: bool = True,
        metadata: dict[str, str] | None = None,
        live: Any = None,
    ):
        self.path = Path(path) if path is not None else None
        self.live = live
        self._contexts: list[foxglove.Context] = []
        self._writer = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            context = foxglove.Context()
            options = MCAPWriteOptions(compression=MCAPCompression.Zstd, chunk_size=256 * 1024, profile="")
            # claim_output has already refused to overwrite what shelterbot did not write
            self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=context, writer_options=options)
            if metadata:
                self._writer.write_metadata("run", {k: str(v) for k, v in metadata.items()})
            self._contexts.append(context)
        if live is not None:  # last: a channel's live side is the last of its targets
            self._contexts.append(live.context)
        self._channels: dict[str, TraceChannel] = {}
        self.snapshot_every = snapshot_every
        self.flush_every_s = flush_every_s
        self._flushed = time.monotonic()
        self.record_blackboard = blackboard
        self._last: list[str] = []
        self._last_ticked: list[int] = []
        self._last_ticked_set: set[int] | None = None  # the set `_last_ticked` was sorted from
        self._tree_index = -1
        self.closed = False
        self._status = self.channel(TOPIC_STATUS, TickStatus)
        self._tree = self.channel(TOPIC_TREE, Tree)
        self._board = self.channel(TOPIC_BLACKBOARD, Blackboard)
        self._events = self.channel(TOPIC_EVENTS, Event)
        self._log = self.foxglove_channel(TOPIC_LOG, LogChannel)

    def channel(self, topic: str, model: type) -> TraceChannel:
        """The JSON channel for `topic`, of `model`'s messages, registered on first use."""
        existing = self._channels.get(topic)
        if existing is not None:
            return existing
        body = json.dumps(json_schema(model)).encode()
        targets = [
            foxglove.Channel(
                topic,
                schema=foxglove.Schema(name=schema_name(model), encoding="jsonschema", data=body),
                message_encoding="json",
                context=context,
            )
            for context in self._contexts
        ]
        channel = self._channels[topic] = TraceChannel(self, topic, targets)
        return channel

    def foxglove_channel(self, topic: str, kind: type) -> TraceChannel:
        """The channel for `topic` of a Foxglove type: `kind` is a `foxglove.channels` class."""
        existing = self._channels.get(topic)
        if existing is not None:
            return existing
        targets = [kind(topic, context=context) for context in self._contexts]
        channel = self._channels[topic] = FoxgloveChannel(self, topic, targets)
        return channel

    # ---- what the engine records -------------------------------------------------------------

    def tree(self, t: float, mission: str, built: BuiltTree) -> None:
        self._tree_index += 1
        nodes = [TreeNode(**node) for node in built.describe()]
        self._tree.write(t, Tree(tree=self._tree_index, mission=mission, nodes=nodes))
        self._last = []
        self._last_ticked = []
        self._last_ticked_set = None

    def event(self, t: float, tick: int, event: str, **detail: Any) -> None:
        self._events.write(t, Event(tick=tick, event=event, **detail))

    def log(self, t: float, level: str, message: str, name: str = "") -> None:
        self._log.write(t, log_message(t, _LEVELS.get(level, 2), message, name))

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
        statuses = list(map(_status_of, built.nodes))
        same_visit = ticked is not None and ticked is self._last_ticked_set
        visited = self._last_ticked if same_visit else sorted(ticked or ())
        self._last_ticked_set = ticked
        full = not self._last or tick % self.snapshot_every == 0
        if full:
            everything = {i: _NAMES[st] for i, st in enumerate(statuses)}
            self._status.write(
                t, TickStatus(tick=tick, tree=self._tree_index, full=True, status=everything, ticked=visited)
            )
        else:
            changed = compress(range(len(statuses)), map(is_not, statuses, self._last))
            diff = {i: _NAMES[statuses[i]] for i in changed}
            if diff or visited != self._last_ticked:
                record: dict[str, Any] = {"tick": tick, "tree": self._tree_index, "full": False, "status": diff}
                if visited != self._last_ticked:
                    record["ticked"] = visited
                if halt:
                    record["halt"] = True
                self._status.write(t, TickStatus(**record))
        self._last = statuses
        self._last_ticked = visited
        if changes and self.record_blackboard:
            board = Blackboard(tick=tick, values=changes, types={k: types[k].type for k in changes})
            self._board.write(t, board)
        now = time.monotonic()
        if self._writer is not None and now - self._flushed >= self.flush_every_s:
            self._flushed = now
            self._writer.flush()

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self._writer is not None:
            self._writer.close()
