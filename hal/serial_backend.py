"""The HAL backend for the real robot: the board protocol over pyserial.

Addressed as `serial:/dev/ttyUSB0?baud=115200` (options: `baud`, `reconnect_s`, the time to wait
for a replugged board before giving up, and `hello_s`). A reader thread decodes the board's
sensor reports and stamps each with the HAL clock; a heartbeat keeps the board's 250 ms watchdog
quiet. Reports older than the profile's `freshness.max_age_s`, or whose board clock stopped, are a
fault (`health`); while the port is being reopened after an unplug the run waits (`waiting`).
Every exit path sends STOP.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Literal
from urllib.parse import parse_qs, urlsplit

import serial

from ..common.errors import UserError
from .base import Hal
from .clock import WallClock
from .freshness import FreshnessWatch, HalFault, guard_reads
from .interfaces import ArmState, BumperReading, EncoderReading, HopperState, SonarReading
from .profiles import RobotProfile
from .protocol import (
    BUMP_LEFT,
    BUMP_RIGHT,
    GRIPPER_SWITCH,
    NO_RANGE_MM,
    PROTOCOL_VERSION,
    Decoder,
    Encoder,
    Hello,
    HelloAck,
    Msg,
    Sensors,
    Servo,
    Servos,
    WheelPwm,
)

HEARTBEAT_S = 0.1
REPORTS = "sensor report"


@dataclass(frozen=True)
class SerialAddress:
    port: str
    baud: int = 115200
    reconnect_s: float = 5.0
    hello_s: float = 3.0


def parse_address(text: str) -> SerialAddress:
    """`serial:PORT?baud=N&reconnect_s=S`; a bad address is a user error naming what to write."""
    hint = "write it as serial:/dev/ttyUSB0?baud=115200"
    if not text.startswith("serial:"):
        raise UserError.single("--hal", "bad-hal", f"'{text}' is not a serial address", hint)
    parts = urlsplit(text[len("serial:") :])
    if not parts.path:
        raise UserError.single("--hal", "bad-hal", "the serial address names no port", hint)
    options = {k: v[-1] for k, v in parse_qs(parts.query, keep_blank_values=True).items()}
    known = {"baud": int, "reconnect_s": float, "hello_s": float}
    values: dict[str, Any] = {}
    for key, value in options.items():
        if key not in known:
            raise UserError.single("--hal", "bad-hal", f"unknown serial option '{key}'", f"known: {', '.join(known)}")
        try:
            values[key] = known[key](value)
        except ValueError:
            raise UserError.single("--hal", "bad-hal", f"serial option {key}={value!r} is not a number", hint) from None
        low, high = _OPTION_RANGES[key]
        if not low <= values[key] <= high:  # also refuses nan
            raise UserError.single(
                "--hal", "bad-hal", f"serial option {key}={value!r} is out of range", f"{key} is from {low} to {high}"
            )
    return SerialAddress(parts.path, **values)


_OPTION_RANGES = {"baud": (50, 10_000_000), "reconnect_s": (0.0, 3600.0), "hello_s": (0.01, 3600.0)}


class BoardLink:
    """The serial port, its reader and heartbeat threads, and the board's latest report."""

    def __init__(self, address: SerialAddress, clock: WallClock, max_age_s: float = 0.3):
        self.address = address
        self.clock = clock
        self.freshness = FreshnessWatch(max_age_s, f"the board on {address.port}")
        self.bad_ack: str | None = None
        self._report_since_reconnect = True
        self.bytes_in = 0
        self._port: serial.Serial | None = None
        self._lock = threading.Lock()
        self._encoder = Encoder()
        self.decoder = Decoder()
        self.board: HelloAck | None = None
        self.latest: Sensors | None = None
        self.latest_t = -math.inf
        self.reports = 0
        self.reconnections = 0
        self.events: list[str] = []
        self.fault: str | None = None
        self.connected = threading.Event()
        self._hello = threading.Event()
        self._closing = False
        self._open()
        self._threads = [
            threading.Thread(target=self._read_loop, name="board-reader", daemon=True),
            threading.Thread(target=self._heartbeat_loop, name="board-heartbeat", daemon=True),
        ]
        for thread in self._threads:
            thread.start()
        answered = self._hello.wait(address.hello_s)
        if answered and self.bad_ack is None:
            self.freshness.expect(REPORTS, clock.now())
            return
        self.send(Msg.STOP)  # whatever is on the other end, it is told to stop before we leave
        self.close()
        if self.bad_ack is not None:
            raise HalFault(self.bad_ack)
        if self.bytes_in:
            d = self.decoder.stats
            raise HalFault(
                f"the board on {address.port} sent {self.bytes_in} bytes but no HELLO_ACK decoded within "
                f"{address.hello_s:g} s ({d.corrupt} corrupt frames, {d.overlong} runs without a delimiter)"
            )
        raise UserError.single(
            address.port,
            "no-board",
            f"no board answered on {address.port} within {address.hello_s:g} s",
            "check the cable and the baud rate, or start `shelterbot board-emulator`",
        )

    def _open(self) -> None:
        try:
            self._port = self._open_port()
        except (serial.SerialException, OSError) as exc:
            raise UserError.single(
                self.address.port,
                "no-port",
                f"cannot open {self.address.port}: {exc}",
                "check the cable and the port's name (ls /dev/serial/by-id/), or start `shelterbot board-emulator`",
            ) from None
        self.connected.set()
        self.send(Msg.HELLO, Hello())

    def _open_port(self) -> serial.Serial:
        return serial.Serial(self.address.port, self.address.baud, timeout=0.05, write_timeout=0.5)

    def send(self, kind: Msg, message=None) -> bool:
        """Send one frame; False when the port is down (the caller's command is lost, as on a cable)."""
        with self._lock:
            port = self._port
            if port is None:
                return False
            try:
                port.write(self._encoder.encode(kind, message))
                return True
            except (serial.SerialException, OSError):
                self._lost()
                return False

    def _lost(self) -> None:
        self._report_since_reconnect = False  # whatever comes after this must be a new report
        if self._port is not None:
            try:
                self._port.close()
            except (serial.SerialException, OSError):
                pass
            self._port = None
            self.connected.clear()

    def _read_loop(self) -> None:
        while not self._closing:
            port = self._port
            if port is None:
                self._reconnect()
                continue
            try:
                data = port.read(max(1, port.in_waiting))
            except (serial.SerialException, OSError, TypeError):
                with self._lock:
                    self._lost()
                continue
            if not data:
                continue
            t = self.clock.now()
            self.bytes_in += len(data)
            for kind, _seq, message in self.decoder.feed(data):
                if kind == Msg.SENSORS:
                    self.latest, self.latest_t = message, t
                    self._report_since_reconnect = True
                    self.reports += 1
                    self.freshness.seen(REPORTS, t, message.board_ms / 1000)
                elif kind == Msg.HELLO_ACK:
                    if message.version != PROTOCOL_VERSION:
                        self.bad_ack = (
                            f"the board on {self.address.port} speaks protocol version {message.version}, "
                            f"not {PROTOCOL_VERSION}: update its firmware or shelterbot"
                        )
                    self.board = message
                    self._hello.set()
                elif kind == Msg.EVENT:
                    self.events.append(message.text)

    def _reconnect(self) -> None:
        deadline = time.monotonic() + self.address.reconnect_s
        while not self._closing and time.monotonic() < deadline:
            time.sleep(0.1)
            try:
                port = self._open_port()
            except (serial.SerialException, OSError):
                continue
            with self._lock:
                self._port = port
                self.decoder.resync()  # drop the half frame the unplug cut
            self.freshness.restart(self.clock.now())
            self.connected.set()
            self.reconnections += 1
            self.send(Msg.HELLO, Hello())
            return
        if not self._closing:
            self.fault = f"the board on {self.address.port} was unplugged and did not come back"
            self._closing = True

    def _heartbeat_loop(self) -> None:
        while not self._closing:
            time.sleep(HEARTBEAT_S)
            if self._port is not None:
                self.send(Msg.HEARTBEAT)

    def report(self) -> tuple[float, Sensors]:
        """The newest sensor report and when it came (HAL clock, s); waits for the first one as long as
        the freshness bound allows, then raises HalFault."""
        deadline = time.monotonic() + self.freshness.max_age_s
        while self.latest is None and time.monotonic() < deadline and self.fault is None:
            time.sleep(0.005)
        if self.latest is None:
            raise HalFault(self.fault or self.health() or f"no sensor report from the board on {self.address.port}")
        return self.latest_t, self.latest

    def health(self) -> str | None:
        """Why the board's reports can no longer be trusted, or None (also None while reconnecting)."""
        if self.fault is not None:
            return self.fault
        if self._port is None:
            return None
        found = self.freshness.check(self.clock.now())
        if found is None:
            return None
        d, pending = self.decoder.stats, self.decoder.pending
        if d.corrupt or d.overlong or pending:
            found += (
                f"; instead came {d.corrupt} corrupt frames, {d.overlong} runs without a delimiter"
                f" and {pending} bytes waiting for a delimiter"
            )
        return found

    def waiting(self) -> str | None:
        """Why the run must wait for the board: its port is being reopened, or it is reopened and its
        first report since has not come (the freshness bound limits that wait); None otherwise."""
        if self.fault is not None:
            return None
        port = self.address.port
        if self._port is None:
            return f"the board on {port} is unplugged: reopening it for up to {self.address.reconnect_s:g} s"
        if not self._report_since_reconnect:
            return f"the board on {port} is back: waiting for its first report"
        return None

    def close(self) -> None:
        """Stop the threads and close the port (the HAL's `stop_all` has sent STOP before)."""
        self._closing = True
        for thread in getattr(self, "_threads", []):
            if thread is not threading.current_thread():
                thread.join(timeout=1.0)
        with self._lock:
            self._lost()


class _Device:
    def __init__(self, link: BoardLink, profile: RobotProfile):
        self.link = link
        self.profile = profile


class SerialDrive(_Device):
    def set_pwm(self, left: int, right: int) -> None:
        m = self.profile.drive.pwm_max
        self.link.send(Msg.WHEEL_PWM, WheelPwm(int(max(-m, min(m, left))), int(max(-m, min(m, right)))))

    def set_velocity(self, left: float, right: float) -> None:
        self.set_pwm(round(self.profile.drive.pwm_for(left)), round(self.profile.drive.pwm_for(right)))

    def stop(self) -> None:
        self.link.send(Msg.WHEEL_PWM, WheelPwm(0, 0))


class SerialEncoders(_Device):
    def read(self) -> EncoderReading:
        t, r = self.link.report()
        return EncoderReading(t, r.left_ticks, r.right_ticks)


class SerialSonars(_Device):
    def __init__(self, link: BoardLink, profile: RobotProfile):
        super().__init__(link, profile)
        self.mounts = tuple(profile.sonars)
        self.names = tuple(m.name for m in profile.sonars)

    def read(self) -> SonarReading:
        """Ranges through the profile's calibration; outside its valid range a reading is an outlier (NaN)."""
        t, r = self.link.report()
        model = self.profile.sonar

        def metres(mm: int) -> float:
            if mm == NO_RANGE_MM:
                return math.nan
            value = model.scale * mm / 1000 + model.offset
            return value if model.min_range <= value <= model.max_range else math.nan

        ranges = tuple(metres(mm) for mm in r.sonar_mm[: len(self.names)])
        return SonarReading(t, self.names, ranges + (math.nan,) * (len(self.names) - len(ranges)))


class SerialBumpers(_Device):
    def read(self) -> BumperReading:
        t, r = self.link.report()
        return BumperReading(t, bool(r.flags & BUMP_LEFT), bool(r.flags & BUMP_RIGHT), bool(r.flags & GRIPPER_SWITCH))


class SerialArm(_Device):
    def command(self, shoulder_us: float, elbow_us: float, gripper_us: float) -> None:
        pulses = ((Servo.SHOULDER, shoulder_us), (Servo.ELBOW, elbow_us), (Servo.GRIPPER, gripper_us))
        self.link.send(Msg.SERVOS, Servos(tuple((int(c), round(us)) for c, us in pulses)))

    def read(self) -> ArmState:
        t, r = self.link.report()
        s, e, g = (*r.servos_us, 0, 0, 0)[:3]
        return ArmState(t, float(s), float(e), float(g), bool(r.flags & GRIPPER_SWITCH))

    def stop(self) -> None:
        """Hold where the servos were last reported (the board's STOP holds them too)."""
        r = self.link.latest
        if r is not None and len(r.servos_us) >= 3:
            self.command(*r.servos_us[:3])


class SerialHopper(_Device):
    def set_flipper(self, position: Literal["A", "B"]) -> None:
        us = self.profile.hopper.flipper_us(position)
        self.link.send(Msg.SERVOS, Servos(((int(Servo.FLIPPER), round(us)),)))

    def set_door(self, open_: bool) -> None:
        us = self.profile.hopper.door_us(open_)
        self.link.send(Msg.SERVOS, Servos(((int(Servo.DOOR), round(us)),)))

    def read(self) -> HopperState:
        t, r = self.link.report()
        h = self.profile.hopper
        flipper_us, door_us = (*r.servos_us, 0, 0, 0, 0, 0)[3:5]
        # the board cannot count the blocks in the columns
        return HopperState(t, h.flipper_at(flipper_us), h.door_open_at(door_us), ())


@dataclass
class SerialHal(Hal):
    """A HAL over the board link: `health` says when the board is gone for good (the engine then
    stops the run), `stats` gives the link's figures, `stop_all` sends STOP, `close` closes the port."""

    link: BoardLink | None = None

    def health(self) -> str | None:
        return self.link.health() if self.link is not None else None

    def waiting(self) -> str | None:
        return self.link.waiting() if self.link is not None else None

    def stats(self) -> dict[str, Any]:
        link = self.link
        d = link.decoder.stats
        return {
            "board": link.board.name if link.board else None,
            "reports": link.reports,
            "frames": d.frames,
            "corrupt_frames": d.corrupt + d.overlong,
            "lost_frames": d.lost,
            "reconnections": link.reconnections,
            "board_events": list(link.events),
            "freshness": link.freshness.stats(),
        }

    def stop_all(self) -> list[str]:
        """STOP first, then each device's own stop, then STOP again: the last frame the board sees."""
        if self.link is None:
            return super().stop_all()
        self.link.send(Msg.STOP)
        try:
            return super().stop_all()
        finally:
            self.link.send(Msg.STOP)

    def disconnect(self) -> None:
        if self.link is not None:
            self.link.close()


def make_serial_hal(address: str, profile: RobotProfile, camera: Any = None) -> SerialHal:
    """Connect to the board at `address` and wrap its devices as the profile describes them."""
    if profile.drive is None:
        raise UserError.single("--hal", "bad-hal", f"robot profile {profile.name} has no drive figures")
    clock = WallClock()
    link = BoardLink(parse_address(address), clock, profile.freshness.max_age_s)
    devices: dict[str, Any] = {
        "drive": SerialDrive(link, profile),
        "encoders": SerialEncoders(link, profile),
        "sonars": SerialSonars(link, profile),
        "bumpers": SerialBumpers(link, profile),
    }
    if profile.arm is not None:
        devices["arm"] = SerialArm(link, profile)
    if profile.hopper is not None:
        devices["hopper"] = SerialHopper(link, profile)
    if camera is not None:
        camera.clock = clock  # frames are stamped by the HAL clock, as every reading is
        devices["camera"] = camera
    guard_reads(devices, clock, profile.freshness)
    return SerialHal(clock, devices, name="serial", link=link)
