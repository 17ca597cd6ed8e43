"""A stand-in for the robot's microcontroller board: it speaks the board protocol on a
pseudo-terminal, in real time, backed by the same simulated world and sensor models as `hal.sim`.

`shelterbot board-emulator --map FILE` prints the pty's path; `shelterbot run --hal serial:PATH`
then drives the simulated robot over real serial I/O. Like the real board it answers HELLO,
applies wheel PWM and servo pulses, sends a sensor report at a fixed rate, and stops the motors
when no frame came from the laptop for 250 ms (the watchdog). It logs every actuator change, one
line each, to its output: what the tests read to see that a laptop stopped the robot.

With `link`, a symlink at that path points at the current pty, as udev's `/dev/serial/by-id/`
links do; `unplug(seconds)` (SIGUSR1 on the command line) closes the pty and opens a new one
after that long, re-pointing the link, as pulling the cable and plugging it back would.
"""

from __future__ import annotations

import math
import os
import select
import threading
import time
import tty
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import cv2

from ..maps.model import ArenaMap
from ..sim.faults import Faults
from ..sim.sensors import read_bumpers, read_encoders
from .profiles import RobotProfile
from .protocol import (
    BUMP_LEFT,
    BUMP_RIGHT,
    GRIPPER_SWITCH,
    NO_RANGE_MM,
    PROTOCOL_VERSION,
    WATCHDOG_S,
    WATCHDOG_TRIPPED,
    Decoder,
    Encoder,
    Event,
    HelloAck,
    Msg,
    Sensors,
    Servo,
)
from .sim import make_sim_hal, warm_up_sim


class CameraStream:
    """The robot's camera as an MJPEG stream over HTTP (`/stream.mjpg`), as network cameras serve
    it: the camera is not on the board, so the emulator offers it the way a real one is reached.
    The emulator's loop renders frames (`publish`); each client gets the newest one at `fps`."""

    def __init__(self, port: int = 0, fps: float = 10.0):
        self.fps = fps
        self._jpeg: bytes | None = None
        self._cond = threading.Condition()
        stream = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                if self.path.split("?")[0] != "/stream.mjpg":
                    self.send_error(404, "the stream is at /stream.mjpg")
                    return
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.send_header("Cache-Control", "no-cache")
                self.end_headers()
                try:
                    while True:
                        jpeg = stream.wait_frame()
                        if jpeg is None:
                            return
                        head = f"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n\r\n"
                        self.wfile.write(head.encode() + jpeg + b"\r\n")
                        time.sleep(1 / stream.fps)
                except (BrokenPipeError, ConnectionResetError):
                    return

            def log_message(self, *args) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/stream.mjpg"
        self._closed = False
        self._thread = threading.Thread(target=self.server.serve_forever, name="camera-stream", daemon=True)
        self._thread.start()

    def publish(self, rgb) -> None:
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])
        if ok:
            with self._cond:
                self._jpeg = buf.tobytes()
                self._cond.notify_all()

    def wait_frame(self) -> bytes | None:
        with self._cond:
            while self._jpeg is None and not self._closed:
                self._cond.wait(0.5)
            return None if self._closed else self._jpeg

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self.server.shutdown()
        self.server.server_close()


class BoardEmulator:
    """The board, on a pty. `serve()` runs until `stop()` (or for `duration_s`)."""

    def __init__(
        self,
        arena: ArenaMap,
        profile: RobotProfile,
        seed: int = 0,
        faults: Faults | None = None,
        sensor_hz: int = 20,
        link: Path | None = None,
        log: Callable[[str], None] = print,
        camera_port: int | None = None,
    ):
        self.hal = make_sim_hal(arena, profile, seed, faults)
        self.world = self.hal.world
        self.profile = profile
        self.sensor_hz = sensor_hz
        self.link = link
        self._log = log
        self.encoder = Encoder()
        self.master: int | None = None
        self.slave: int | None = None
        self.path = ""
        self._running = True
        self._unplug_until: float | None = None
        self._unplug_request: float | None = None
        self._last_rx = -math.inf
        self._tripped = False
        self._pwm = (0, 0)
        hopper = profile.hopper
        self._servos = {
            Servo.SHOULDER: self.world.arm.pulses[0] if self.world.arm else 0,
            Servo.ELBOW: self.world.arm.pulses[1] if self.world.arm else 0,
            Servo.GRIPPER: self.world.arm.pulses[2] if self.world.arm else 0,
            Servo.FLIPPER: hopper.flipper_a_us if hopper else 0,
            Servo.DOOR: hopper.door_closed_us if hopper else 0,
            Servo.REAR_WALL: profile.channel.rear_wall_closed_us if profile.channel else 0,
        }
        warm_up_sim(self.hal)  # before the pty is offered: no compile holds a report later
        self._t0 = time.monotonic()
        self._open()
        self.camera: CameraStream | None = None
        if camera_port is not None and "camera" in self.hal.devices:
            self.camera = CameraStream(camera_port)
            self.log(f"camera {self.camera.url}")

    # ---- the pty ---------------------------------------------------------------------------

    def now(self) -> float:
        return time.monotonic() - self._t0

    def log(self, text: str) -> None:
        self._log(f"{self.now():8.3f} {text}")

    def _open(self) -> None:
        self.decoder = Decoder()  # a new cable: no half frame left over from the old one
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # bytes through untouched: no echo, no line discipline
        self.path = os.ttyname(self.slave)
        os.set_blocking(self.master, False)
        if self.link is not None:
            tmp = self.link.with_name(self.link.name + ".new")
            tmp.unlink(missing_ok=True)
            tmp.symlink_to(self.path)
            tmp.replace(self.link)
        self.log(f"pty {self.path}" + (f" (link {self.link})" if self.link else ""))

    def _close(self) -> None:
        for fd in (self.master, self.slave):
            if fd is not None:
                os.close(fd)
        self.master = self.slave = None

    def unplug(self, seconds: float) -> None:
        """Close the pty and open a new one after `seconds` (a pulled cable, plugged back). Safe from
        a signal handler: the loop does it between two steps."""
        self._unplug_request = seconds

    def _do_unplug(self, seconds: float) -> None:
        self.log(f"unplugged for {seconds:g} s")
        self._close()
        self._unplug_until = self.now() + seconds

    def stop(self) -> None:
        self._running = False

    # ---- the protocol ----------------------------------------------------------------------

    def _send(self, kind: Msg, message=None) -> None:
        if self.master is None:
            return
        try:
            os.write(self.master, self.encoder.encode(kind, message))
        except (BlockingIOError, OSError):
            pass  # nobody reading, or the buffer is full: a board drops its report too

    def _handle(self, kind: int, message) -> None:
        if kind == Msg.HELLO:
            caps = tuple(self.profile.capabilities)
            ack = HelloAck(PROTOCOL_VERSION, caps, self.sensor_hz, len(self.profile.sonars), self.profile.name)
            self._send(Msg.HELLO_ACK, ack)
            self.log(f"hello (laptop protocol {message.version})")
        elif kind == Msg.WHEEL_PWM:
            self._set_pwm(message.left, message.right)
        elif kind == Msg.SERVOS:
            for channel, pulse in message.pulses:
                if channel in self._servos and self._servos[channel] != pulse:
                    self._servos[Servo(channel)] = pulse
                    self.log(f"servo {Servo(channel).name.lower()} {pulse} us")
            self._apply_servos()
        elif kind == Msg.STOP:
            self._set_pwm(0, 0)
            if self.world.arm is not None:
                self.world.arm.command(*self.world.arm.pulses)
            self.log("stop: every actuator stopped")

    def _set_pwm(self, left: int, right: int) -> None:
        m = self.profile.drive.pwm_max
        left, right = max(-m, min(m, left)), max(-m, min(m, right))
        if (left, right) != self._pwm:
            self.log(f"pwm {left} {right}")
        self._pwm = (left, right)
        self.world.motors.pwm = [float(left), float(right)]

    def _apply_servos(self) -> None:
        w, s = self.world, self._servos
        if w.arm is not None:
            w.arm.command(s[Servo.SHOULDER], s[Servo.ELBOW], s[Servo.GRIPPER])
        hopper = self.profile.hopper
        if hopper is not None:
            w.hopper.flipper = hopper.flipper_at(s[Servo.FLIPPER])
            open_ = hopper.door_open_at(s[Servo.DOOR])
            if open_ != w.hopper.door_open:
                w.set_door(open_)
        channel = self.profile.channel
        if channel is not None:
            open_ = channel.rear_wall_open_at(s[Servo.REAR_WALL])
            if open_ != w.channel_open:
                w.set_rear_wall(open_)

    def _report(self) -> None:
        enc = read_encoders(self.world)
        sonar = self.hal.devices["sonars"].read()
        mm = tuple(NO_RANGE_MM if not math.isfinite(r) else min(int(r * 1000), NO_RANGE_MM - 1) for r in sonar.ranges)
        bump = read_bumpers(self.world)
        flags = (
            (BUMP_LEFT if bump.front_left else 0)
            | (BUMP_RIGHT if bump.front_right else 0)
            | (GRIPPER_SWITCH if bump.gripper else 0)
            | (WATCHDOG_TRIPPED if self._tripped else 0)
        )
        pulses = self.world.arm.pulses if self.world.arm is not None else (0, 0, 0)
        servos = (*(round(p) for p in pulses), *(round(self._servos[c]) for c in (Servo.FLIPPER, Servo.DOOR)))
        report = Sensors(int(self.now() * 1000), enc.left_ticks, enc.right_ticks, mm, flags, servos)
        self._send(Msg.SENSORS, report)

    # ---- the loop --------------------------------------------------------------------------

    def serve(self, duration_s: float | None = None, truth_every_s: float = 1.0) -> None:
        period = 1.0 / self.sensor_hz
        next_report = self.now()
        next_truth = self.now()
        next_frame = self.now()
        while self._running:
            now = self.now()
            if duration_s is not None and now >= duration_s:
                break
            if self._unplug_request is not None:
                self._do_unplug(self._unplug_request)
                self._unplug_request = None
            if self._unplug_until is not None and now >= self._unplug_until:
                self._unplug_until = None
                self._open()
            if self.master is not None:
                try:
                    wait = min(next_report - now, period)
                    if self._pwm != (0, 0) and not self._tripped:  # wake in time to trip the watchdog
                        wait = min(wait, self._last_rx + WATCHDOG_S - now)
                    ready, _, _ = select.select([self.master], [], [], max(0.0, wait))
                except InterruptedError:
                    ready = []
                if ready:
                    try:
                        data = os.read(self.master, 4096)
                    except (BlockingIOError, OSError):
                        data = b""
                    for kind, _seq, message in self.decoder.feed(data):
                        self._last_rx = self.now()
                        if self._tripped:
                            self._tripped = False
                            self.log("watchdog: frames again")
                        self._handle(kind, message)
            else:
                time.sleep(min(period, 0.05))
            now = self.now()
            self.world.step_until(now)  # the world keeps real time
            if not self._tripped and now - self._last_rx > WATCHDOG_S and self._pwm != (0, 0):
                self._tripped = True
                self._set_pwm(0, 0)
                self.log(f"watchdog: no frame for {WATCHDOG_S * 1000:.0f} ms, motors stopped")
                self._send(Msg.EVENT, Event("watchdog: motors stopped"))
            if now >= next_report:
                next_report += period * max(1, math.floor((now - next_report) / period) + 1)
                self._report()
            if self.camera is not None and now >= next_frame:
                next_frame = now + 1 / self.camera.fps
                frame = self.hal.devices["camera"].read()
                if frame is not None:
                    self.camera.publish(frame.rgb)
            if now >= next_truth:
                next_truth = now + truth_every_s
                x, y, th = self.world.pose
                self.log(f"truth {x:.3f} {y:.3f} {th:.3f}")
        self._set_pwm(0, 0)
        stats = self.decoder.stats
        self.log(f"closed: {stats.frames} frames, {stats.corrupt} corrupt, {stats.lost} lost")
        self._close()
        if self.camera is not None:
            self.camera.close()
        if self.link is not None:
            self.link.unlink(missing_ok=True)
