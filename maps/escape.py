"""The way out for a robot whose pose collides (inside the planner's margin after a bump, a grasp
by a wall, a pass by its own tower): a free pose near it that it can turn to face and drive to
without pressing its footprint any further into what it touches."""

from __future__ import annotations

import math

import numpy as np

from ..common.lazy_jit import lazy_njit
from .cspace import CSpace, Pose, ring_offsets

TURN_STEP_RAD = 0.05
DRIVE_STEP_M = 0.02


def pressed(cspace: CSpace, poses: np.ndarray) -> int:
    """The most outline points of the bare footprint (hopper and all) that lie in occupied cells,
    over the poses (rows of x, y, theta): how far into obstacles the robot is pressed there."""
    bare = cspace.without_margin()
    g = bare.grid
    poses = np.ascontiguousarray(poses, np.float64)
    return int(_max_pressed(g.occupied, g.x0, g.y0, g.resolution, bare._ox, bare._oy, poses))


def escape_poses(start: Pose, x: float, y: float) -> np.ndarray:
    """The poses the robot passes through from `start` to (x, y) as a path follower drives it:
    turn on the spot the shorter way to face (x, y), then straight on to it."""
    course = math.atan2(y - start[1], x - start[0])
    turn = math.remainder(course - start[2], 2 * math.pi)
    n = max(2, math.ceil(abs(turn) / TURN_STEP_RAD) + 1)
    headings = start[2] + np.linspace(0.0, turn, n)
    m = max(2, math.ceil(math.hypot(x - start[0], y - start[1]) / DRIVE_STEP_M) + 1)
    t = np.linspace(0.0, 1.0, m)
    turning = np.column_stack([np.full(n, start[0]), np.full(n, start[1]), headings])
    driving = np.column_stack([start[0] + t * (x - start[0]), start[1] + t * (y - start[1]), np.full(m, course)])
    return np.concatenate([turning, driving])


def escape_pose(cspace: CSpace, start: Pose, radius: float = 0.3) -> Pose | None:
    """The nearest pose within `radius` of `start`, valid at the heading the robot arrives with,
    whose way there (`escape_poses`) never presses the bare footprint into more occupied cells
    than at `start`. None when there is no such pose."""
    limit = pressed(cspace, np.array([start], np.float64))
    for r in np.arange(0.02, radius + 1e-9, 0.02):
        for dx, dy in ring_offsets(r):
            x, y = start[0] + dx, start[1] + dy
            course = math.atan2(y - start[1], x - start[0])
            if cspace.valid(x, y, course) and pressed(cspace, escape_poses(start, x, y)) <= limit:
                return (float(x), float(y), float(course))
    return None


@lazy_njit(cache=True, nogil=True)
def _max_pressed(occ, x0, y0, res, ox, oy, poses):  # pragma: no cover - compiled
    rows, cols = occ.shape
    most = 0
    for k in range(poses.shape[0]):
        x, y, th = poses[k, 0], poses[k, 1], poses[k, 2]
        c, s = math.cos(th), math.sin(th)
        count = 0
        for m in range(ox.size):
            px = x + c * ox[m] - s * oy[m]
            py = y + s * ox[m] + c * oy[m]
            jj = min(max(int((px - x0) / res), 0), cols - 1)
            ii = min(max(int((py - y0) / res), 0), rows - 1)
            if occ[ii, jj]:
                count += 1
        most = max(most, count)
    return most
