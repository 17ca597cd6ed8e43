"""Replay of a recorded simulated run, and the camera backends (a video file through OpenCV, the
frames of a trace), on frames the simulator rendered."""

import math
from pathlib import Path

import cv2
import pytest
from typer.testing import CliRunner

from shelterbot.behaviours.skills.block_detection import detect_blocks
from shelterbot.engine.trace import read_trace
from shelterbot.hal.cameras import OpenCVCamera, TraceCamera, open_camera
from shelterbot.hal.clock import SimClock
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.model import ArenaMap, Block, Bounds, Pose
from shelterbot.tools.cli import app

ROOT = Path(__file__).parent.parent
PRIMARY = ROOT / "missions" / "primary.yaml"
RSS = load_profile("rss2015")
runner = CliRunner()


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    trace = tmp_path_factory.mktemp("replay") / "recorded.mcap"
    args = ["sim", str(PRIMARY), "--duration", "15", "--seed", "3", "--record-frames", "--trace", str(trace), "-q"]
    result = runner.invoke(app, args)
    assert result.exit_code in (0, 1), result.output
    return trace


def test_a_replay_of_a_recorded_simulated_run_reports_no_divergence(recording, tmp_path):
    out = tmp_path / "replayed.mcap"
    result = runner.invoke(app, ["replay", str(recording), str(PRIMARY), "--blackboard", "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "no divergence" in result.output and "replayed 150 ticks" in result.output
    replayed = read_trace(out)
    assert replayed.complete and replayed.metadata["hal"] == "replay"
    # open loop: the replay's decisions came from the recorded readings alone
    assert len(replayed.topic("/hal/encoders")) == len(read_trace(recording).topic("/hal/encoders"))


def test_a_replay_of_another_mission_reports_where_it_parts_from_the_recording(recording):
    result = runner.invoke(app, ["replay", str(recording), str(ROOT / "missions" / "fallback.yaml")])
    assert result.exit_code == 1
    assert "diverges at tick 0" in result.output


def test_replay_refuses_a_file_that_is_not_there_in_one_line(tmp_path):
    result = runner.invoke(app, ["replay", str(tmp_path / "nothing.mcap")])
    assert result.exit_code == 2 and "no such trace file" in result.output


def _frames_with_a_block(count: int = 12):
    a = math.radians(8)
    cam = 1.0 + RSS.camera.x
    block = Block(x=cam + 1.0 * math.cos(a), y=1.5 + 1.0 * math.sin(a), colour="red")
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=1.0, y=1.5), blocks=[block])
    camera = make_sim_hal(arena, RSS, 0).devices["camera"]
    return [camera.read() for _ in range(count)]


def test_a_video_file_plays_through_opencv_and_the_vision_finds_the_block(tmp_path):
    frames = _frames_with_a_block()
    video = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (RSS.camera.width, RSS.camera.height))
    assert writer.isOpened()
    for f in frames:
        writer.write(cv2.cvtColor(f.rgb, cv2.COLOR_RGB2BGR))
    writer.release()
    camera = open_camera(f"opencv:{video}", RSS)
    assert isinstance(camera, OpenCVCamera) and not camera.live
    camera.clock = SimClock()
    read = [camera.read() for _ in range(len(frames) + 1)]
    camera.close()
    assert all(r is not None for r in read[:-1]) and read[-1] is None  # every frame, then the end
    first = read[0]
    assert first.rgb.shape == (RSS.camera.height, RSS.camera.width, 3) and first.depth is None
    found = detect_blocks(first.rgb, None, first.spec, RSS.vision)  # RGB only: the analytic distance
    assert [d.colour for d in found] == ["red"]
    assert found[0].bearing == pytest.approx(math.radians(8), abs=0.04)


def test_the_frames_of_a_trace_are_played_by_the_hal_clock(recording):
    camera = TraceCamera(str(recording), RSS.camera)
    clock = SimClock()
    camera.clock = clock
    assert camera.read() is not None  # the frame of t = 0
    assert camera.read() is None  # no new frame until the clock passes the next one
    clock.sleep_until(1.05)
    later = camera.read()
    assert later is not None and later.rgb.shape == (RSS.camera.height, RSS.camera.width, 3)


def test_a_bad_camera_is_one_clear_error():
    for spec, words in [("webcam", "unknown camera"), ("opencv:/no/such/clip.mp4", "cannot open")]:
        with pytest.raises(Exception) as info:
            open_camera(spec, RSS)
        assert words in info.value.diagnostics[0].message
