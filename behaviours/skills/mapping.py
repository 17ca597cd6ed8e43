"""Basic mapping (the design document's): incremental line fitting over the wall distances along a
row of the depth image, and the robot's own map grown by the segments that are far from every
known obstacle. The filter and the planner use the grown map; the simulator's truth is never read.

Fitting: start a line at the first point; keep adding points while the next one lies within
`tolerance` of the line fitted (least squares) to the points so far; then start a new line there.
Each run of at least `min_points` points gives a segment over the span it was fitted on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...maps.grid import OccupancyGrid

WALL_THICKNESS_M = 0.03


def _fit(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A point on the least-squares line and its unit direction (total least squares)."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre)
    return centre, vt[0]


def _distance_to_line(point: np.ndarray, centre: np.ndarray, direction: np.ndarray) -> float:
    rel = point - centre
    return abs(rel[0] * direction[1] - rel[1] * direction[0])


def fit_segments(
    points: np.ndarray, tolerance: float = 0.04, min_points: int = 3, max_gap: float = 0.15
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Segments (end points) fitted to an ordered run of 2-D points, breaking where a point leaves
    the current line by more than `tolerance` (metres) or lies more than `max_gap` from the point
    before it (a jump in depth is another object, however well it happens to line up)."""
    segments = []
    start = 0
    n = len(points)
    gaps = np.hypot(*np.diff(points, axis=0).T) if n > 1 else np.zeros(0)
    while start < n:
        end = start + 1
        while end < n and end - start < 2 and gaps[end - 1] <= max_gap:
            end += 1
        while end - start >= 2 and end < n:
            if gaps[end - 1] > max_gap:
                break
            centre, direction = _fit(points[start:end])
            if _distance_to_line(points[end], centre, direction) > tolerance:
                break
            end += 1
        run = points[start:end]
        if len(run) >= min_points:
            centre, direction = _fit(run)
            t = (run - centre) @ direction
            a, b = centre + t.min() * direction, centre + t.max() * direction
            segments.append(((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
        start = end if len(run) >= min_points else start + 1
    return segments


def point_segment_distance(p, a, b) -> float:
    """Distance from point p to the segment a-b."""
    ax, ay, bx, by = a[0], a[1], b[0], b[1]
    dx, dy = bx - ax, by - ay
    t = 0.0 if dx == dy == 0 else max(0.0, min(1.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / (dx * dx + dy * dy)))
    return math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy)


def segment_polygon(a, b, thickness: float = WALL_THICKNESS_M) -> list[tuple[float, float]]:
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy) or 1.0
    nx, ny = -dy / length * thickness / 2, dx / length * thickness / 2
    return [(a[0] + nx, a[1] + ny), (b[0] + nx, b[1] + ny), (b[0] - nx, b[1] - ny), (a[0] - nx, a[1] - ny)]


@dataclass
class RobotMap:
    """The prior map plus the walls the robot has mapped itself."""

    prior: OccupancyGrid
    min_distance_m: float = 0.15  # a new segment must be this far from known walls everywhere along it
    min_length_m: float = 0.12
    segments: list[tuple[tuple[float, float], tuple[float, float]]] = field(default_factory=list)
    extra: list[list[tuple[float, float]]] = field(default_factory=list)
    grid: OccupancyGrid = field(init=False)
    walls: OccupancyGrid = field(init=False)

    def __post_init__(self) -> None:
        self.grid = self.walls = self.prior

    def is_new(self, a, b) -> bool:
        """Whether a stretch of the segment at least `min_length_m` long lies farther than
        `min_distance_m` from every known wall. Not the whole of it: a hidden wall across a
        corridor meets the mapped walls at its ends, and is new all the same."""
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length < self.min_length_m:
            return False
        n = max(3, int(length / 0.03))
        t = np.linspace(0, 1, n)
        far = self.grid.clearance(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) > self.min_distance_m
        longest = run = 0
        for f in far:
            run = run + 1 if f else 0
            longest = max(longest, run)
        return (longest - 1) * length / (n - 1) >= self.min_length_m

    def walls_grid(self) -> OccupancyGrid:
        """The prior map and the mapped walls, without the towers the robot put down: what the
        sensors see (the sonars are above a tower and the depth rows look above the horizon), and so
        what the filter must expect."""
        return self.walls

    def without_mapped_walls(self) -> OccupancyGrid:
        """The prior map and the towers the robot put down, without the walls it mapped."""
        return self.prior.with_polygons(self.extra) if self.extra else self.prior

    def forget_walls(self) -> int:
        """Drop every wall the robot mapped (the sensors map the real ones again); returns how many."""
        count = len(self.segments)
        self.segments.clear()
        self._rebuild()
        return count

    def add_obstacle(self, polygon: list[tuple[float, float]]) -> None:
        """Something the robot itself put in the world (a tower it built): plan round it from now on."""
        self.extra.append(polygon)
        self._rebuild()

    def _rebuild(self) -> None:
        walls = [segment_polygon(a, b) for a, b in self.segments]
        self.walls = self.prior.with_polygons(walls) if walls else self.prior
        self.grid = self.prior.with_polygons(walls + self.extra) if self.extra else self.walls

    def add_points(self, points: np.ndarray, tolerance: float = 0.04, keep_clear=None) -> list:
        """Fit segments to world points seen along a depth row; add the new ones. Returns them.
        keep_clear = (x, y, r): the robot stands there, so no wall passes within r of it."""
        added = [
            s
            for s in fit_segments(points, tolerance)
            if self.is_new(*s) and (keep_clear is None or point_segment_distance(keep_clear[:2], *s) > keep_clear[2])
        ]
        if added:
            self.segments.extend(added)
            self._rebuild()
        return added
