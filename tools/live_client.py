"""A small client of a live run (the Foxglove WebSocket protocol, `foxglove.sdk.v1`): subscribe to
topics and receive their messages decoded by the schemas the server advertised."""

from __future__ import annotations

import asyncio
import base64
import json
import math
import struct
import time
from dataclasses import dataclass
from typing import Any

from ..engine.trace_read import ProtobufDecoder

SUBPROTOCOL = "foxglove.sdk.v1"
_MESSAGE_DATA = 1


@dataclass
class LiveMessage:
    topic: str
    log_time_s: float  # the run's clock
    received_s: float  # time.monotonic() when it arrived
    message: Any  # plain values, as `read_trace` gives them
    channel: dict[str, Any]  # the advertisement: encoding, schemaName, schemaEncoding, schema


def _decoder(channel: dict[str, Any], protobuf: ProtobufDecoder):
    if channel["encoding"] == "json":
        return json.loads
    if channel["encoding"] == "protobuf":
        protobuf.add_schema(channel["id"], channel["schemaName"], base64.b64decode(channel["schema"]))
        return lambda data: protobuf.decode(channel["id"], data)
    return None


async def _session(url: str, topics: set[str], handle, seconds: float, connect_s: float) -> str:
    """Connect, subscribe and pass each message to `handle` until it returns True; returns why it ended:
    "done", "timeout" or "closed" (the server went away)."""
    import websockets

    deadline = time.monotonic() + connect_s
    while True:
        try:
            ws = await websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.1)
    channels: dict[int, dict[str, Any]] = {}
    decoders: dict[int, Any] = {}
    protobuf = ProtobufDecoder()
    next_id = 1
    end = time.monotonic() + seconds
    async with ws:
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return "timeout"
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=None if math.isinf(left) else left)
            except TimeoutError:
                return "timeout"
            except websockets.ConnectionClosed:
                return "closed"
            if isinstance(frame, str):
                op = json.loads(frame)
                if op.get("op") != "advertise":
                    continue
                wanted = []
                for channel in op["channels"]:
                    if channel["topic"] in topics or not topics:
                        decoders[next_id] = _decoder(channel, protobuf)
                        channels[next_id] = channel
                        wanted.append({"id": next_id, "channelId": channel["id"]})
                        next_id += 1
                if wanted:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))
            elif frame and frame[0] == _MESSAGE_DATA:
                subscription, log_time = struct.unpack_from("<IQ", frame, 1)
                decode = decoders.get(subscription)
                if decode is None:
                    continue
                channel = channels[subscription]
                message = LiveMessage(channel["topic"], log_time / 1e9, time.monotonic(), decode(frame[13:]), channel)
                if handle(message):
                    return "done"


def watch(url: str, handle, topics: set[str] | None = None, seconds: float = math.inf, connect_s: float = 10.0) -> str:
    """Pass every message of `topics` (all when None) to `handle(message)` until it returns True, the
    server closes ("closed") or `seconds` pass ("timeout"); waits up to `connect_s` for the server."""
    return asyncio.run(_session(url, set(topics or ()), handle, seconds, connect_s))


def receive(
    url: str, topics: set[str] | None = None, until=None, seconds: float = 10.0, connect_s: float = 10.0
) -> list[LiveMessage]:
    """The messages of `topics` (all when None) received within `seconds`, or until `until(messages)`
    is true; waits up to `connect_s` for the server to come up."""
    got: list[LiveMessage] = []
    done = until or (lambda _: False)

    def keep(message: LiveMessage) -> bool:
        got.append(message)
        return done(got)

    watch(url, keep, topics, seconds, connect_s)
    return got
