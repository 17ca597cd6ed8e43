"""`sim --live`: a WebSocket client (the Foxglove protocol) watches a round while it runs."""

import json
import signal
import socket
import subprocess
import sys

import jsonschema
import pytest

from helpers import spawn_until_printed
from shelterbot.tools.live_client import receive


def _start_live(*extra: str):
    return spawn_until_printed(["sim", "--no-trace", "-q", "--live", "0", *extra], r"ws://127\.0\.0\.1:\d+")


@pytest.fixture(scope="module")
def live_round():
    proc, url = _start_live("--duration", "600", "--seed", "3")
    topics = {"/shelterbot/status", "/shelterbot/tree", "/localization/pose", "/log"}
    try:
        # 30 poses come in 3 s of a round, and a status snapshot within a second of wall time; the bound
        # leaves a round slowed by other work on the machine time
        def enough(got) -> bool:
            poses = sum(m.topic == "/localization/pose" for m in got)
            return poses >= 30 and any(m.topic == "/shelterbot/status" for m in got)

        messages = receive(url, topics, until=enough, seconds=60)
    finally:
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)  # stderr joined stdout
    return messages, proc.returncode, out


def test_a_client_receives_the_status_and_the_pose_while_the_round_runs(live_round):
    messages, _code, _output = live_round
    status = [m for m in messages if m.topic == "/shelterbot/status"]
    poses = [m for m in messages if m.topic == "/localization/pose"]
    trees = [m for m in messages if m.topic == "/shelterbot/tree"]
    assert status and len(poses) >= 30 and trees  # the tree was sent to the late subscriber
    for m in status + trees:
        jsonschema.validate(m.message, json.loads(m.channel["schema"]))
    assert status[0].message["full"]  # a late subscriber starts from every node's status
    assert len(status[0].message["status"]) == len(trees[0].message["nodes"])
    for m in poses:  # decoded by the protobuf schema the server advertised
        assert m.channel["schemaName"] == "foxglove.PoseInFrame" and m.message["frame_id"] == "map"
    times = [m.log_time_s for m in poses]
    assert times == sorted(times) and times[-1] > times[0]  # the simulated clock advances


def test_a_signal_ends_a_live_round_as_it_ends_any_round(live_round):
    _messages, code, output = live_round
    assert code == 130 and "Traceback" not in output


def test_a_live_address_that_is_not_one_is_refused(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "shelterbot.tools.cli", "sim", "--no-trace", "--live", "host:port"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and "--live 'host:port'" in done.stderr and "Traceback" not in done.stderr


def test_a_port_in_use_is_one_clear_error():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        done = subprocess.run(
            [sys.executable, "-m", "shelterbot.tools.cli", "sim", "--no-trace", "--live", str(port)],
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert done.returncode == 2 and "cannot serve there" in done.stderr and "Traceback" not in done.stderr


def test_the_status_and_blackboard_snapshots_go_at_least_once_a_second_in_a_steady_run(monkeypatch):
    """A run whose statuses stop changing sends no status message of its own: a subscriber whose
    first snapshot was lost (the SDK may take a subscription after calling on_subscribe) must still
    get one (CI once got 30 poses and no status)."""
    from shelterbot.engine import live

    clock = [100.0]
    monkeypatch.setattr(live.time, "monotonic", lambda: clock[0])
    latest = live._Latest()
    status = {"tick": 0, "tree": 0, "full": True, "status": {"0": "running"}, "ticked": [0]}
    latest.remember("/shelterbot/status", "status channel", json.dumps(status).encode(), 0)
    latest.remember("/shelterbot/blackboard", "board channel", json.dumps({"tick": 0, "values": {}, "types": {}}), 0)

    def sent() -> list[str]:
        return [channel for channel, _payload, _stamp in latest.take_pending()]

    assert sent() == ["board channel", "status channel"]
    clock[0] += 0.5
    assert sent() == []
    clock[0] += 0.6
    snapshots = latest.take_pending()
    assert [channel for channel, _, _ in snapshots] == ["board channel", "status channel"]
    assert json.loads(snapshots[1][1])["full"] and json.loads(snapshots[1][1])["status"] == {"0": "running"}
