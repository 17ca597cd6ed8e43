"""A hostile board on a pseudo-terminal: it answers HELLO, sends good reports for a while, then
misbehaves in one mode, and records every frame the laptop sent it (real serial I/O, as a board)."""

from __future__ import annotations

import os
import select
import threading
import time
import tty

from shelterbot.hal import protocol as P

MODES = {
    "garbage": "random bytes instead of reports",
    "bad_crc": "reports whose CRC is wrong",
    "truncated": "reports cut short before their delimiter",
    "no_delimiter": "report bytes that never end in a zero",
    "bad_ack": "a HELLO_ACK that does not decode",
    "wrong_version": "a HELLO_ACK of another protocol version",
    "stale": "good reports, but only every 0.6 s",
    "stuck": "reports at the usual rate whose board clock never advances",
    "hang": "silence, and nothing read, with the port left open",
}


class HostileBoard:
    """`path` is the pty to give `--hal serial:`; `received` the laptop's frames as (time, kind, message)."""

    def __init__(self, mode: str, good_s: float = 0.0, sensor_hz: float = 20.0, seed: int = 0):
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode}")
        self.mode, self.good_s, self.period = mode, good_s, 1.0 / sensor_hz
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.received: list[tuple[float, P.Msg, object]] = []
        self.hello_at: float | None = None
        self._encoder, self._decoder = P.Encoder(), P.Decoder()
        self._noise = _Lcg(seed)
        self._running = True
        self._thread = threading.Thread(target=self._serve, name=f"hostile-board-{mode}", daemon=True)
        self._thread.start()

    def kinds(self) -> list[P.Msg]:
        return [k for _, k, _ in self.received]

    def close(self) -> None:
        """Stop, then read whatever the laptop left in the pty (a hung board reads it when it wakes)."""
        self._running = False
        self._thread.join(timeout=2)
        self._read()
        os.close(self.master)
        os.close(self.slave)

    def _misbehaving(self, now: float) -> bool:
        return self.hello_at is not None and now - self.hello_at >= self.good_s

    def _serve(self) -> None:
        next_report = time.monotonic()
        while self._running:
            now = time.monotonic()
            hung = self.mode == "hang" and self._misbehaving(now)
            if not hung and select.select([self.master], [], [], 0.005)[0]:
                self._read()
            elif hung:
                time.sleep(0.01)
            now = time.monotonic()
            if self.hello_at is None or hung or now < next_report:
                continue
            period = 0.6 if self.mode == "stale" and self._misbehaving(now) else self.period
            next_report = now + period
            self._write(self._report_bytes(now))

    def _read(self) -> None:
        try:
            data = os.read(self.master, 1 << 20)
        except (BlockingIOError, OSError):
            return
        for kind, _, message in self._decoder.feed(data):
            self.received.append((time.monotonic(), P.Msg(kind), message))
            if kind == P.Msg.HELLO:
                self._answer_hello()

    def _answer_hello(self) -> None:
        ack = P.HelloAck(P.PROTOCOL_VERSION, ("drive", "encoders", "sonars", "bumpers"), 20, 4, "hostile")
        if self.mode == "wrong_version":
            ack = P.HelloAck(P.PROTOCOL_VERSION + 6, ack.capabilities, 20, 4, "hostile")
        frame = self._encoder.encode(P.Msg.HELLO_ACK, ack)
        if self.mode == "bad_ack":
            frame = _corrupt(frame)
        self._write(frame)
        self.hello_at = self.hello_at or time.monotonic()

    def _report_bytes(self, now: float) -> bytes:
        board_ms = int((now - (self.hello_at or now)) * 1000)
        misbehaving = self._misbehaving(now)
        if self.mode == "stuck" and misbehaving:
            board_ms = int(self.good_s * 1000)
        report = P.Sensors(board_ms, 1000, 1000, (800, 900, 1500, 1500), 0, (1500, 1500, 1500, 1500, 1500))
        frame = self._encoder.encode(P.Msg.SENSORS, report)
        if not misbehaving:
            return frame
        if self.mode == "garbage":
            return self._noise.bytes(len(frame))
        if self.mode == "bad_crc":
            return _corrupt(frame)
        if self.mode == "truncated":
            return frame[: len(frame) // 2] + b"\x00"
        if self.mode == "no_delimiter":
            return frame[:-1].replace(b"\x00", b"\x01")
        return frame

    def _write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except (BlockingIOError, OSError):
            pass


def _corrupt(frame: bytes) -> bytes:
    """The frame with one byte of its CRC changed (the COBS code bytes and delimiter left whole)."""
    out = bytearray(frame)
    out[-2] = out[-2] ^ 0x55 or 0x01
    return bytes(out)


class _Lcg:
    """Seeded noise bytes, zeros included: what a wrong baud rate sends."""

    def __init__(self, seed: int):
        self.state = seed * 2654435761 + 1

    def bytes(self, n: int) -> bytes:
        out = bytearray()
        for _ in range(n):
            self.state = (self.state * 6364136223846793005 + 1442695040888963407) % 2**64
            out.append(self.state >> 56)
        return bytes(out)
