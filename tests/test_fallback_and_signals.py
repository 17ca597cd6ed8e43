"""Mission selection (primary to fallback), signal handling, and traces read back, even after kill -9."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shelterbot.engine.loader import load_mission
from shelterbot.engine.runner import Engine
from shelterbot.engine.trace import Trace, read_trace
from shelterbot.hal.base import Hal
from shelterbot.hal.clock import SimClock

GOOD = Path(__file__).parent / "missions" / "good"


def run(name, tmp_path):
    mission = load_mission(GOOD / name)
    engine = Engine(mission, Hal(SimClock()), Trace(tmp_path / "run.mcap"))
    return engine.run(), engine


def test_switch_condition_starts_the_fallback_and_carries_keys(tmp_path):
    result, engine = run("primary.yaml", tmp_path)
    assert result.outcome == "success"
    assert result.mission == "fallback"
    # failures at 1.0, 2.1 and 3.2 s: repeat restarts its child on the tick after a success
    assert result.switched_at_s == pytest.approx(3.2, abs=0.01)
    assert engine.board.get("started_with") == 2  # carried over from the primary
    assert engine.board.get("blocks_stored") == 6
    trace = read_trace(tmp_path / "run.mcap")
    switch = [e for e in trace.events() if e["event"] == "switch"]
    assert len(switch) == 1
    assert switch[0]["frm"] == "primary" and switch[0]["to"] == "fallback"
    assert switch[0]["carried"] == {"blocks_stored": 2}
    assert [t["mission"] for t in trace.trees()] == ["primary", "fallback"]
    # the primary's running leaf was halted at the switch: its last status is invalid
    primary_last = [s for tick, s in trace.statuses().items() if tick <= switch[0]["tick"]][-1]
    leaf = next(n["id"] for n in trace.trees()[0]["nodes"] if n["kind"] == "ToyRunFor")
    assert primary_last[leaf] == "invalid"


def test_a_failing_primary_falls_back(tmp_path):
    result, engine = run("fails_over.yaml", tmp_path)
    assert result.outcome == "success" and result.mission == "fallback"
    assert engine.board.get("started_with") == 2
    assert result.switched_at_s == pytest.approx(0.3, abs=0.11)


def test_mission_selection_with_the_mission_option_style_start(tmp_path):
    """Starting at the fallback file runs only it (no switch)."""
    result, _ = run("fallback.yaml", tmp_path)
    assert result.outcome == "success" and result.switched_at_s is None


def _start(tmp_path, *extra):
    trace = tmp_path / "sig.mcap"
    cmd = [
        sys.executable,
        "-m",
        "shelterbot.tools.cli",
        "run",
        str(GOOD / "long_wait.yaml"),
        "--hal",
        "clock",
        "--realtime",
        "--trace",
        str(trace),
        "-q",
        *extra,
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 20
    while not (trace.exists() and trace.stat().st_size > 0) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.5)
    return proc, trace


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_halts_the_tree_and_closes_the_trace(tmp_path, sig, code):
    proc, trace = _start(tmp_path)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == code, err
    data = read_trace(trace)
    assert data.complete
    stop = data.events()[-1]
    assert stop["event"] == "stop" and stop["reason"] == sig.name
    final = data.statuses()[max(data.statuses())]
    assert set(final) == {"invalid"}  # every running node got terminate()
    assert "stopped" in out


def _last_tick(trace) -> int:
    return max(read_trace(trace).statuses(), default=-1)


def test_kill_9_leaves_a_readable_trace(tmp_path):
    proc, trace = _start(tmp_path)
    deadline = time.monotonic() + 30
    while _last_tick(trace) < 30 and time.monotonic() < deadline:  # three seconds of the round flushed
        time.sleep(0.1)
    seen = _last_tick(trace)
    time.sleep(0.6)  # longer than a flush period: what ran meanwhile is on disk too
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=20)
    data = read_trace(trace)
    assert not data.complete
    assert data.trees() and data.trees()[0]["mission"] == "long wait"
    ticks = sorted(data.statuses())
    assert seen >= 30 and ticks[-1] > seen  # nothing flushed was lost, and the last flush came after
    assert data.blackboard_at(ticks[-1])["count"] >= 10


def test_trace_reads_back_what_the_engine_did(tmp_path):
    _result, engine = run("fallback.yaml", tmp_path)
    data = read_trace(tmp_path / "run.mcap")
    assert data.complete
    statuses = data.statuses()
    last_tick = max(statuses)
    assert statuses[last_tick] == [n.status.name.lower() for n in engine.built.nodes]
    assert data.blackboard_at(last_tick)["blocks_stored"] == 6
    assert data.schemas["/log"] == "foxglove.Log"
    board = data.topic("/shelterbot/blackboard")
    assert board[0][1]["types"]["blocks_stored"] == "int"
