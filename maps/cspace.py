"""The robot's configuration space on an occupancy grid: which poses its square footprint (and the
hopper behind it) may take, the cells it can reach by the planner's motion model, and the stops
from which it can release a tower at a site. Used by the planners and by the arena generator."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..common.lazy_jit import LazyKernel, compiled_for, lazy_njit
from .grid import OccupancyGrid

Pose = tuple[float, float, float]


class CSpace:
    """Validity of a pose (x, y, theta) for the square footprint, on the robot's occupancy grid.

    The check is of the footprint itself, not a disc: points every cell along the square's edges
    (grown by `margin`) are looked up in the grid. The distance transform answers most queries at
    once: a centre farther from every wall than the circumscribed radius is free whatever the
    heading, one nearer than the inscribed radius is blocked.

    `tail` = (rear_x, half_width) adds what sticks out behind the base (the hopper) to the
    footprint, grown by the margin too: it sweeps the widest circle when the robot turns, and it
    is what touches a tower just released behind the robot."""

    def __init__(self, grid: OccupancyGrid, side: float, margin: float = 0.03, tail: tuple[float, float] | None = None):
        self.grid = grid
        self.side, self.margin, self.tail = side, margin, tail
        half = side / 2 + margin
        step = grid.resolution * 0.75
        n = max(2, math.ceil(2 * half / step))
        t = np.linspace(-half, half, n)
        edges = [
            np.column_stack([t, np.full(n, half)]),
            np.column_stack([t, np.full(n, -half)]),
            np.column_stack([np.full(n, half), t]),
            np.column_stack([np.full(n, -half), t]),
        ]
        if tail is not None and tail[0] + side / 2 < 0:
            rear, width = tail[0] - margin, tail[1] + margin
            m = max(2, math.ceil((-half - rear) / step) + 1)
            along = np.linspace(rear, -half, m)
            across = np.linspace(-width, width, max(2, math.ceil(2 * width / step)))
            edges += [
                np.column_stack([along, np.full(m, width)]),
                np.column_stack([along, np.full(m, -width)]),
                np.column_stack([np.full(across.size, rear), across]),
            ]
        square = np.concatenate(edges[:4])
        edge = np.concatenate(edges)
        self.inner = half  # inscribed radius of the grown square
        self.outer = float(np.hypot(edge[:, 0], edge[:, 1]).max())  # circumscribed, tail and all
        self.outline = edge  # footprint outline in the robot frame
        self._ox, self._oy = np.ascontiguousarray(edge[:, 0]), np.ascontiguousarray(edge[:, 1])
        self._rear = edge[edge[:, 0] < 0]  # what backing up can run into
        # The grid searches' footprint: the square alone, the same every quarter turn (a tail follows
        # the base on a straight move; the final path check has it).
        self._square_x, self._square_y = np.ascontiguousarray(square[:, 0]), np.ascontiguousarray(square[:, 1])
        self.square_outer = half * math.sqrt(2)
        self.memo: dict = {}  # answers that depend on this C-space alone, kept by the functions that give them

    def valid(self, x: float, y: float, theta: float) -> bool:
        """One pose (compiled: OMPL calls this thousands of times per plan)."""
        g = self.grid
        return _valid_pose(
            g.distance,
            g.occupied,
            g.x0,
            g.y0,
            1.0 / g.resolution,
            self._ox,
            self._oy,
            self.inner,
            self.outer,
            x,
            y,
            theta,
        )

    def all_valid(self, x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> bool:
        """Whether every pose (arrays of x, y, theta) is valid, stopping at the first that collides:
        the clearance screen, then the footprint's outline looked up cell by cell."""
        g = self.grid
        return _all_valid(
            x,
            y,
            np.cos(theta),
            np.sin(theta),
            g.distance,
            g.occupied,
            g.x0,
            g.y0,
            g.resolution,
            self._ox,
            self._oy,
            np.float32(self.inner),
            np.float32(self.outer),
        )

    def state_checker(self) -> Callable[[Any], bool]:
        """`valid` for SE(2) states (anything with getX, getY and getYaw, as OMPL's), for a planner's
        callback: the same answers, the heading read and the footprint checked only near walls."""
        g = self.grid
        rows, cols = g.shape
        last_row, last_col = rows - 1, cols - 1
        inv, x0, y0, inner, outer = 1.0 / g.resolution, g.x0, g.y0, self.inner, self.outer
        clearance = g.distance.ravel().tolist()
        footprint = _valid_pose.compile() if isinstance(_valid_pose, LazyKernel) else _valid_pose
        args = (g.distance, g.occupied, x0, y0, inv, self._ox, self._oy, inner, outer)

        def check(state: Any) -> bool:
            x, y = state.getX(), state.getY()
            j, i = int((x - x0) * inv), int((y - y0) * inv)
            j = 0 if j < 0 else last_col if j > last_col else j
            i = 0 if i < 0 else last_row if i > last_row else i
            c = clearance[i * cols + j]
            if c >= outer:
                return True
            if c < inner:
                return False
            return footprint(*args, x, y, state.getYaw())

        return check

    def motion_checker(self) -> Callable[[Any, Any, int], bool]:
        """For a planner's motion validator: whether every pose OMPL's discrete validator would check
        between two SE(2) states (`nd` its segment count) is `valid`; one compiled call a motion."""
        g = self.grid
        args = (g.distance, g.occupied, g.x0, g.y0, 1.0 / g.resolution, self._ox, self._oy, self.inner, self.outer)
        kernel = compiled_for(_se2_motion_valid, *args, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1)  # OMPL's floats, an int

        def check(a: Any, b: Any, nd: int) -> bool:
            return kernel(*args, a.getX(), a.getY(), a.getYaw(), b.getX(), b.getY(), b.getYaw(), nd)

        return check

    def rear_free(self, x: float, y: float, theta: float) -> bool:
        """Whether the back half of the footprint (the hopper with it) is clear: what backing up
        can run into, whatever the front touches (a robot that just bumped something)."""
        rear = self._rear
        c, s = math.cos(theta), math.sin(theta)
        i, j = self.grid.to_cell(x + c * rear[:, 0] - s * rear[:, 1], y + s * rear[:, 0] + c * rear[:, 1])
        return not bool(self.grid.occupied[i, j].any())

    def motion_valid(self, a: Pose, b: Pose, step: float = 0.02) -> bool:
        """Every pose along the straight motion from a to b, heading interpolated, every `step` metres."""
        n = max(2, math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) / step) + 1)
        t = steps_to(1.0, n)
        dth = math.atan2(math.sin(b[2] - a[2]), math.cos(b[2] - a[2]))
        return self.all_valid(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * dth)

    def turn_valid(self, x: float, y: float, start: float, end: float, step: float = 0.05) -> bool:
        """Turning on the spot from one heading to another (the shorter way), every `step` radians."""
        d = math.atan2(math.sin(end - start), math.cos(end - start))
        n = max(2, math.ceil(abs(d) / step) + 1)
        angles = start + steps_to(d, n)
        return self.all_valid(np.full(n, float(x)), np.full(n, float(y)), angles)

    def path_valid(self, path: list[Pose]) -> bool:
        """The path as the robot drives it: at each waypoint turn on the spot to face the next one,
        then drive straight to it. The first turn and segment may use the margin (not the wall): a
        robot that ended up inside the margin, after a bump or a pick-up by a wall, has to get out."""
        heading = path[0][2]
        for k, (a, b) in enumerate(itertools.pairwise(path)):
            course = math.atan2(b[1] - a[1], b[0] - a[0])
            space = self if k > 0 or self.margin == 0 else self.without_margin()
            if not (self.turn_valid(a[0], a[1], heading, course) or space.turn_valid(a[0], a[1], heading, course)):
                return False
            if not (
                self.motion_valid((a[0], a[1], course), (b[0], b[1], course))
                or space.motion_valid((a[0], a[1], course), (b[0], b[1], course))
            ):
                return False
            heading = course
        return True

    def without_margin(self) -> CSpace:
        """The same map for the bare footprint (kept once made)."""
        if "_bare" not in self.__dict__:
            self.__dict__["_bare"] = CSpace(self.grid, self.side, margin=0.0, tail=self.tail)
        return self.__dict__["_bare"]


_COUNTS: dict[int, np.ndarray] = {}


def steps_to(stop: float, n: int) -> np.ndarray:
    """np.linspace(0, stop, n), the same numbers as numpy's (k * (stop / (n - 1)), the last exactly
    stop), at a fraction of its cost: the checks along a motion ask for it thousands of times a plan."""
    counts = _COUNTS.get(n)
    if counts is None:
        counts = _COUNTS[n] = np.arange(n, dtype=np.float64)
    step = stop / (n - 1)
    out = counts * step if step != 0 else counts / (n - 1) * stop
    out += 0.0  # numpy adds the start: -0.0 becomes 0.0
    out[-1] = stop
    return out


@lazy_njit(cache=True, nogil=True)
def _valid_pose(dist, occ, x0, y0, inv, ox, oy, inner, outer, x, y, theta):  # pragma: no cover - compiled
    rows, cols = dist.shape
    j = min(max(int((x - x0) * inv), 0), cols - 1)
    i = min(max(int((y - y0) * inv), 0), rows - 1)
    clearance = dist[i, j]
    if clearance >= outer:
        return True
    if clearance < inner:
        return False
    c, s = math.cos(theta), math.sin(theta)
    for k in range(ox.size):
        px = x + c * ox[k] - s * oy[k]
        py = y + s * ox[k] + c * oy[k]
        jj = min(max(int((px - x0) * inv), 0), cols - 1)
        ii = min(max(int((py - y0) * inv), 0), rows - 1)
        if occ[ii, jj]:
            return False
    return True


@lazy_njit(cache=True, nogil=True)
def _se2_motion_valid(dist, occ, x0, y0, inv, ox, oy, inner, outer, ax, ay, ath, bx, by, bth, nd):  # pragma: no cover
    """The poses OMPL's discrete motion validator checks from a to b (b, then fractions k/nd of the
    way, k = 1 .. nd-1, interpolated as OMPL's SE(2) does), each by `_valid_pose`."""
    if not _valid_pose(dist, occ, x0, y0, inv, ox, oy, inner, outer, bx, by, bth):
        return False
    diff = bth - ath
    wrap = abs(diff) > math.pi
    if wrap:
        diff = 2.0 * math.pi - diff if diff > 0.0 else -2.0 * math.pi - diff
    for k in range(1, nd):
        t = k / nd
        if wrap:
            th = ath - diff * t
            if th > math.pi:
                th -= 2.0 * math.pi
            elif th < -math.pi:
                th += 2.0 * math.pi
        else:
            th = ath + diff * t
        x = ax + (bx - ax) * t
        y = ay + (by - ay) * t
        if not _valid_pose(dist, occ, x0, y0, inv, ox, oy, inner, outer, x, y, th):
            return False
    return True


@lazy_njit(cache=True, nogil=True)
def _all_valid(xs, ys, cs, ss, dist, occ, x0, y0, res, ox, oy, inner, outer):  # pragma: no cover - compiled
    """all_valid's poses one by one: cells by division by the resolution, inner and outer as float32
    (the numpy check this replaced did both; `_valid_pose` multiplies and compares in float64)."""
    rows, cols = dist.shape
    for k in range(xs.size):
        x, y = xs[k], ys[k]
        j = min(max(int((x - x0) / res), 0), cols - 1)
        i = min(max(int((y - y0) / res), 0), rows - 1)
        clearance = dist[i, j]
        if clearance >= outer:
            continue
        if clearance < inner:
            return False
        c, s = cs[k], ss[k]
        for m in range(ox.size):
            px = x + c * ox[m] - s * oy[m]
            py = y + s * ox[m] + c * oy[m]
            jj = min(max(int((px - x0) / res), 0), cols - 1)
            ii = min(max(int((py - y0) / res), 0), rows - 1)
            if occ[ii, jj]:
                return False
    return True


@lazy_njit(cache=True, nogil=True)
def _bfs(valid, start_cell, start_dir, goal_cell, parent):  # pragma: no cover - compiled
    """BFS over states (cell, heading): drive one cell on along the heading, or turn 45 degrees on the
    spot. valid[k, i, j]: the footprint fits at heading k * 11.25 degrees (mod 90) in cell (i, j)."""
    _, rows, cols = valid.shape
    n = rows * cols * 8
    queue = np.empty(n, np.int64)
    head, tail = 0, 0
    parent[:] = -2
    s0 = start_cell * 8 + start_dir
    parent[s0] = -1
    queue[tail] = s0
    tail += 1
    di = (0, 1, 1, 1, 0, -1, -1, -1)  # the 8 headings: E NE N NW W SW S SE
    dj = (1, 1, 0, -1, -1, -1, 0, 1)
    while head < tail:
        state = queue[head]
        head += 1
        cell, d = state // 8, state % 8
        if cell == goal_cell:
            return state
        ci, cj = cell // cols, cell % cols
        # drive on
        ni, nj = ci + di[d], cj + dj[d]
        if 0 <= ni < rows and 0 <= nj < cols and valid[(4 * d) % 8, ni, nj]:
            nxt = (ni * cols + nj) * 8 + d
            if parent[nxt] == -2:
                parent[nxt] = state
                queue[tail] = nxt
                tail += 1
        # turn 45 degrees either way, sweeping through the heading half-way
        for turn in (1, 7):
            nd = (d + turn) % 8
            step = 1 if turn == 1 else -1
            swept = True
            for m in range(1, 5):  # the headings passed through, every 11.25 degrees
                if not valid[(4 * d + step * m) % 8, ci, cj]:
                    swept = False
            if swept:
                nxt = cell * 8 + nd
                if parent[nxt] == -2:
                    parent[nxt] = state
                    queue[tail] = nxt
                    tail += 1
    return -1


@lazy_njit(cache=True, nogil=True)
def _validity_grid(dist, occ, x0, y0, inv, ox, oy, inner, outer, gx0, gy0, r, rows, cols, theta):  # pragma: no cover
    out = np.zeros((rows, cols), np.bool_)
    for i in range(rows):
        for j in range(cols):
            out[i, j] = _valid_pose(
                dist, occ, x0, y0, inv, ox, oy, inner, outer, gx0 + (j + 0.5) * r, gy0 + (i + 0.5) * r, theta
            )
    return out


def free_cells(cspace: CSpace, resolution: float, theta: float = 0.0) -> tuple[np.ndarray, float, float]:
    """Grid cells (at `resolution`) where the footprint's square fits at heading `theta` (it looks the
    same every quarter turn, so 0 covers straight moves and pi/4 diagonal ones)."""
    g = cspace.grid
    rows, cols = g.shape
    nx, ny = int(cols * g.resolution / resolution), int(rows * g.resolution / resolution)
    free = _validity_grid(
        g.distance,
        g.occupied,
        g.x0,
        g.y0,
        1.0 / g.resolution,
        cspace._square_x,
        cspace._square_y,
        cspace.inner,
        cspace.square_outer,
        g.x0,
        g.y0,
        resolution,
        ny,
        nx,
        theta,
    )
    return free, g.x0, g.y0


def heading_validity(cspace: CSpace, resolution: float) -> np.ndarray:
    """valid[k, i, j]: the footprint fits at heading k * 11.25 degrees (the square repeats every 90)
    in cell (i, j) of a `resolution` grid. Computed once per map and resolution, then kept."""
    cache = cspace.memo.setdefault("heading validity", {})
    if resolution not in cache:
        cache[resolution] = np.stack([free_cells(cspace, resolution, k * math.pi / 16)[0] for k in range(8)])
    return cache[resolution]


def ring_offsets(r: float) -> list[tuple[float, float]]:
    """Offsets (dx, dy) about 2 cm apart round a circle of radius `r` (the centre alone for 0): the
    order in which the searches for a nearby pose look."""
    if r == 0:
        return [(0.0, 0.0)]
    angles = np.linspace(0, 2 * math.pi, max(8, int(2 * math.pi * r / 0.02)), endpoint=False)
    return [(r * math.cos(a), r * math.sin(a)) for a in angles]


def nearest_valid(cspace: CSpace, pose: Pose, radius: float = 0.15) -> Pose | None:
    """The nearest valid pose within `radius` of `pose` (any heading, the pose's own first), or None."""
    headings = [
        math.remainder(pose[2] + k * math.pi / 8, 2 * math.pi)
        for k in (0, 1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6, 7, -7, 8)
    ]
    for r in np.arange(0.0, radius + 1e-9, 0.02):
        for dx, dy in ring_offsets(r):
            for h in headings:
                if cspace.valid(pose[0] + dx, pose[1] + dy, h):
                    return (pose[0] + dx, pose[1] + dy, h)
    return None


def reachable_cells(cspace: CSpace, start: Pose, resolution: float = 0.02) -> np.ndarray:
    """Cells of a `resolution` grid the robot can drive to from `start` (at some heading) with the
    BFS planner's moves: where exploration and collection can hope to get."""
    if not cspace.valid(*start):
        start = nearest_valid(cspace, start) or start
    valid = heading_validity(cspace, resolution).copy()
    rows, cols = valid.shape[1:]
    x0, y0 = cspace.grid.x0, cspace.grid.y0
    si = int(np.clip((start[1] - y0) / resolution, 0, rows - 1))
    sj = int(np.clip((start[0] - x0) / resolution, 0, cols - 1))
    valid[:, si, sj] = True
    start_dir = round((start[2] % (2 * math.pi)) / (math.pi / 4)) % 8
    parent = np.empty(rows * cols * 8, np.int64)
    _bfs(valid, si * cols + sj, start_dir, -1, parent)
    return (parent.reshape(rows, cols, 8) != -2).any(axis=2)


TOWER_GAP_M = 0.2  # centre to centre, a new tower from one standing: a hand's width between them


def deploy_stops(
    cspace: CSpace,
    site: tuple[float, float],
    hopper_back: float,
    drive_out: float,
    approach: float = 0.0,
    max_offset: float = 0.2,
    towers: Sequence[tuple[float, float]] = (),
) -> list[Pose]:
    """Poses to stop at for a release, best first: the hopper (`hopper_back` behind the centre) over
    the site, or failing that as near it as the walls allow (up to `max_offset`: the challenge counts
    a tower within 0.3 m), with the footprint free there and `drive_out` ahead for the release.
    Among equally near ones, headings closest to `approach` come first.

    Towers already standing (`towers`) are kept clear of: the new one stands `TOWER_GAP_M` off,
    and the stop is far enough that the robot turning on it (its hopper swings widest) cannot
    touch one."""
    swing = cspace.outer + TOWER_GAP_M / 2
    # whether a stop and its drive out are free does not depend on the approach: kept per C-space
    known = cspace.memo.setdefault(("free stops", site, hopper_back, drive_out), {})
    headings = sorted(
        (math.remainder(k * math.pi / 8, 2 * math.pi) for k in range(16)),
        key=lambda h: abs(math.remainder(h - approach, 2 * math.pi)),
    )
    stops: list[Pose] = []
    for offset in np.arange(0.0, max_offset + 1e-9, 0.05):
        rings = (
            [(0.0, 0.0)]
            if offset == 0
            else [(offset * math.cos(a), offset * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
        )
        for dx, dy in rings:
            hx, hy = site[0] + dx, site[1] + dy
            for h in headings:
                stop = (hx + hopper_back * math.cos(h), hy + hopper_back * math.sin(h), h)
                out = (stop[0] + drive_out * math.cos(h), stop[1] + drive_out * math.sin(h), h)
                if any(
                    math.hypot(hx - tx, hy - ty) < TOWER_GAP_M or math.hypot(stop[0] - tx, stop[1] - ty) < swing
                    for tx, ty in towers
                ):
                    continue
                free = known.get((hx, hy, h))
                if free is None:
                    free = known[(hx, hy, h)] = cspace.valid(*stop) and cspace.motion_valid(stop, out)
                if free:
                    stops.append(stop)
    return stops


def in_mask(mask: np.ndarray, cspace: CSpace, x: float, y: float, resolution: float = 0.02) -> bool:
    """Whether (x, y) falls in a cell set by `mask` (a grid like reachable_cells')."""
    i = int((y - cspace.grid.y0) / resolution)
    j = int((x - cspace.grid.x0) / resolution)
    return 0 <= i < mask.shape[0] and 0 <= j < mask.shape[1] and bool(mask[i, j])
