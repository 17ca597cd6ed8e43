"""Motion planning skills: the robot's configuration space, RRT through OMPL with a BFS grid
fallback (the design document's Lab 6 planner), exploration goals and the construction site.

Plans are made in the robot's own map (the prior map plus walls it mapped), never the simulator's
truth. Both planners return waypoints (x, y, theta).
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ...common.lazy_jit import lazy_njit
from ...hal.profiles import RobotProfile
from ...maps.cspace import (  # noqa: F401  (re-exported: the planning skills' C-space)
    TOWER_GAP_M,
    CSpace,
    _bfs,
    deploy_stops,
    free_cells,
    heading_validity,
    in_mask,
    nearest_valid,
    reachable_cells,
)
from ...maps.escape import escape_pose
from ...maps.joined import may_join
from .settings import PlannerConfig

Pose = tuple[float, float, float]


NOT_REACHABLE = "the goal is not reachable on the grid"  # BFS's answer when no grid path joins start and goal


@dataclass(frozen=True)
class PlanResult:
    path: list[Pose] | None
    planner: str
    seconds: float
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.path is not None

    @property
    def length(self) -> float:
        if not self.path:
            return math.inf
        return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(self.path, self.path[1:], strict=False))


def _headings(points: list[tuple[float, float]], start_theta: float, goal_theta: float | None) -> list[Pose]:
    """Waypoints facing the direction of travel (the robot turns on the spot at each one)."""
    out = [(points[0][0], points[0][1], start_theta)]
    for a, b in itertools.pairwise(points):
        out.append((b[0], b[1], math.atan2(b[1] - a[1], b[0] - a[0])))
    if goal_theta is not None:
        out[-1] = (out[-1][0], out[-1][1], goal_theta)
    return out


def plan_rrt(
    cspace: CSpace,
    start: Pose,
    goal: Pose,
    config: PlannerConfig,
    seed: int = 0,
    hopeless: Callable[[], bool] | None = None,
) -> PlanResult:
    """RRT (or RRTConnect, RRT*) in SE(2) through OMPL's Python bindings; the returned path is
    checked densely here as well, since OMPL checks motions only at discrete steps. Still unsolved
    after `config.grid_check_after` iterations, the plan ends there if `hopeless()` says so."""
    import time

    t0 = time.perf_counter()
    try:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou
    except ImportError:
        return PlanResult(None, config.algorithm, 0.0, "OMPL is not installed")
    _seed_ompl(ou, seed)  # leaves the log at errors: its warnings (a path "may touch" an obstacle) are checked here
    space, setup, info = ompl_setup(ob, og, cspace, config.check_step_m)
    start_state, goal_state = space.allocState(), space.allocState()
    for state, pose in ((start_state, start), (goal_state, goal)):
        state.setX(pose[0])
        state.setY(pose[1])
        state.setYaw(ompl_yaw(pose[2]))
    setup.setStartAndGoalStates(start_state, goal_state, config.goal_tolerance_m)
    if not (info.satisfiesBounds(start_state) and info.isValid(start_state)):  # OMPL would print an error
        return PlanResult(None, config.algorithm, time.perf_counter() - t0, "the start pose collides at OMPL's check")
    if not may_join(cspace, start[:2], goal[:2], config.goal_tolerance_m, config.check_step_m):
        return PlanResult(None, config.algorithm, time.perf_counter() - t0, "no free cells join the start to the goal")
    info.setMotionValidator(_compiled_motion_validator(ob, info, space, cspace))
    planner = {"rrt": og.RRT, "rrtconnect": og.RRTConnect, "rrtstar": og.RRTstar}[config.algorithm](info)
    setup.setPlanner(planner)
    reason = "no path within the time budget"
    budget = [int(config.iterations)]
    check_at = int(config.iterations) - config.grid_check_after if hopeless and config.grid_check_after else None
    given_up = [False]

    def out_of_iterations() -> bool:
        # counted, not timed, so that a plan is the same on any machine; wall time only as a backstop
        budget[0] -= 1
        if budget[0] == check_at and hopeless():
            budget[0] = -1
            given_up[0] = True
            return True
        return budget[0] < 0 or time.perf_counter() - t0 > 5 * config.time_budget_s

    for _attempt in range(5):  # OMPL checks motions at steps; a path the dense check refuses is solved again
        if budget[0] < 0:
            break
        setup.clear()
        solved = setup.solve(ob.PlannerTerminationCondition(out_of_iterations))
        if not solved or not setup.haveExactSolutionPath():
            reason = "no path found before BFS ruled one out" if given_up[0] else "no path within the time budget"
            break
        if config.simplify:
            setup.simplifySolution()
        p = setup.getSolutionPath()
        points = [(p.getState(i).getX(), p.getState(i).getY()) for i in range(p.getStateCount())]
        if math.hypot(points[-1][0] - goal[0], points[-1][1] - goal[1]) > 1e-6:  # within tolerance: end on it
            points.append((goal[0], goal[1]))
        path = _headings(points, start[2], None)
        if cspace.path_valid(path):  # the turn-then-drive path the robot follows, checked densely
            return PlanResult(path, config.algorithm, time.perf_counter() - t0)
        path = _repair(cspace, path)
        if path is not None:
            return PlanResult(path, config.algorithm, time.perf_counter() - t0)
        reason = "the path failed the dense check"
    return PlanResult(None, config.algorithm, time.perf_counter() - t0, reason)


def robot_cspace(grid, profile: RobotProfile) -> CSpace:
    """The C-space of `grid` for a robot of `profile`: its square base and the hopper behind it."""
    hopper = profile.hopper
    tail = (hopper.rear_x, hopper.half_width) if hopper is not None else None
    return CSpace(grid, profile.footprint_side, tail=tail)


def ompl_yaw(theta: float) -> float:
    """The heading in OMPL's SO(2) bounds, [-pi, pi): pi itself is out of them."""
    yaw = math.remainder(theta, 2 * math.pi)
    return -math.pi if yaw >= math.pi else yaw


def ompl_setup(ob, og, cspace: CSpace, check_step_m: float):
    """OMPL's SE(2) space over the C-space's grid, a SimpleSetup with its validity callback, and the
    space information checking motions every `check_step_m` metres: (space, setup, info)."""
    g = cspace.grid
    space = ob.SE2StateSpace()
    bounds = ob.RealVectorBounds(2)
    rows, cols = g.shape
    bounds.setLow(0, g.x0)
    bounds.setHigh(0, g.x0 + cols * g.resolution)
    bounds.setLow(1, g.y0)
    bounds.setHigh(1, g.y0 + rows * g.resolution)
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(cspace.state_checker())
    info = setup.getSpaceInformation()
    info.setStateValidityCheckingResolution(check_step_m / max(space.getMaximumExtent(), 1e-9))
    return space, setup, info


def _compiled_motion_validator(ob, info, space, cspace: CSpace):
    """OMPL's discrete motion check (the same poses, the same answers) in one compiled call a motion
    instead of a Python validity callback at every step."""
    check = cspace.motion_checker()
    segments = space.validSegmentCount

    class CompiledMotionValidator(ob.MotionValidator):
        def checkMotion(self, a, b) -> bool:  # OMPL's name
            return check(a, b, segments(a, b))

    return CompiledMotionValidator(info)


def _seed_ompl(ou, seed: int) -> None:
    """OMPL's random numbers come from one process-wide seed generator. Seeding it again before
    every plan makes each plan a function of its own seed (which comes from the run's generator),
    so a run repeats bit for bit even after other runs in the same process. OMPL complains that
    sampling has started already; the complaint is silenced, the re-seeding does take effect."""
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)
    ou.setLogLevel(ou.LOG_ERROR)


def _repair(cspace: CSpace, path: list[Pose]) -> list[Pose] | None:
    """Split segments that fail the dense check at their midpoint, a few times over."""
    for _ in range(4):
        out = [path[0]]
        changed = False
        for a, b in itertools.pairwise(path):
            if cspace.motion_valid(a, b):
                out.append(b)
                continue
            mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
            if not cspace.valid(mid[0], mid[1], math.atan2(b[1] - a[1], b[0] - a[0])):
                return None
            out.extend([(mid[0], mid[1], math.atan2(mid[1] - a[1], mid[0] - a[0])), b])
            changed = True
        path = _headings([(x, y) for x, y, _ in out], path[0][2], None)
        if not changed or cspace.path_valid(path):
            return path if cspace.path_valid(path) else None
    return None


def _bfs_where_it_can_reach(cspace: CSpace, start: Pose, goal: Pose, config: PlannerConfig) -> PlanResult:
    """plan_bfs, answered at once where no chain of free cells joins start and goal: BFS moves between
    neighbouring cell centres, and from the start or to the goal up to 1.5 diagonals (2.2 cells)."""
    hop = 2.2 * config.bfs_resolution_m
    if not may_join(cspace, start[:2], goal[:2], max(config.goal_tolerance_m, hop), hop):
        return PlanResult(None, "bfs", 0.0, NOT_REACHABLE)
    return plan_bfs(cspace, start, goal, config)


def plan_bfs(cspace: CSpace, start: Pose, goal: Pose, config: PlannerConfig) -> PlanResult:
    """Breadth-first search over (cell, heading) states of a 2 cm grid: drive one cell on, or turn
    45 degrees on the spot where the footprint fits through the turn; then line-of-sight shortcuts
    checked with the footprint (kept only when the turns they need are possible too)."""
    import time

    t0 = time.perf_counter()
    r = config.bfs_resolution_m
    x0, y0 = cspace.grid.x0, cspace.grid.y0
    valid = heading_validity(cspace, r).copy()
    rows, cols = valid.shape[1:]

    def cell(p):
        return int(np.clip((p[1] - y0) / r, 0, rows - 1)), int(np.clip((p[0] - x0) / r, 0, cols - 1))

    (si, sj), (gi, gj) = cell(start), cell(goal)
    valid[:, si, sj] = True  # the start and goal poses were checked by the caller
    valid[:, gi, gj] = True
    start_dir = round((start[2] % (2 * math.pi)) / (math.pi / 4)) % 8
    parent = np.empty(rows * cols * 8, np.int64)
    end = _bfs(valid, si * cols + sj, start_dir, gi * cols + gj, parent)
    if end < 0:
        return PlanResult(None, "bfs", time.perf_counter() - t0, NOT_REACHABLE)
    cells = []
    state = end
    while state != -1:
        c = state // 8
        if not cells or cells[-1] != c:
            cells.append(c)
        state = parent[state]
    cells.reverse()
    points = [(x0 + (c % cols + 0.5) * r, y0 + (c // cols + 0.5) * r) for c in cells]
    points[0], points[-1] = (start[0], start[1]), (goal[0], goal[1])
    raw = _headings(points, start[2], None)
    path = _shortcut(cspace, points, start[2])
    if not cspace.path_valid(path):
        if not cspace.path_valid(raw):
            return PlanResult(None, "bfs", time.perf_counter() - t0, "the grid path fails the footprint check")
        path = raw  # the shortcuts cut a corner the turns cannot: keep the grid path
    return PlanResult(path, "bfs", time.perf_counter() - t0)


def _shortcut(cspace: CSpace, points: list[tuple[float, float]], start_theta: float) -> list[Pose]:
    """Greedy line-of-sight simplification: from each kept point, jump to the farthest visible one
    that the robot can turn to there. A jump that leaves no way on from where it lands (not even to
    the next grid point) gives way to a shorter one; the first jump may go inside the margin."""
    last = len(points) - 1
    kept, facings, tries = [0], [start_theta], [last]  # per kept point: arrival heading, next jump to try
    budget = 40 * len(points)  # checks before giving up on backtracking (the caller keeps the grid path)
    while kept[-1] != last:
        i, facing = kept[-1], facings[-1]
        j = tries[-1]
        while j > i:
            a, b = points[i], points[j]
            heading = math.atan2(b[1] - a[1], b[0] - a[0])
            budget -= 1
            if (j == i + 1 and i == 0) or (
                cspace.turn_valid(a[0], a[1], facing, heading)
                and cspace.motion_valid((a[0], a[1], heading), (b[0], b[1], heading))
            ):
                break
            j -= 1
        if j > i:
            tries[-1] = j - 1
            kept.append(j)
            facings.append(math.atan2(points[j][1] - points[i][1], points[j][0] - points[i][0]))
            tries.append(last)
        elif len(kept) > 1 and budget > 0:  # stuck here: land the jump that led here short of it
            kept.pop(), facings.pop(), tries.pop()
        else:
            return _headings([points[k] for k in kept] + points[kept[-1] + 1 :], start_theta, None)
    return _headings([points[k] for k in kept], start_theta, None)


def plan(cspace: CSpace, start: Pose, goal: Pose, config: PlannerConfig, seed: int = 0) -> PlanResult:
    """Plan with the configured algorithm; fall back to BFS when RRT fails, times out or OMPL is missing."""
    if not cspace.valid(*start):  # inside the planner's margin (after a bump, a grasp by a wall)
        free = escape_pose(cspace, start) or nearest_valid(cspace, start)
        if free is None:
            return PlanResult(None, config.algorithm, 0.0, "the start pose collides")
        result = plan(cspace, free, goal, config, seed)
        if result.ok:  # first the short way out to the free pose, then the plan
            result = PlanResult([tuple(start), *result.path], result.planner, result.seconds, result.reason)
        return result
    if not cspace.valid(goal[0], goal[1], goal[2]) and not any(
        cspace.valid(goal[0], goal[1], a) for a in np.linspace(-math.pi, math.pi, 16, endpoint=False)
    ):
        return PlanResult(None, config.algorithm, 0.0, "the goal collides at every heading")
    if config.algorithm == "bfs":
        return _bfs_where_it_can_reach(cspace, start, goal, config)
    if not config.fallback_bfs:
        return plan_rrt(cspace, start, goal, config, seed)
    grid = functools.cache(lambda: _bfs_where_it_can_reach(cspace, start, goal, config))
    result = plan_rrt(cspace, start, goal, config, seed, hopeless=lambda: grid().reason == NOT_REACHABLE)
    if result.ok:
        return result
    fallback = grid()
    why = f"{config.algorithm}: {result.reason}" + (f"; bfs: {fallback.reason}" if fallback.reason else "")
    return PlanResult(fallback.path, "bfs", result.seconds + fallback.seconds, why)


def exploration_goal(
    cspace: CSpace,
    previous: list[tuple[float, float]],
    here: tuple[float, float],
    rng: np.random.Generator,
    reachable: np.ndarray | None = None,
    samples: int = 300,
    keep_away: Sequence[tuple[float, float]] = (),
    keep_away_m: float = 0.0,
) -> Pose | None:
    """A free pose sufficiently far from every earlier goal: of random free samples, the one whose
    nearest earlier goal (or the robot, when there is none) is farthest away. Samples within
    `keep_away_m` of a point of `keep_away` (loose blocks) are not drawn.

    The design document writes "minimizing the sum of ||G - P||", which would pull goals together;
    the sentence before asks for a goal "sufficiently far from the set of previous goal points".
    This implements that spreading reading (see docs/planning.md). With `reachable` (a mask like
    reachable_cells'), only goals the planner can get to are drawn."""
    g = cspace.grid
    rows, cols = g.shape
    xs = rng.uniform(g.x0, g.x0 + cols * g.resolution, samples)
    ys = rng.uniform(g.y0, g.y0 + rows * g.resolution, samples)
    th = rng.uniform(-math.pi, math.pi, samples)
    poses = np.column_stack([xs, ys, th])
    # places the robot can turn round at: a goal is a place to go, not a pose to squeeze into
    poses = poses[g.clearance(poses[:, 0], poses[:, 1]) >= cspace.outer]
    if len(keep_away):  # nor round a loose block: turning there, a corner of the base would sweep it
        away = np.asarray(keep_away, dtype=float)
        gap = np.hypot(poses[:, 0:1] - away[:, 0], poses[:, 1:2] - away[:, 1])
        poses = poses[np.all(gap >= keep_away_m, axis=1)]
    if reachable is not None:  # and ones the planner can get to from here, if any
        inside = poses[[in_mask(reachable, cspace, p[0], p[1]) for p in poses]]
        poses = inside if len(inside) else poses  # wedged in a corner: RRT may still find a way out
    if not len(poses):
        return None
    anchors = np.array(previous or [here])
    nearest = np.min(np.hypot(poses[:, 0:1] - anchors[:, 0], poses[:, 1:2] - anchors[:, 1]), axis=1)
    best = poses[int(np.argmax(nearest))]
    return float(best[0]), float(best[1]), float(best[2])


def construction_site(cspace: CSpace, map_sites: list[tuple[float, float]]) -> tuple[float, float]:
    """The map's construction site, or else the free point with the most free space around it."""
    if map_sites:
        return map_sites[0]
    g = cspace.grid
    i, j = np.unravel_index(int(np.argmax(g.distance)), g.distance.shape)
    x, y = g.cell_centre(i, j)
    return float(x), float(y)


@lazy_njit(cache=True, nogil=True)
def _dijkstra(free, si, sj, gi, gj, resolution):  # pragma: no cover - compiled
    rows, cols = free.shape
    best = np.full(rows * cols, np.inf)
    best[si * cols + sj] = 0.0
    heap = [(0.0, si * cols + sj)]
    di = (-1, 1, 0, 0, -1, -1, 1, 1)
    dj = (0, 0, -1, 1, -1, 1, -1, 1)
    dc = (1.0, 1.0, 1.0, 1.0, math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0))
    target = gi * cols + gj
    while heap:
        d, cell = heapq.heappop(heap)
        if cell == target:
            return d * resolution
        if d > best[cell]:
            continue
        ci, cj = cell // cols, cell % cols
        for k in range(8):
            ni, nj = ci + di[k], cj + dj[k]
            if 0 <= ni < rows and 0 <= nj < cols and free[ni, nj]:
                nd = d + dc[k]
                if nd < best[ni * cols + nj]:
                    best[ni * cols + nj] = nd
                    heapq.heappush(heap, (nd, ni * cols + nj))
    return np.inf


def grid_optimal_length(cspace: CSpace, start: Pose, goal: Pose, resolution: float = 0.02) -> float:
    """The shortest 8-connected path over the same free grid BFS searches: the yardstick for path lengths."""
    free, x0, y0 = free_cells(cspace, resolution)
    rows, cols = free.shape

    def cell(p):
        return int(np.clip((p[1] - y0) / resolution, 0, rows - 1)), int(np.clip((p[0] - x0) / resolution, 0, cols - 1))

    (si, sj), (gi, gj) = cell(start), cell(goal)
    free[si, sj] = free[gi, gj] = True
    return float(_dijkstra(free, si, sj, gi, gj, resolution))


def stop_clear_of(
    stop: Pose, points: Sequence[tuple[float, float]], half_side: float, hopper_back: float, drive_out: float
) -> bool:
    """Whether no point (a loose block the robot remembers) lies under the base, under the hopper
    (`hopper_back` behind the centre) or in the strip it drives out along for the release."""
    x, y, h = stop
    c, s = math.cos(h), math.sin(h)
    side = half_side + STOP_MARGIN_M
    for px, py in points:
        u = c * (px - x) + s * (py - y)  # ahead of the centre
        v = -s * (px - x) + c * (py - y)  # to its left
        if abs(v) <= side and -(hopper_back + STOP_MARGIN_M + 0.05) <= u <= drive_out + side:
            return False
    return True


STOP_MARGIN_M = 0.04  # a 5 cm block's half and a little
