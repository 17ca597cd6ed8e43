"""The board protocol, the board emulator on a pseudo-terminal, and the serial backend, through
real serial I/O: the emulator runs as its own process, as `shelterbot board-emulator`, and the
mission as `shelterbot run --hal serial:PTY`, as a user runs them."""

import itertools
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import serial
from hypothesis import given, settings
from hypothesis import strategies as st

from shelterbot.engine.trace import read_trace
from shelterbot.hal import protocol as P
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.serial_backend import parse_address

ROOT = Path(__file__).parent.parent
PRIMARY = ROOT / "missions" / "primary.yaml"
CLI = [sys.executable, "-m", "shelterbot.tools.cli"]
i16 = st.integers(-32768, 32767)
u16 = st.integers(0, 65535)


# ---- the protocol ---------------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(
    board_ms=st.integers(0, 2**32 - 1),
    ticks=st.tuples(st.integers(-(2**31), 2**31 - 1), st.integers(-(2**31), 2**31 - 1)),
    sonar=st.lists(u16, max_size=8),
    flags=st.integers(0, 255),
    servos=st.lists(u16, max_size=6),
    seq=st.integers(0, 255),
)
def test_a_sensor_report_survives_the_round_trip(board_ms, ticks, sonar, flags, servos, seq):
    report = P.Sensors(board_ms, *ticks, tuple(sonar), flags, tuple(servos))
    frame = P.encode_frame(P.Msg.SENSORS, seq, report.body())
    assert frame.count(0) == 1 and frame.endswith(b"\x00")  # COBS: the delimiter is the only zero
    [(kind, got_seq, message)] = P.Decoder().feed(frame)
    assert (kind, got_seq, message) == (P.Msg.SENSORS, seq, report)


@given(left=i16, right=i16, pulses=st.lists(st.tuples(st.integers(0, 5), u16), max_size=6))
def test_commands_survive_the_round_trip(left, right, pulses):
    enc, dec = P.Encoder(), P.Decoder()
    stream = enc.encode(P.Msg.WHEEL_PWM, P.WheelPwm(left, right)) + enc.encode(P.Msg.SERVOS, P.Servos(tuple(pulses)))
    stream += enc.encode(P.Msg.HELLO, P.Hello()) + enc.encode(P.Msg.HEARTBEAT)
    got = dec.feed(stream)
    assert [m for _, _, m in got] == [P.WheelPwm(left, right), P.Servos(tuple(pulses)), P.Hello(), P.Empty()]
    assert [s for _, s, _ in got] == [0, 1, 2, 3] and dec.stats.lost == 0


def test_the_hello_ack_carries_version_capabilities_and_name():
    profile = load_profile("rss2015")
    ack = P.HelloAck(P.PROTOCOL_VERSION, tuple(profile.capabilities), 20, 4, "rss2015")
    [(_, _, got)] = P.Decoder().feed(P.encode_frame(P.Msg.HELLO_ACK, 0, ack.body()))
    assert got == ack and set(got.capabilities) == set(profile.capabilities)


@settings(max_examples=300, deadline=None)
@given(noise=st.binary(max_size=2000), chunk=st.integers(1, 64))
def test_the_decoder_never_raises_on_random_bytes_and_counts_what_it_drops(noise, chunk):
    dec = P.Decoder()
    good = P.Encoder().encode(P.Msg.WHEEL_PWM, P.WheelPwm(12, -34))
    stream = noise + b"\x00" + good + noise + b"\x00" + good
    got = []
    for i in range(0, len(stream), chunk):
        got += dec.feed(stream[i : i + chunk])
    # both good frames come through whatever noise surrounds them (noise may decode as frames too,
    # with a CRC-16 that is rare, but never as these two)
    assert [m for _, _, m in got].count(P.WheelPwm(12, -34)) >= 2
    assert dec.stats.frames == len(got)


def test_corrupt_frames_are_dropped_and_counted():
    enc, dec = P.Encoder(), P.Decoder()
    good = enc.encode(P.Msg.WHEEL_PWM, P.WheelPwm(1, 2))
    flipped = bytearray(enc.encode(P.Msg.WHEEL_PWM, P.WheelPwm(3, 4)))
    flipped[3] ^= 0x40
    lost = enc.encode(P.Msg.HEARTBEAT)  # never sent: a gap in the sequence
    assert lost
    got = dec.feed(good + bytes(flipped) + enc.encode(P.Msg.WHEEL_PWM, P.WheelPwm(5, 6)) + b"\x05\x01\x00")
    assert [m for _, _, m in got] == [P.WheelPwm(1, 2), P.WheelPwm(5, 6)]
    assert dec.stats.corrupt == 2 and dec.stats.lost == 2  # the flipped frame and the unsent one
    assert dec.feed(b"\x01" * 5000 + b"\x00" + good) == [(P.Msg.WHEEL_PWM, 0, P.WheelPwm(1, 2))]
    assert dec.stats.overlong == 1


def test_a_bad_serial_address_is_one_clear_error():
    assert parse_address("serial:/dev/ttyUSB0?baud=57600").baud == 57600
    for bad, words in [("serial:", "no port"), ("serial:/dev/x?bogus=1", "unknown serial option"),
                       ("serial:/dev/x?baud=fast", "not a number")]:  # fmt: skip
        with pytest.raises(Exception) as info:
            parse_address(bad)
        assert words in str(info.value.diagnostics[0].message)


# ---- the emulator and the serial backend ----------------------------------------------------


class Emulator:
    """`shelterbot board-emulator` as a child process; its log lines are read as they come."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen(
            [*CLI, "board-emulator", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1
        )
        os.set_blocking(self.proc.stdout.fileno(), False)
        self.lines: list[str] = []
        first = self.wait_for("pty ", timeout=60)
        self.path = first.split()[2]

    def poll_lines(self) -> None:
        while True:
            line = self.proc.stdout.readline()
            if not line:
                return
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, text: str, timeout: float = 10.0) -> str:
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            self.poll_lines()
            for line in self.lines[seen:]:
                if text in line:
                    return line
            seen = len(self.lines)
            if self.proc.poll() is not None:
                self.poll_lines()
                break
            time.sleep(0.02)
        said = self.proc.stderr.read() if self.proc.poll() is not None else ""  # a live pipe would block
        raise AssertionError(f"the emulator never said {text!r}; it said: {self.lines[-10:]} {said}")

    def truths(self) -> list[tuple[float, float, float, float]]:
        self.poll_lines()
        return [tuple(map(float, (ln.split()[0], *ln.split()[2:5]))) for ln in self.lines if " truth " in ln]

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.poll_lines()


@pytest.fixture
def emulator():
    made: list[Emulator] = []

    def start(*args: str) -> Emulator:
        made.append(Emulator(*args))
        return made[-1]

    yield start
    for e in made:
        e.close()


def _odometry(encoders: list, profile) -> tuple[float, float, float]:
    """Dead reckoning from the recorded encoder readings, from the start pose (0, 0, 0)."""
    d = profile.drive
    per_tick = 2 * math.pi * d.wheel_radius / d.ticks_per_rev
    x = y = th = 0.0
    for (_, a), (_, b) in itertools.pairwise(encoders):
        dl = (b["left_ticks"] - a["left_ticks"]) * per_tick
        dr = (b["right_ticks"] - a["right_ticks"]) * per_tick
        ds, dth = (dl + dr) / 2, (dr - dl) / d.wheel_base
        x += ds * math.cos(th + dth / 2)
        y += ds * math.sin(th + dth / 2)
        th += dth
    return x, y, th


def test_the_primary_mission_drives_the_emulated_board_over_a_pty_for_30_seconds(emulator, tmp_path):
    board = emulator("--seed", "1", "--camera-port", "0")
    camera_url = board.wait_for("camera http").split()[2]
    trace = tmp_path / "serial.mcap"
    done = subprocess.run(
        [
            *CLI,
            "run",
            str(PRIMARY),
            "--hal",
            f"serial:{board.path}",
            "--camera",
            f"opencv:{camera_url}",
            "--duration",
            "30",
            "--trace",
            str(trace),
            "--json",
            "-q",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode in (0, 1), done.stderr
    summary = __import__("json").loads(done.stdout.strip().splitlines()[-1])
    assert summary["outcome"] == "round_end" and summary["ticks"] >= 295
    assert summary["link"]["reports"] > 400 and summary["link"]["board"] == "rss2015"
    data = read_trace(trace)
    assert data.complete
    frames = [m for _, m in data.topic("/hal/camera") if not m["dropped"]]
    assert len(frames) > 150  # the camera came over HTTP (MJPEG, through OpenCV) at about 10 a second
    commands = [m for _, m in data.topic("/hal/drive/command") if m["command"] in ("set_pwm", "set_velocity")]
    assert len(commands) > 100 and any(any(abs(v) > 0 for v in m["args"]) for m in commands)
    # the board did what the mission asked: the emulator's true motion and the odometry from the
    # encoder ticks it sent back agree, and both show the robot went somewhere. The path, not the
    # displacement: in 30 s the robot drives 3-4 m, and it may end near where it started (0.16 m
    # from it in one CI run)
    board.wait_for("stop: every actuator stopped", timeout=10)
    truths = board.truths()
    (_, x0, y0, th0), (_, x1, y1, _) = truths[0], truths[-1]
    travelled = sum(math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in itertools.pairwise(truths))
    assert travelled > 1.0
    ox, oy, _ = _odometry(data.topic("/hal/encoders"), load_profile("rss2015"))
    c, s = math.cos(th0), math.sin(th0)
    odo_world = (x0 + c * ox - s * oy, y0 + s * ox + c * oy)
    assert math.hypot(odo_world[0] - x1, odo_world[1] - y1) < 0.05 * travelled + 0.1  # 5-7 cm over 3-4 m
    # and every actuator was stopped at the end
    assert board.lines.index(board.wait_for("stop: every actuator stopped")) > 0


def test_once_the_emulator_offers_its_pty_drawing_frames_and_casting_sonars_compile_nothing():
    """The emulator is one loop: a kernel compiled in it (the first block in view of its camera, on a
    fresh install) held its reports for over the laptop's 0.3 s bound, and the run faulted at 0.5 s.
    It compiles what its camera and sensors use before it offers the pty; then 90 s of a round (it
    sees, and picks up, a block) compile nothing more."""
    from kernel_census import compiled_in_a_round

    setup = (
        "from shelterbot.hal.board_emulator import BoardEmulator\n"
        "from shelterbot.hal.profiles import load_profile\n"
        "from shelterbot.maps.io import load_map\n"
        "board = BoardEmulator(load_map()[0], load_profile('rss2015'), seed=1, log=lambda line: None, camera_port=0)\n"
        "board.serve(duration_s=0)"
    )
    drawing = ("shelterbot.sim", "shelterbot.maps.segments", "shelterbot.maps.grid")
    assert compiled_in_a_round(setup, drawing, duration=90, blocks=1) == []


def test_the_board_watchdog_stops_the_motors_when_the_laptop_goes_quiet(emulator):
    board = emulator("--seed", "2")
    port = serial.Serial(board.path, 115200, timeout=0.05)
    try:
        enc, dec = P.Encoder(), P.Decoder()
        port.write(enc.encode(P.Msg.HELLO, P.Hello()))
        port.write(enc.encode(P.Msg.WHEEL_PWM, P.WheelPwm(120, 120)))
        driven = board.wait_for("pwm 120 120")
        line = board.wait_for("watchdog", timeout=10)
        # the board's own clock stamps its log: it stopped the motors soon after the last frame (the
        # test's wall clock is not asked: on a loaded machine the emulator's output arrives late)
        quiet_for = float(line.split()[0]) - float(driven.split()[0])
        assert "motors stopped" in line and 0.2 <= quiet_for < 1.0
        reports = []
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            reports += [m for k, _, m in dec.feed(port.read(4096)) if k == P.Msg.SENSORS]
        assert reports and all(r.flags & P.WATCHDOG_TRIPPED for r in reports[-5:])
        first, last = reports[-5], reports[-1]  # the wheels are still: under a millimetre in 200 ms
        assert abs(last.left_ticks - first.left_ticks) < 200 and abs(last.right_ticks - first.right_ticks) < 200
    finally:
        port.close()


def run_primary(port: str, camera_video: Path, *more: str) -> subprocess.Popen:
    """`shelterbot run` of the primary mission on the board at `port`, its camera the test video."""
    return subprocess.Popen(
        [*CLI, "run", str(PRIMARY), "--hal", f"serial:{port}", "--camera", f"opencv:{camera_video}", *more],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_an_unplug_mid_run_stops_the_mission_safely_with_the_trace_closed(emulator, tmp_path, camera_video):
    board = emulator("--seed", "1")
    trace = tmp_path / "unplugged.mcap"
    options = ("--duration", "60", "--trace", str(trace), "--json", "-q")
    run = run_primary(f"{board.path}?reconnect_s=1", camera_video, *options)
    board.wait_for("pwm", timeout=60)
    time.sleep(2)
    board.proc.kill()  # the pty's master side goes away at once: the cable is out
    out, err = run.communicate(timeout=30)
    assert run.returncode == 4, err  # a fault: the board is gone
    summary = __import__("json").loads(out.strip().splitlines()[-1])
    assert summary["outcome"] == "fault" and "unplugged" in summary["reason"]
    assert summary["time_s"] < 30
    data = read_trace(trace)
    assert data.complete
    assert data.events()[-1]["event"] == "stop" and "unplugged" in data.events()[-1]["reason"]


def test_the_backend_reconnects_after_a_short_unplug_and_the_mission_goes_on(emulator, tmp_path, camera_video):
    link = tmp_path / "robot-tty"
    board = emulator("--seed", "1", "--link", str(link))
    run = run_primary(f"{link}?reconnect_s=5", camera_video, "--duration", "12", "--no-trace", "--json", "-q")
    board.wait_for("pwm", timeout=60)
    time.sleep(1)
    board.proc.send_signal(signal.SIGUSR1)  # unplugged for a second, then plugged back
    board.wait_for("unplugged")
    out, err = run.communicate(timeout=60)
    summary = __import__("json").loads(out.strip().splitlines()[-1])
    assert summary["outcome"] == "round_end", (summary["reason"], err[-500:])
    assert summary["link"]["reconnections"] == 1
    board.poll_lines()
    assert len([ln for ln in board.lines if "hello" in ln]) == 2  # the laptop said hello again


def test_ctrl_c_stops_every_actuator_on_the_board_and_closes_the_trace(emulator, tmp_path, camera_video):
    board = emulator("--seed", "1")
    trace = tmp_path / "interrupted.mcap"
    run = run_primary(board.path, camera_video, "--duration", "60", "--trace", str(trace), "-q")
    board.wait_for("pwm", timeout=60)
    time.sleep(1.5)
    run.send_signal(signal.SIGINT)
    run.communicate(timeout=30)
    assert run.returncode == 130
    board.wait_for("stop: every actuator stopped", timeout=5)
    pwm = [ln for ln in board.lines if " pwm " in ln]
    assert pwm[-1].endswith("pwm 0 0")
    data = read_trace(trace)
    assert data.complete and data.events()[-1]["reason"] == "SIGINT"


def test_teleop_drives_the_emulated_board_from_keys_typed_in_a_terminal(emulator):
    import pty
    import re
    import select

    board = emulator("--seed", "1")
    board.wait_for("truth")
    _, x, y, theta = board.truths()[0]  # the operator says where the robot stands
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [*CLI, "teleop", "--hal", f"serial:{board.path}", "--start", f"{x},{y},{theta}"],
        stdin=slave,
        stdout=slave,
        stderr=slave,
        close_fds=True,
    )
    os.close(slave)
    out = b""

    def pump(seconds: float, until: bytes | None = None) -> None:
        nonlocal out
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until in out):
            if select.select([master], [], [], 0.05)[0]:
                try:
                    out += os.read(master, 4096)
                except OSError:
                    return

    try:
        pump(60, until=b"odom")
        assert b"odom" in out, out[-500:]
        os.write(master, b"w")
        pump(3)
        os.write(master, b" ")
        pump(0.5)
        stopped_at = len(out)
        pump(2.0)
        standing = out[stopped_at:].decode(errors="replace").count(" stop ")
        os.write(master, b"q")
        pump(5, until=b"teleop: stopped")
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    pattern = r"(\w+)\s+v=\S+\s+odom x=\s*(\S+) y=\s*(\S+) th=\s*\S+\s+pose x=\s*(\S+) y=\s*(\S+)"
    steps = [m.groups() for m in re.finditer(pattern, out.decode(errors="replace"))]
    forward = [s for s in steps if s[0] == "forward"]
    assert len(forward) >= 15  # ten lines a second
    x0, y0 = float(forward[0][1]), float(forward[0][2])
    x1, y1 = float(steps[-1][1]), float(steps[-1][2])
    assert math.hypot(x1 - x0, y1 - y0) > 0.2  # it drove on the keys, and the odometry saw it
    px, py = float(steps[-1][3]), float(steps[-1][4])
    assert math.hypot(px - x1, py - y1) < 0.3  # and the filter kept up
    assert math.hypot(float(steps[0][1]) - x, float(steps[0][2]) - y) < 0.05  # from where it was told it stood
    assert standing <= 4  # standing still for 2 s: a line or two, not twenty
    board.wait_for("stop: every actuator stopped")
    assert any(" pwm " in ln and not ln.endswith("pwm 0 0") for ln in board.lines)
