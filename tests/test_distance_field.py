"""The grids' distance fields: exact, and the same on any number of OpenCV threads (the same seed must
give the same round on a one-core machine too)."""

import subprocess
import sys

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from shelterbot.maps.distance import exact_distance


def brute_force(grid: np.ndarray) -> np.ndarray:
    zeros = np.argwhere(grid == 0)
    rows, cols = np.indices(grid.shape)
    squared = ((rows[..., None] - zeros[:, 0]) ** 2 + (cols[..., None] - zeros[:, 1]) ** 2).min(axis=-1)
    return np.sqrt(squared.astype(np.float32))


@settings(max_examples=150, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 40), st.integers(1, 40)), elements=st.sampled_from([0, 1, 1, 1])))
def test_every_cell_gets_its_exact_distance_to_the_nearest_wall_cell(grid):
    if grid.all():
        grid[0, 0] = 0
    assert np.array_equal(exact_distance(grid), brute_force(grid))


def grid_digest(opencv_threads: int | None) -> str:
    """The bundled arena's distance field, built in a fresh process with OpenCV on so many threads."""
    code = f"""
import cv2, hashlib
if {opencv_threads!r} is not None:
    cv2.setNumThreads({opencv_threads!r})
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
arena, _ = load_map(None)
print(hashlib.md5(OccupancyGrid.from_map(arena, include_hidden=False).distance.tobytes()).hexdigest())
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip()


def test_the_distance_field_is_the_same_on_one_opencv_thread_as_on_several_regression():
    """OpenCV's precise distance transform on one thread (a one-core machine) gave other values, and
    now and then other values from call to call: rounds of one seed differed."""
    assert grid_digest(1) == grid_digest(None) == grid_digest(2)
