"""A small client of a live run (the Foxglove WebSocket protocol, `foxglove.sdk.v1`): subscribe to
topics and receive their messages decoded by the schemas the server advertised."""

from __future__ import annotations

import asyncio
import base64
import json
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


async def _receive(url: str, topics: set[str], until, seconds: float, connect_s: float) -> list[LiveMessage]:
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
    out: list[LiveMessage] = []
    channels: dict[int, dict[str, Any]] = {}
    decoders: dict[int, Any] = {}
    protobuf = ProtobufDecoder()
    next_id = 1
    end = time.monotonic() + seconds
    async with ws:
        while time.monotonic() < end and not until(out):
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(end - time.monotonic(), 0.01))
            except TimeoutError:
                break
            except websockets.ConnectionClosed:
                break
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
                message = decode(frame[13:])
                out.append(LiveMessage(channel["topic"], log_time / 1e9, time.monotonic(), message, channel))
    return out


def receive(
    url: str, topics: set[str] | None = None, until=None, seconds: float = 10.0, connect_s: float = 10.0
) -> list[LiveMessage]:
    """The messages of `topics` (all when None) received within `seconds`, or until `until(messages)`
    is true; waits up to `connect_s` for the server to come up."""
    return asyncio.run(_receive(url, set(topics or ()), until or (lambda _: False), seconds, connect_s))
