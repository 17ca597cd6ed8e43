"""The ROS 2 backend over real DDS between two processes: `shelterbot ros2-sim` serves the simulated
robot, `shelterbot run --hal ros2` drives it. Traffic stays on this machine (localhost discovery, a
test-only domain id)."""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from shelterbot.engine.trace import read_trace

pytest.importorskip("rclpy", reason="the ROS 2 extra is not installed: pip install '.[ros2]'")

ROOT = Path(__file__).parent.parent
PRIMARY = ROOT / "missions" / "primary.yaml"
CLI = [sys.executable, "-m", "shelterbot.tools.cli"]


def ros_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOCALHOST_ONLY="1", ROS_DOMAIN_ID=str(domain))
    return env


def serve(domain: int, *args: str) -> subprocess.Popen:
    proc = subprocess.Popen(
        [*CLI, "ros2-sim", *args], env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    line = proc.stdout.readline()
    assert "ros2-sim: serving" in line, (line, proc.stderr.read() if proc.poll() is not None else "")
    return proc


def stop(proc: subprocess.Popen) -> str:
    """SIGINT the server; its standard error (its standard output stays readable on proc.stdout)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
    return proc.stderr.read()


def served_truth(proc: subprocess.Popen) -> tuple[float, tuple[float, float]]:
    """From a stopped server's closing line: the true distance the robot drove and where it stands."""
    line = [ln for ln in proc.stdout.read().splitlines() if ln.startswith("ros2-sim: stopped")][-1]
    found = re.search(r"drove ([\d.]+) m, stands at x ([-\d.]+) y ([-\d.]+)", line)
    assert found, line
    return float(found[1]), (float(found[2]), float(found[3]))


def statuses_of(trace: Path, kind: str) -> set[str]:
    data = read_trace(trace)
    ids = [n["id"] for n in data.trees()[0]["nodes"] if n["kind"] == kind]
    seen = set()
    for _, _, statuses, _ in data.status_records():
        seen |= {statuses[i] for i in ids}
    return seen


def test_the_primary_mission_drives_the_ros2_sim_robot_over_dds_and_knows_where_it_is(tmp_path):
    """75 s in real time: the robot, as the simulated world has it, drove on the mission's commands, and
    the mission's pose estimate from the readings it got over DDS ends near where the robot stands."""
    server = serve(71, "--seed", "1", "--duration", "150")
    trace = tmp_path / "ros2.mcap"
    try:
        done = subprocess.run(
            [*CLI, "run", str(PRIMARY), "--hal", "ros2", "--duration", "75", "--trace", str(trace), "--json", "-q"],
            env=ros_env(71),
            capture_output=True,
            text=True,
            timeout=180,
        )
    finally:
        served_err = stop(server)
    assert done.returncode in (0, 1), done.stderr[-3000:]
    assert "Traceback" not in done.stderr + served_err
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["outcome"] == "round_end" and summary["ticks"] >= 650
    assert summary["link"]["freshness"]["/odom"]["readings"] > 1000  # 20 a second for 75 s
    driven, stands_at = served_truth(server)
    assert driven > 1.5  # in six runs here: 3.6-10.6 m
    data = read_trace(trace)
    assert data.complete
    estimates = [m["values"]["pose"] for _, m in data.topic("/shelterbot/blackboard") if "pose" in m["values"]]
    # a robot whose readings or commands went astray over DDS ends metres off; in seven runs here the
    # estimate ended 1.5-7.4 cm from the truth in six, 28 cm in one (after collisions, still confident)
    assert math.dist(estimates[-1][:2], stands_at) < 0.5
    commands = [m for _, m in data.topic("/hal/drive/command") if m["command"] == "set_velocity"]
    assert any(abs(v) > 0.1 for m in commands for v in m["args"])


def test_a_robot_that_goes_quiet_is_a_fault_the_run_stops_and_says_which_topic(tmp_path):
    server = serve(72, "--seed", "1", "--duration", "60")
    trace = tmp_path / "quiet.mcap"
    run = subprocess.Popen(
        [*CLI, "run", str(PRIMARY), "--hal", "ros2", "--duration", "60", "--trace", str(trace), "--json", "-q"],
        env=ros_env(72),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        time.sleep(12)  # the run is ticking by now
        server.send_signal(signal.SIGSTOP)  # the robot hangs: no message on any topic
        _, err = run.communicate(timeout=60)
    finally:
        server.send_signal(signal.SIGCONT)
        stop(server)
        if run.poll() is None:
            run.kill()
    assert run.returncode == 4, err[-2000:]
    fault = [ln for ln in err.splitlines() if ln.startswith("fault: ")]
    assert len(fault) == 1 and "stale" in fault[0] and "/" in fault[0]
    data = read_trace(trace)
    assert data.complete and data.events()[-1]["outcome"] == "fault"
    stops = [m for _, m in data.topic("/hal/drive/command") if m["command"] == "stop"]
    assert stops  # the drive was told to stop on the way out


def test_no_robot_on_the_domain_is_one_clear_line_not_a_hang(tmp_path):
    started = time.monotonic()
    done = subprocess.run(
        [*CLI, "run", str(PRIMARY), "--hal", "ros2", "--duration", "5", "--no-trace", "-q"],
        env=ros_env(73),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 4 and "Traceback" not in done.stderr
    fault = [ln for ln in done.stderr.splitlines() if ln.startswith("fault: no message on ")]
    assert len(fault) == 1 and "/odom" in fault[0] and time.monotonic() - started < 40


def test_with_sim_time_the_run_follows_the_robots_clock():
    server = serve(74, "--seed", "1", "--duration", "60", "--sim-time")
    try:
        done = subprocess.run(
            [*CLI, "run", str(PRIMARY), "--hal", "ros2", "--duration", "8", "--no-trace", "--json", "-q"],
            env=ros_env(74),
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        stop(server)
    assert done.returncode in (0, 1), done.stderr[-2000:]
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    assert summary["link"]["sim_time"] is True
    assert summary["outcome"] == "round_end" and summary["ticks"] >= 75
