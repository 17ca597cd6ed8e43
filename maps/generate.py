"""Random arenas like the challenge's, each checked for reachability rather than hoped to be.

About 4.6 x 3.0 m; 5-10 obstacles, some concave (L and T shapes); 10-17 blocks in the five colours;
fiducial markers on the outer walls; a start pose; a construction site with room for a tower; and
1-3 walls that exist in the world but are left out of the prior map. An arena is accepted only if
the robot's footprint can travel from the start to the site and to a pick-up spot beside every
block in the true world (hidden walls included).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .cspace import CSpace, deploy_stops, in_mask, reachable_cells
from .distance import exact_distance
from .grid import OccupancyGrid
from .model import COLOURS, ArenaMap, Block, Bounds, Fiducial, Pose, Site

ROBOT_CLEARANCE_M = 0.21  # half the 0.378 m footprint plus margin: the centre must stay this far from walls
PICKUP_REACH_M = 0.35  # the robot's centre must get this close to a block to pick it up
BLOCK_CLEARANCE_M = 0.04  # and the block must stand this far from any wall for the gripper's jaws
SITE_CLEARANCE_M = 0.45


def _rect(cx: float, cy: float, w: float, h: float) -> list[tuple[float, float]]:
    return [(cx - w / 2, cy - h / 2), (cx + w / 2, cy - h / 2), (cx + w / 2, cy + h / 2), (cx - w / 2, cy + h / 2)]


def _rotate(points, angle: float, cx: float, cy: float):
    c, s = math.cos(angle), math.sin(angle)
    return [(cx + c * (x - cx) - s * (y - cy), cy + s * (x - cx) + c * (y - cy)) for x, y in points]


def _l_shape(rng, cx, cy):
    a, b, t = rng.uniform(0.4, 0.9), rng.uniform(0.4, 0.8), rng.uniform(0.08, 0.15)
    pts = [(0, 0), (a, 0), (a, t), (t, t), (t, b), (0, b)]
    pts = [(cx + x - a / 2, cy + y - b / 2) for x, y in pts]
    return _rotate(pts, rng.integers(0, 4) * math.pi / 2, cx, cy)


def _t_shape(rng, cx, cy):
    a, b, t = rng.uniform(0.5, 0.9), rng.uniform(0.35, 0.7), rng.uniform(0.08, 0.14)
    pts = [(0, b - t), (a, b - t), (a, b), (0, b)]
    stem = [(a / 2 - t / 2, 0), (a / 2 + t / 2, 0), (a / 2 + t / 2, b - t), (a / 2 - t / 2, b - t)]
    outline = [stem[0], stem[1], stem[2], pts[1], pts[2], pts[3], pts[0], stem[3]]
    outline = [(cx + x - a / 2, cy + y - b / 2) for x, y in outline]
    return _rotate(outline, rng.integers(0, 4) * math.pi / 2, cx, cy)


def _box(rng, cx, cy):
    return _rect(cx, cy, rng.uniform(0.1, 0.7), rng.uniform(0.1, 0.5))


def _reachable_mask(grid: OccupancyGrid, start: tuple[float, float]) -> np.ndarray | None:
    """Cells the robot's centre can reach from `start` in `grid` (None if the start itself is blocked)."""
    free = (grid.distance > ROBOT_CLEARANCE_M).astype(np.uint8)
    i, j = grid.to_cell(start[0], start[1])
    if not free[i, j]:
        return None
    _, labels = cv2.connectedComponents(free, connectivity=8)
    return labels == labels[i, j]


def reach_report(arena: ArenaMap, footprint_side: float = 0.378, hopper_offset: float = 0.235) -> list[str]:
    """What the robot cannot reach in the true world: an empty list when everything is reachable.

    Reachable means by the planner's own motion model (the BFS fallback's: drive along a heading,
    turn on the spot where the square footprint, grown by the planner's margin, fits through the
    turn), so an accepted arena is one the robot's planner can solve, not one a disc could."""

    grid = OccupancyGrid.from_map(arena, include_hidden=True)
    space = CSpace(grid, footprint_side)
    start = (arena.start.x, arena.start.y, arena.start.theta)
    if not space.valid(*start):
        return ["the start pose is too close to a wall"]
    mask = reachable_cells(space, start, grid.resolution)
    problems = []
    for site in arena.sites:  # a stop with the hopper over the site (or within 0.2 m of it), free to drive out
        stops = deploy_stops(space, (site.x, site.y), hopper_offset, 0.35)
        if not any(in_mask(mask, space, x, y, grid.resolution) for x, y, _ in stops):
            problems.append(f"the construction site ({site.x:.2f}, {site.y:.2f}) cannot be reached")
    to_reach = exact_distance((~mask).astype(np.uint8)) * grid.resolution
    for n, b in enumerate(arena.blocks):
        i, j = grid.to_cell(b.x, b.y)
        if to_reach[i, j] > PICKUP_REACH_M or grid.distance[i, j] < BLOCK_CLEARANCE_M:
            problems.append(f"block {n} ({b.colour} at {b.x:.2f}, {b.y:.2f}) cannot be reached")
    return problems


def _free_point(rng, grid: OccupancyGrid, bounds: Bounds, clearance: float, avoid, spacing: float, tries=400):
    for _ in range(tries):
        x = rng.uniform(bounds.xmin + clearance, bounds.xmax - clearance)
        y = rng.uniform(bounds.ymin + clearance, bounds.ymax - clearance)
        if grid.clearance(x, y) > clearance and all(math.hypot(x - ax, y - ay) > spacing for ax, ay in avoid):
            return float(x), float(y)
    return None


def generate_arena(seed: int, width: float = 4.6, height: float = 3.0) -> ArenaMap:
    """A random arena, the same for the same seed."""
    rng = np.random.default_rng(seed)
    bounds = Bounds(xmin=0.0, ymin=0.0, xmax=width, ymax=height)
    for _attempt in range(500):
        arena = _try_arena(rng, bounds, seed)
        if arena is not None:
            return arena
    raise RuntimeError(f"no valid arena found for seed {seed}")


def _try_arena(rng, bounds: Bounds, seed: int) -> ArenaMap | None:
    obstacles = []
    count = int(rng.integers(5, 11))
    makers = [_l_shape, _t_shape] + [_box] * 3
    for k in range(count):
        for _ in range(50):
            maker = makers[k] if k < 2 else makers[int(rng.integers(0, len(makers)))]
            cx, cy = (
                rng.uniform(bounds.xmin + 0.2, bounds.xmax - 0.2),
                rng.uniform(bounds.ymin + 0.2, bounds.ymax - 0.2),
            )
            poly = [
                (float(np.clip(x, bounds.xmin, bounds.xmax)), float(np.clip(y, bounds.ymin, bounds.ymax)))
                for x, y in maker(rng, cx, cy)
            ]
            trial = OccupancyGrid.from_polygons(bounds, [*obstacles, poly])
            if _reachable_mask(trial, _centre_free(trial, bounds)) is not None and _open_enough(trial):
                obstacles.append(poly)
                break
    prior = OccupancyGrid.from_polygons(bounds, obstacles)
    start_xy = _free_point(rng, prior, bounds, 0.35, [], 0)
    if start_xy is None:
        return None
    hidden = []
    for _ in range(int(rng.integers(1, 4))):
        for _ in range(60):
            length, thick = rng.uniform(0.35, 0.8), 0.03
            horizontal = rng.random() < 0.5
            xy = _free_point(rng, prior, bounds, 0.05, [start_xy], 0.6)
            if xy is None:
                break
            w, h = (length, thick) if horizontal else (thick, length)
            poly = _rect(xy[0], xy[1], w, h)
            trial = OccupancyGrid.from_polygons(bounds, obstacles + hidden + [poly])
            if _reachable_mask(trial, start_xy) is not None and _open_enough(trial):
                hidden.append(poly)
                break
    truth = OccupancyGrid.from_polygons(bounds, obstacles + hidden)
    site = _free_point(rng, truth, bounds, SITE_CLEARANCE_M, [start_xy], 1.0)
    if site is None:
        return None
    blocks, spots = [], [start_xy, site]
    for _ in range(int(rng.integers(10, 18))):
        xy = _free_point(rng, truth, bounds, 0.10, spots, 0.25)
        if xy is None:
            return None
        spots.append(xy)
        blocks.append(
            Block(x=xy[0], y=xy[1], colour=COLOURS[int(rng.integers(0, 5))], size=2 if rng.random() < 0.1 else 1)
        )
    fiducials = outer_fiducials(rng, bounds)
    return reachable_arena(
        name=f"generated-{seed}",
        description=f"generated by `shelterbot map generate --seed {seed}`",
        bounds=bounds,
        start=Pose(x=start_xy[0], y=start_xy[1], theta=float(rng.uniform(-math.pi, math.pi))),
        sites=[Site(x=site[0], y=site[1])],
        obstacles=obstacles,
        hidden_walls=hidden,
        blocks=blocks,
        fiducials=fiducials,
    )


def reachable_arena(**fields) -> ArenaMap | None:
    """The arena of `fields`, rounded to millimetres (readable files, the same arena), or None when
    the reach check finds anything the robot cannot reach."""
    arena = ArenaMap.model_validate(_rounded(ArenaMap(**fields).model_dump()))
    return arena if not reach_report(arena) else None


def outer_fiducials(rng, bounds: Bounds) -> list[Fiducial]:
    """4-8 fiducials on the outer walls, round the four sides in turn, 0.2-0.8 of the way along."""
    fiducials = []
    for k in range(int(rng.integers(4, 9))):
        side = k % 4
        u = rng.uniform(0.2, 0.8)
        x = (
            bounds.xmin + u * bounds.width
            if side in (0, 2)
            else (bounds.xmin + 0.05 if side == 3 else bounds.xmax - 0.05)
        )
        y = (
            bounds.ymin + u * bounds.height
            if side in (1, 3)
            else (bounds.ymin + 0.05 if side == 0 else bounds.ymax - 0.05)
        )
        top, bottom = rng.choice(len(COLOURS), 2, replace=False)
        fiducials.append(Fiducial(x=float(x), y=float(y), top_colour=COLOURS[top], bottom_colour=COLOURS[bottom]))
    return fiducials


def _rounded(value):
    if isinstance(value, float):
        return round(value, 4)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_rounded(v) for v in value]
    return value


def _centre_free(grid: OccupancyGrid, bounds: Bounds) -> tuple[float, float]:
    i, j = np.unravel_index(np.argmax(grid.distance), grid.distance.shape)
    x, y = grid.cell_centre(i, j)
    return float(x), float(y)


def _open_enough(grid: OccupancyGrid) -> bool:
    """Most of the free floor must stay one connected region the robot can drive through."""
    free = (grid.distance > ROBOT_CLEARANCE_M).astype(np.uint8)
    n, _labels, stats, _ = cv2.connectedComponentsWithStats(free, connectivity=8)
    if n <= 1:
        return False
    areas = stats[1:, cv2.CC_STAT_AREA]
    return areas.max() >= 0.9 * areas.sum()
