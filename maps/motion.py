"""The sampling planner's motion check, as the robot drives: straight from one pose to the next,
facing the way it goes. Its turns on the spot at the waypoints are checked on the whole path once a
plan is found (CSpace.path_valid), since a motion alone does not know the heading it arrives with."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from ..common.lazy_jit import LazyKernel, lazy_njit
from .cspace import CSpace, _valid_pose


def drive_checker(cspace: CSpace, step_m: float) -> Callable[[Any, Any], bool]:
    """For OMPL's motion validator: whether the footprint, facing from state a to state b, is valid at
    a, at b and every `step_m` or finer between (states: anything with getX and getY)."""
    g = cspace.grid
    kernel = _drive_valid.compile() if isinstance(_drive_valid, LazyKernel) else _drive_valid
    args = (g.distance, g.occupied, g.x0, g.y0, 1.0 / g.resolution, cspace._ox, cspace._oy, cspace.inner, cspace.outer)

    def check(a: Any, b: Any) -> bool:
        return kernel(*args, a.getX(), a.getY(), b.getX(), b.getY(), step_m)

    return check


@lazy_njit(cache=True, nogil=True)
def _drive_valid(dist, occ, x0, y0, inv, ox, oy, inner, outer, ax, ay, bx, by, step_m):  # pragma: no cover
    """Every pose of the straight drive from (ax, ay) to (bx, by) facing along it, `step_m` or finer apart."""
    dx, dy = bx - ax, by - ay
    course = math.atan2(dy, dx)
    n = max(2, math.ceil(math.hypot(dx, dy) / step_m) + 1)
    for k in range(n):
        t = k / (n - 1)
        if not _valid_pose(dist, occ, x0, y0, inv, ox, oy, inner, outer, ax + dx * t, ay + dy * t, course):
            return False
    return True
