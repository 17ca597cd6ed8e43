"""A run served live: the trace's channels over the Foxglove WebSocket protocol (foxglove-sdk), so
Foxglove, Lichtblick or the trace viewer's live mode watch it while it runs.

Messages carry the run's clock (the simulated one in `sim`), which the server also broadcasts. A
client that subscribes late is sent what it needs to draw the present at once: the tree, the robot
profile, the arena, every node's current status, the whole blackboard, the run's events and the
newest log lines; the status and blackboard snapshots go again with the run's messages for a
second after, in case the first copies were lost, and at least once a second in any case. (The
SDK logs these to every subscriber of the channel, so a client already subscribed may get them
more than once.)
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from typing import Any

import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ServerListener

from ..common.errors import UserError
from .trace_read import TOPIC_BLACKBOARD, TOPIC_EVENTS, TOPIC_LOG, TOPIC_STATUS, TOPIC_TREE

DEFAULT_PORT = 8765
DRAIN_S = 0.25
RESEND_FOR_S, RESEND_EVERY_S = 1.0, 0.1  # after a subscription, send its snapshot again this long, this often
SNAPSHOT_EVERY_S = 1.0  # and whatever the subscriptions, the status and blackboard snapshots go at least this often
_SNAPSHOTS = (TOPIC_STATUS, TOPIC_BLACKBOARD)
_FIRST_AND_LAST = (TOPIC_TREE, "/robot/profile", "/sim/scene")  # the scene's first message is the arena
_RECENT = {TOPIC_EVENTS: 1000, TOPIC_LOG: 200}  # the newest so many of these


@dataclass(frozen=True)
class Address:
    host: str
    port: int

    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"


def parse_address(text: str, option: str = "--live") -> Address:
    """`[HOST:]PORT` as an address; the host defaults to 127.0.0.1 (this machine only)."""
    host, _, port_text = text.rpartition(":")
    host = host.strip("[]") or "127.0.0.1"
    try:
        port = int(port_text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise UserError.single(
            "<command line>",
            "bad-option",
            f"{option} {text!r}: not [HOST:]PORT",
            "give a port, e.g. 8765 or 127.0.0.1:8765",
        )
    return Address(host, port)


class _Latest:
    """What a late subscriber is sent: per topic, the messages that still describe the present."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.kept: dict[str, list[tuple[Any, Any, int]]] = {}  # topic -> [(channel, payload, log time)]
        self.status: dict[str, Any] = {}
        self.board: dict[str, Any] = {"values": {}, "types": {}}
        self.pending: dict[str, tuple[float, float]] = {}  # topic -> (resend until, next resend), `resend_later`
        self.next_snapshot = {topic: 0.0 for topic in _SNAPSHOTS}  # topic -> when its snapshot is due again

    def remember(self, topic: str, channel: Any, payload: Any, stamp: int) -> None:
        with self.lock:
            if topic in _FIRST_AND_LAST:
                kept = self.kept.get(topic, [])
                self.kept[topic] = [*kept[:1], (channel, payload, stamp)]
            elif topic in _RECENT:
                kept = self.kept.setdefault(topic, [])
                kept.append((channel, payload, stamp))
                del kept[: -_RECENT[topic]]
            elif topic == TOPIC_STATUS:
                record = json.loads(payload)
                if record["full"] or record["tree"] != self.status.get("tree"):
                    self.status = {"tree": record["tree"], "status": {}, "ticked": []}
                self.status["status"].update(record["status"])
                self.status["tick"] = record["tick"]
                self.status["ticked"] = record.get("ticked", self.status["ticked"])
                self.kept[topic] = [(channel, None, stamp)]
            elif topic == TOPIC_BLACKBOARD:
                record = json.loads(payload)
                self.board["values"].update(record["values"])
                self.board["types"].update(record["types"])
                self.board["tick"] = record["tick"]
                self.kept[topic] = [(channel, None, stamp)]

    def resend_later(self, topic: str) -> None:
        """Send `topic`'s present again with the run's messages, every RESEND_EVERY_S for RESEND_FOR_S,
        if it is a full snapshot (the status, the blackboard: more copies are harmless): the SDK may call
        `on_subscribe` before the new subscription takes messages, which loses what it sends."""
        if topic in _SNAPSHOTS:
            now = time.monotonic()
            with self.lock:
                self.pending[topic] = (now + RESEND_FOR_S, now)

    def take_pending(self) -> list[tuple[Any, Any, int]]:
        """The snapshots due now: those `resend_later` asked for, and any not sent for SNAPSHOT_EVERY_S
        (a run in a steady phase changes no status, and a subscriber whose first copies were lost
        would otherwise wait for a change)."""
        now = time.monotonic()
        if not self.pending and now < min(self.next_snapshot.values()):  # the common case: no lock
            return []
        with self.lock:
            due = {topic for topic, (_, at) in self.pending.items() if now >= at}
            for topic in due:
                until, _ = self.pending[topic]
                if now + RESEND_EVERY_S < until:
                    self.pending[topic] = (until, now + RESEND_EVERY_S)
                else:
                    del self.pending[topic]
            due |= {topic for topic, at in self.next_snapshot.items() if now >= at and topic in self.kept}
            for topic in due:
                self.next_snapshot[topic] = now + SNAPSHOT_EVERY_S
        return [message for topic in sorted(due) for message in self.for_subscriber(topic)]

    def for_subscriber(self, topic: str) -> list[tuple[Any, Any, int]]:
        with self.lock:
            kept = list(self.kept.get(topic, []))
            if topic == TOPIC_STATUS and kept:
                snapshot = {**self.status, "full": True}
                return [(kept[0][0], json.dumps(snapshot).encode(), kept[0][2])]
            if topic == TOPIC_BLACKBOARD and kept:
                return [(kept[0][0], json.dumps(self.board, default=str).encode(), kept[0][2])]
            return kept


class _Listener(ServerListener):
    def __init__(self, latest: _Latest):
        self.latest = latest

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        for target, payload, stamp in self.latest.for_subscriber(channel.topic):
            target.log(payload, log_time=stamp)
        self.latest.resend_later(channel.topic)


class LiveServer:
    """A Foxglove WebSocket server for one run's trace channels; `close()` stops it."""

    def __init__(self, address: Address, name: str = "shelterbot"):
        self.context = foxglove.Context()
        self.latest = _Latest()
        try:
            self.server = foxglove.start_server(
                name=name,
                host=address.host,
                port=address.port,
                context=self.context,
                server_listener=_Listener(self.latest),
                capabilities=[Capability.Time],
            )
        except Exception as exc:  # the SDK raises its own error type for a port in use or a bad host
            raise UserError.single(
                "<command line>",
                "live-server",
                f"--live {address.host}:{address.port}: cannot serve there ({exc})",
                "give a free port, e.g. --live 8766, or 0 for any free one",
            ) from None
        self.address = Address(address.host, self.server.port)

    def remember(self, topic: str, channel: Any, payload: Any, stamp: int) -> None:
        self.latest.remember(topic, channel, payload, stamp)
        for target, resent, at in self.latest.take_pending():
            target.log(resent, log_time=at)
        if topic == TOPIC_STATUS:
            self.server.broadcast_time(stamp)

    def close(self) -> None:
        """Stop serving, once the clients have had a moment to receive the run's last messages."""
        time.sleep(DRAIN_S)
        self.server.stop()
