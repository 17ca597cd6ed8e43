"""Whether a sampling planner's path can join two places at all: a search of the grid cells where
some pose of the footprint is valid, in hops as long as the planner's motion-checking step. A
necessary condition: when it fails, no planner checking motions at that step can succeed."""

from __future__ import annotations

import numpy as np

from ..common.lazy_jit import lazy_njit
from .cspace import CSpace


def may_join(
    cspace: CSpace, start: tuple[float, float], goal: tuple[float, float], tolerance: float, step: float
) -> bool:
    """False only when no chain of valid poses at most `step` apart leads from `start` to within
    `tolerance` of `goal`: every valid pose lies in a cell at least `inner` from the walls (the
    C-space's own clearance screen), and two poses `step` apart lie at most step/res + 1 cells apart."""
    g = cspace.grid
    rows, cols = g.shape
    inv = 1.0 / g.resolution

    def cell(v: float, origin: float, size: int) -> int:
        return min(max(int((v - origin) * inv), 0), size - 1)

    reach = int(step * inv + 1e-9) + 1
    goal_rows = (cell(goal[1] - tolerance, g.y0, rows) - 1, cell(goal[1] + tolerance, g.y0, rows) + 1)
    goal_cols = (cell(goal[0] - tolerance, g.x0, cols) - 1, cell(goal[0] + tolerance, g.x0, cols) + 1)
    return bool(
        _joined(
            g.distance,
            float(cspace.inner),
            cell(start[1], g.y0, rows),
            cell(start[0], g.x0, cols),
            *goal_rows,
            *goal_cols,
            reach,
        )
    )


@lazy_njit(cache=True, nogil=True)
def _joined(dist, inner, si, sj, gi0, gi1, gj0, gj1, reach):  # pragma: no cover - compiled
    """Breadth-first over cells with dist >= inner, hopping up to `reach` cells either way, from
    (si, sj) until a cell of the goal's box rows gi0..gi1, columns gj0..gj1 is met."""
    rows, cols = dist.shape
    if not dist[si, sj] >= inner:
        return True  # the start fails the screen itself: nothing can be concluded here
    seen = np.zeros((rows, cols), np.bool_)
    queue = np.empty(rows * cols, np.int64)
    seen[si, sj] = True
    queue[0] = si * cols + sj
    head, tail = 0, 1
    while head < tail:
        c = queue[head]
        head += 1
        ci, cj = c // cols, c % cols
        if gi0 <= ci <= gi1 and gj0 <= cj <= gj1:
            return True
        for ni in range(max(ci - reach, 0), min(ci + reach + 1, rows)):
            for nj in range(max(cj - reach, 0), min(cj + reach + 1, cols)):
                if not seen[ni, nj] and dist[ni, nj] >= inner:
                    seen[ni, nj] = True
                    queue[tail] = ni * cols + nj
                    tail += 1
    return False
