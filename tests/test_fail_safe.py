"""Every backend fails safe: a board whose reports stop decoding, go stale, get stuck or stop
altogether ends the run with a fault: STOP reaches the board, the exit code is the fault's, the trace
is closed and names what went wrong. The board is a hostile fake on a real pseudo-terminal."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from hostile_board import HostileBoard

from shelterbot.engine.trace import read_trace
from shelterbot.hal import protocol as P
from shelterbot.hal.base import Hal
from shelterbot.hal.clock import SimClock
from shelterbot.hal.freshness import FreshnessWatch, HalFault, guard_reads
from shelterbot.hal.interfaces import EncoderReading
from shelterbot.hal.profiles import FreshnessSpec, load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.io import load_map
from shelterbot.tools.rounds import FAULT_EXIT

ROOT = Path(__file__).parent.parent
PRIMARY = ROOT / "missions" / "primary.yaml"
CLI = [sys.executable, "-m", "shelterbot.tools.cli"]

# mode -> (seconds of good reports after HELLO, words the fault line must carry)
MATRIX = {
    "garbage": (0.0, "no sensor report"),
    "bad_crc": (0.0, "corrupt frames"),
    "truncated": (0.0, "corrupt frames"),
    "no_delimiter": (0.0, "waiting for a delimiter"),
    "bad_ack": (0.0, "no HELLO_ACK decoded"),
    "wrong_version": (0.0, "protocol version"),
    "stale": (4.0, "stale"),  # the board's report, or a device reading from it: whichever check sees it first
    "stuck": (4.0, "stuck sensor report"),
    "hang": (4.0, "stale"),
}


def _run_against(board: HostileBoard, trace: Path, camera: Path, duration: float = 30) -> subprocess.CompletedProcess:
    hal = f"serial:{board.path}?hello_s=1.5"
    return subprocess.run(
        [
            *CLI,
            "run",
            str(PRIMARY),
            "--hal",
            hal,
            "--camera",
            f"opencv:{camera}",
            "--duration",
            str(duration),
            "--trace",
            str(trace),
            "--json",
            "-q",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("mode", list(MATRIX))
def test_a_hostile_board_gets_stop_a_fault_exit_and_a_closed_trace(mode, tmp_path, camera_video):
    good_s, words = MATRIX[mode]
    board = HostileBoard(mode, good_s=good_s)
    trace = tmp_path / f"{mode}.mcap"
    try:
        done = _run_against(board, trace, camera_video)
    finally:
        board.close()
    assert done.returncode == FAULT_EXIT, (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr
    fault_lines = [ln for ln in done.stderr.splitlines() if ln.startswith("fault: ")]
    assert len(fault_lines) == 1 and words in fault_lines[0], done.stderr[-2000:]
    kinds = board.kinds()
    assert P.Msg.STOP in kinds, kinds[-10:]
    first_stop = kinds.index(P.Msg.STOP)
    later_drive = [m for _, k, m in board.received[first_stop:] if k == P.Msg.WHEEL_PWM and (m.left or m.right)]
    assert later_drive == []  # nothing drives the wheels once STOP went out
    data = read_trace(trace)
    assert data.complete
    events = data.events()
    assert events[-1]["event"] == "stop" and events[-1]["outcome"] == "fault"
    assert any(e["event"] == "fault" and words in e["reason"] for e in events)
    if good_s:  # the mission was running on good reports before the board went bad
        summary = json.loads(done.stdout.strip().splitlines()[-1])
        assert summary["outcome"] == "fault" and summary["ticks"] >= 10
        assert P.Msg.WHEEL_PWM in kinds[:first_stop]


def test_reports_that_stop_decoding_mid_run_stop_the_robot_within_half_a_second(tmp_path, camera_video):
    board = HostileBoard("bad_crc", good_s=4.0)
    trace = tmp_path / "mid.mcap"
    try:
        done = _run_against(board, trace, camera_video)
    finally:
        board.close()
    assert done.returncode == FAULT_EXIT, done.stderr[-2000:]
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert "corrupt frames" in summary["reason"] and summary["ticks"] >= 10
    stop_at = next(t for t, k, _ in board.received if k == P.Msg.STOP)
    assert board.hello_at is not None
    assert stop_at - (board.hello_at + 4.0) < 0.3 + 0.1 + 0.2  # the bound, a tick, and slack for a loaded machine


def test_the_freshness_watch_names_stale_stuck_and_missing_streams():
    watch = FreshnessWatch(0.3, "the board")
    watch.expect("report", 0.0)
    assert watch.check(0.2) is None
    assert "no report from the board" in watch.check(0.5)
    watch.seen("report", 0.5, stamp=1.0)
    assert watch.check(0.7) is None
    assert "stale report" in watch.check(0.9)
    for t in (0.9, 1.0, 1.1, 1.2, 1.3):  # arriving on time, the board's clock frozen at 1.0 s
        watch.seen("report", t, stamp=1.0)
    assert "stuck report" in watch.check(1.3)
    watch.seen("report", 1.35, stamp=1.4)
    assert watch.check(1.4) is None
    assert watch.stats()["report"]["readings"] == 7


def test_a_reading_older_than_the_bound_raises_a_fault_on_every_backend():
    clock = SimClock()

    class Frozen:
        def read(self) -> EncoderReading:
            return EncoderReading(0.0, 0, 0)

    devices = {"encoders": Frozen()}
    guard_reads(devices, clock, FreshnessSpec(max_age_s=0.3, camera_max_age_s=1.0))
    assert devices["encoders"].read().t == 0.0
    clock.sleep_until(0.5)
    with pytest.raises(HalFault, match="stale encoders"):
        devices["encoders"].read()
    # the simulated robot's readings are fresh when read, and the same guard sits on them
    sim = make_sim_hal(load_map(None)[0], load_profile("rss2015"), seed=1)
    sim.clock.sleep_until(2.0)
    assert math.isclose(sim.devices["sonars"].read().t, 2.0)


def test_stop_all_tells_every_device_even_when_one_raises():
    told = []

    class Broken:
        def stop(self) -> None:
            raise RuntimeError("no sensor report from the board")

    class Wheels:
        def stop(self) -> None:
            told.append("wheels")

    hal = Hal(SimClock(), {"arm": Broken(), "drive": Wheels()})
    problems = hal.stop_all()
    assert told == ["wheels"] and problems == ["arm.stop: RuntimeError: no sensor report from the board"]
