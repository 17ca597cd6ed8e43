"""Shared test set-up: the toy leaves are registered for every test; a camera video for boards without one."""

import signal
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import toy_leaves  # noqa: F401  (registers the toy leaves)

# A shell starts a background job (`pytest &`) with SIGINT ignored, and every program a test starts
# would inherit that and never stop on the SIGINT the test sends: Python's own handler instead
# (a handled signal is back to its default in a child).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

# Tests that pace a robot over a pty, DDS or a websocket against the wall clock run one at a time on
# one worker (pytest-xdist's loadgroup): two of them side by side on two cores missed their deadlines.
REAL_TIME = {"test_board.py", "test_fail_safe.py", "test_ros2.py", "test_live.py", "test_live_viewer.py"}


def pytest_collection_modifyitems(items) -> None:
    for item in items:
        if item.path.name in REAL_TIME:
            item.add_marker(pytest.mark.xdist_group("real-time"))


@pytest.fixture(scope="session")
def camera_video(tmp_path_factory) -> Path:
    """A 70 s, 10 frames a second video of a grey floor, for `--camera opencv:FILE` on a board that
    has no camera of its own (read a frame per tick, so every reading is fresh)."""
    path = tmp_path_factory.mktemp("camera") / "floor.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (160, 120))
    rng = np.random.default_rng(0)
    for _ in range(700):
        writer.write(np.clip(96 + rng.normal(0, 3, (120, 160, 3)), 0, 255).astype(np.uint8))
    writer.release()
    return path
