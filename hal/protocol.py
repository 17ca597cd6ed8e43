"""The binary protocol between the laptop and the robot's microcontroller board.

A frame is `COBS(type, seq, body, crc16)` followed by one zero byte. COBS keeps zeros out of the
frame, so a reader that lost its place (noise, a replug) finds the next frame at the next zero; the
CRC-16/CCITT-FALSE over type, seq and body rejects corrupt frames; the sequence number (one byte,
per sender) shows lost frames. All integers are little-endian. See `docs/board-protocol.md`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from enum import IntEnum

from cobs import cobs

from .profiles import CAPABILITIES

PROTOCOL_VERSION = 1
WATCHDOG_S = 0.25  # the board stops the motors when no frame from the laptop came for this long
MAX_FRAME = 512  # bytes before COBS; a longer run without a zero is noise
NO_RANGE_MM = 0xFFFF  # a sonar reading that is missing or invalid


class Msg(IntEnum):
    HELLO = 0x01  # laptop -> board: protocol version
    HELLO_ACK = 0x02  # board -> laptop: version, capabilities, sensor rate, sonar count, name
    WHEEL_PWM = 0x10  # laptop -> board: left, right (int16, -pwm_max..pwm_max)
    SERVOS = 0x11  # laptop -> board: (channel u8, pulse_us u16) pairs
    STOP = 0x12  # laptop -> board: every actuator stops (motors off, servos hold)
    HEARTBEAT = 0x13  # laptop -> board: nothing but "I am alive" (feeds the watchdog)
    SENSORS = 0x20  # board -> laptop: the sensor report, at a fixed rate
    EVENT = 0x21  # board -> laptop: a line of text (watchdog tripped, stopped, ...)


class Servo(IntEnum):
    SHOULDER = 0
    ELBOW = 1
    GRIPPER = 2
    FLIPPER = 3
    DOOR = 4
    REAR_WALL = 5  # the drive-over design's channel


# capability bits in HELLO_ACK: bit i is the profiles' i-th capability name
CAPABILITY_BITS = CAPABILITIES

# SENSORS flags
BUMP_LEFT, BUMP_RIGHT, GRIPPER_SWITCH, WATCHDOG_TRIPPED = 1, 2, 4, 8


class FrameError(ValueError):
    """A frame that cannot be decoded: bad COBS, bad CRC, too short, or an unknown type."""


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF): the check most board libraries ship."""
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def encode_frame(kind: int, seq: int, body: bytes = b"") -> bytes:
    payload = bytes((kind & 0xFF, seq & 0xFF)) + body
    if len(payload) + 2 > MAX_FRAME:
        raise ValueError(f"frame of {len(payload) + 2} bytes is over {MAX_FRAME}")
    return cobs.encode(payload + struct.pack("<H", crc16(payload))) + b"\x00"


def decode_frame(encoded: bytes) -> tuple[int, int, bytes]:
    """(type, seq, body) of one frame without its zero delimiter."""
    try:
        raw = cobs.decode(encoded)
    except cobs.DecodeError as exc:
        raise FrameError(f"bad COBS: {exc}") from None
    if len(raw) < 4:
        raise FrameError(f"frame too short ({len(raw)} bytes)")
    payload, (crc,) = raw[:-2], struct.unpack("<H", raw[-2:])
    if crc16(payload) != crc:
        raise FrameError("bad CRC")
    return payload[0], payload[1], payload[2:]


# ---- messages -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Hello:
    version: int = PROTOCOL_VERSION

    def body(self) -> bytes:
        return struct.pack("<B", self.version)

    @classmethod
    def parse(cls, body: bytes) -> Hello:
        return cls(*struct.unpack("<B", body[:1]))


@dataclass(frozen=True)
class HelloAck:
    version: int
    capabilities: tuple[str, ...]
    sensor_hz: int
    sonars: int
    name: str

    def body(self) -> bytes:
        bits = sum(1 << i for i, c in enumerate(CAPABILITY_BITS) if c in self.capabilities)
        name = self.name.encode()[:32]
        return struct.pack("<BHBB", self.version, bits, self.sensor_hz, self.sonars) + name

    @classmethod
    def parse(cls, body: bytes) -> HelloAck:
        version, bits, hz, sonars = struct.unpack("<BHBB", body[:5])
        caps = tuple(c for i, c in enumerate(CAPABILITY_BITS) if bits & (1 << i))
        return cls(version, caps, hz, sonars, body[5:].decode(errors="replace"))


@dataclass(frozen=True)
class WheelPwm:
    left: int
    right: int

    def body(self) -> bytes:
        return struct.pack("<hh", self.left, self.right)

    @classmethod
    def parse(cls, body: bytes) -> WheelPwm:
        return cls(*struct.unpack("<hh", body[:4]))


@dataclass(frozen=True)
class Servos:
    pulses: tuple[tuple[int, int], ...]  # (Servo channel, pulse in microseconds)

    def body(self) -> bytes:
        return b"".join(struct.pack("<BH", ch, round(us)) for ch, us in self.pulses)

    @classmethod
    def parse(cls, body: bytes) -> Servos:
        if len(body) % 3:
            raise FrameError("servo body is not whole (channel, pulse) pairs")
        return cls(tuple(struct.unpack_from("<BH", body, i) for i in range(0, len(body), 3)))


@dataclass(frozen=True)
class Sensors:
    """The board's report: its clock, encoder counts, sonar ranges, switches and the servo pulses it
    is driving now (so the laptop sees what the board did, not what it asked)."""

    board_ms: int
    left_ticks: int
    right_ticks: int
    sonar_mm: tuple[int, ...]
    flags: int
    servos_us: tuple[int, ...] = field(default=())

    def body(self) -> bytes:
        head = struct.pack("<IiiB", self.board_ms & 0xFFFFFFFF, self.left_ticks, self.right_ticks, len(self.sonar_mm))
        sonars = struct.pack(f"<{len(self.sonar_mm)}H", *self.sonar_mm)
        servos = struct.pack(f"<BB{len(self.servos_us)}H", self.flags, len(self.servos_us), *self.servos_us)
        return head + sonars + servos

    @classmethod
    def parse(cls, body: bytes) -> Sensors:
        board_ms, left, right, n = struct.unpack_from("<IiiB", body, 0)
        off = 13
        sonar = struct.unpack_from(f"<{n}H", body, off)
        off += 2 * n
        flags, m = struct.unpack_from("<BB", body, off)
        servos = struct.unpack_from(f"<{m}H", body, off + 2)
        return cls(board_ms, left, right, tuple(sonar), flags, tuple(servos))


@dataclass(frozen=True)
class Event:
    text: str

    def body(self) -> bytes:
        return self.text.encode()[: MAX_FRAME - 8]

    @classmethod
    def parse(cls, body: bytes) -> Event:
        return cls(body.decode(errors="replace"))


@dataclass(frozen=True)
class Empty:
    def body(self) -> bytes:
        return b""

    @classmethod
    def parse(cls, body: bytes) -> Empty:
        return cls()


MESSAGES: dict[int, type] = {
    Msg.HELLO: Hello,
    Msg.HELLO_ACK: HelloAck,
    Msg.WHEEL_PWM: WheelPwm,
    Msg.SERVOS: Servos,
    Msg.STOP: Empty,
    Msg.HEARTBEAT: Empty,
    Msg.SENSORS: Sensors,
    Msg.EVENT: Event,
}


def parse_message(kind: int, body: bytes):
    cls = MESSAGES.get(kind)
    if cls is None:
        raise FrameError(f"unknown message type 0x{kind:02x}")
    try:
        return cls.parse(body)
    except struct.error as exc:
        raise FrameError(f"{Msg(kind).name} body of {len(body)} bytes: {exc}") from None


class Encoder:
    """Frames messages with this sender's running sequence number."""

    def __init__(self) -> None:
        self.seq = 0

    def encode(self, kind: Msg, message=None) -> bytes:
        frame = encode_frame(kind, self.seq, message.body() if message is not None else b"")
        self.seq = (self.seq + 1) & 0xFF
        return frame


@dataclass
class DecoderStats:
    frames: int = 0
    corrupt: int = 0  # bad COBS, CRC, length or type
    overlong: int = 0  # runs of bytes without a delimiter, longer than any frame
    lost: int = 0  # frames missing by their sequence numbers


_SESSION_STARTS = (Msg.HELLO, Msg.HELLO_ACK)  # a new sender session: its sequence starts afresh


class Decoder:
    """Turns a byte stream into (kind, seq, message) tuples; bad frames are dropped and counted.
    A HELLO or HELLO_ACK starts a new session: a gap before it is not counted as lost frames."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self._skipping = False
        self._last_seq: int | None = None
        self.stats = DecoderStats()

    @property
    def pending(self) -> int:
        """Bytes held while waiting for a frame's delimiter."""
        return len(self._buf)

    def resync(self) -> None:
        """Forget a partial frame and the sequence (after a reconnection); the counts stay."""
        self._buf.clear()
        self._skipping = False
        self._last_seq = None

    def feed(self, data: bytes) -> list[tuple[int, int, object]]:
        out = []
        for byte in data:
            if byte != 0:
                if self._skipping:
                    continue
                self._buf.append(byte)
                if len(self._buf) > MAX_FRAME + MAX_FRAME // 254 + 2:
                    self.stats.overlong += 1
                    self._buf.clear()
                    self._skipping = True  # drop everything up to the next delimiter
                continue
            if self._skipping:
                self._skipping = False
                continue
            if not self._buf:
                continue
            encoded = bytes(self._buf)
            self._buf.clear()
            try:
                kind, seq, body = decode_frame(encoded)
                message = parse_message(kind, body)
            except FrameError:
                self.stats.corrupt += 1
                continue
            if self._last_seq is not None and kind not in _SESSION_STARTS:
                self.stats.lost += (seq - self._last_seq - 1) & 0xFF
            self._last_seq = seq
            self.stats.frames += 1
            out.append((kind, seq, message))
        return out
