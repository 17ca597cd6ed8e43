"""Arena families: shapes real arenas have and the classic generator never makes. `generate(family,
seed)` gives the same arena for the same family and seed, and every arena passes the reach check
(`generate.reach_report`): the start, the site and every block reachable by the planner's model.

- classic: the original generator (`generate.generate_arena`)
- s-corridor: two long walls from opposite sides, offset, making an S-shaped route
- rooms: rooms joined by doors
- pillars: open floor with a few pillars
- dead-ends: long corridors closed at one end
- corners: blocks in corners (0.15-0.2 m from two walls) and against walls (0.10-0.15 m from one)
- block-at-start: a classic arena with a block where the robot starts
- challenge-2015: the 2015 course's walls (`arenas/challenge_2015.yaml`, converted from the course's
  `challenge_2015.txt`), blocks, start and site drawn anew
Sizes run from 3 x 3 m to 6 x 5 m except where a family fixes them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .generate import SITE_CLEARANCE_M, _free_point, _rect, generate_arena, outer_fiducials, reachable_arena
from .grid import OccupancyGrid
from .model import COLOURS, ArenaMap, Block, Bounds, Pose, Site

WALL_M = 0.05
DOOR_M = 0.8  # wide enough for the 0.378 m square base to turn in
CHALLENGE_2015 = "challenge_2015.yaml"  # bundled: the course file, converted
Layout = tuple[Bounds, list[list[tuple[float, float]]]]  # the world and its walls


def _size(rng) -> Bounds:
    width = float(rng.uniform(3.0, 6.0))
    height = float(rng.uniform(3.0, min(5.0, width)))
    return Bounds(xmin=0.0, ymin=0.0, xmax=round(width, 2), ymax=round(height, 2))


def _s_corridor(rng) -> Layout:
    b = _size(rng)
    reach = float(rng.uniform(0.6, 0.72)) * b.height
    x1, x2 = (float(rng.uniform(0.28, 0.38)) * b.width, float(rng.uniform(0.62, 0.72)) * b.width)
    walls = [
        _rect(x1, reach / 2, WALL_M, reach),  # from the bottom
        _rect(x2, b.height - reach / 2, WALL_M, reach),  # from the top
    ]
    return b, walls


def _rooms(rng) -> Layout:
    b = _size(rng)
    columns = 2 if b.width < 4.5 else 3
    rows = 2 if b.height >= 3.5 else 1
    walls = []
    for c in range(1, columns):  # walls between columns, a door in each row's stretch
        x = b.width * c / columns
        for r in range(rows):
            y0, y1 = b.height * r / rows, b.height * (r + 1) / rows
            door = float(rng.uniform(y0 + 0.15, y1 - 0.15 - DOOR_M))
            walls += [
                _rect(x, (y0 + door) / 2, WALL_M, door - y0),
                _rect(x, (door + DOOR_M + y1) / 2, WALL_M, y1 - door - DOOR_M),
            ]
    for r in range(1, rows):  # the wall between rows, a door in each column's stretch
        y = b.height * r / rows
        for c in range(columns):
            x0, x1 = b.width * c / columns, b.width * (c + 1) / columns
            door = float(rng.uniform(x0 + 0.15, x1 - 0.15 - DOOR_M))
            walls += [
                _rect((x0 + door) / 2, y, door - x0, WALL_M),
                _rect((door + DOOR_M + x1) / 2, y, x1 - door - DOOR_M, WALL_M),
            ]
    return b, [w for w in walls if _long_enough(w)]


def _long_enough(poly) -> bool:
    xs, ys = [p[0] for p in poly], [p[1] for p in poly]
    return max(max(xs) - min(xs), max(ys) - min(ys)) > 0.06


def _pillars(rng) -> Layout:
    b = _size(rng)
    walls = []
    for _ in range(int(rng.integers(3, 7))):
        side = float(rng.uniform(0.1, 0.3))
        x = float(rng.uniform(0.6, b.width - 0.6))
        y = float(rng.uniform(0.6, b.height - 0.6))
        if all(math.hypot(x - np.mean([p[0] for p in w]), y - np.mean([p[1] for p in w])) > 0.9 for w in walls):
            walls.append(_rect(x, y, side, side))
    return b, walls


def _dead_ends(rng) -> Layout:
    b = _size(rng)
    walls = []
    corridor = float(rng.uniform(0.6, 0.8))
    count = max(1, int((b.height - 1.2) / (corridor + 0.4)))
    for k in range(count):  # horizontal walls from one side: each pair bounds a corridor open at one end
        y = 0.6 + k * (corridor + WALL_M) + corridor
        if y > b.height - 0.6:
            break
        length = float(rng.uniform(0.55, 0.75)) * b.width
        from_left = rng.random() < 0.5
        x = length / 2 if from_left else b.width - length / 2
        walls.append(_rect(x, y, length, WALL_M))
    return b, walls


def _challenge_2015(rng) -> Layout:
    from .io import bundled_arena_path, load_map

    course, _ = load_map(bundled_arena_path(CHALLENGE_2015))
    return course.bounds, [list(map(tuple, poly)) for poly in course.obstacles]


def _blocks_on_floor(rng, grid: OccupancyGrid, b: Bounds, spots: list, count: int) -> list[Block] | None:
    blocks = []
    for _ in range(count):
        xy = _free_point(rng, grid, b, 0.10, spots, 0.25)
        if xy is None:
            return None
        spots.append(xy)
        blocks.append(
            Block(x=xy[0], y=xy[1], colour=COLOURS[int(rng.integers(0, 5))], theta=float(rng.uniform(0, 1.5)))
        )
    return blocks


def _blocks_by_walls(rng, b: Bounds, grid: OccupancyGrid, spots: list, count: int) -> list[Block]:
    """Blocks in the world's corners (0.15-0.2 m from both walls) and along its walls (0.10-0.15 m)."""
    corners = [(b.xmin, b.ymin, 1, 1), (b.xmax, b.ymin, -1, 1), (b.xmin, b.ymax, 1, -1), (b.xmax, b.ymax, -1, -1)]
    blocks = []
    for cx, cy, sx, sy in corners[: int(rng.integers(2, 5))]:
        x, y = cx + sx * float(rng.uniform(0.15, 0.2)), cy + sy * float(rng.uniform(0.15, 0.2))
        if grid.clearance(x, y) > 0.12 and all(math.hypot(x - a, y - c) > 0.5 for a, c in spots):
            spots.append((x, y))
            blocks.append(Block(x=x, y=y, colour=COLOURS[len(blocks) % 5]))
    for _ in range(count - len(blocks)):
        for _try in range(100):
            gap = float(rng.uniform(0.10, 0.15))
            edge = int(rng.integers(0, 4))
            u = float(rng.uniform(0.5, (b.width if edge % 2 == 0 else b.height) - 0.5))
            x, y = [(u, gap), (b.xmax - gap, u), (u, b.ymax - gap), (gap, u)][edge]
            if grid.clearance(x, y) >= gap - 0.03 and all(math.hypot(x - a, y - c) > 0.3 for a, c in spots):
                spots.append((x, y))
                blocks.append(Block(x=x, y=y, colour=COLOURS[int(rng.integers(0, 5))]))
                break
    return blocks


def _arena(family: str, seed: int, layout: Callable, rng, by_walls: bool = False) -> ArenaMap | None:
    b, walls = layout(rng)
    grid = OccupancyGrid.from_polygons(b, walls)
    start = _free_point(rng, grid, b, 0.35, [], 0)
    if start is None:
        return None
    site = _free_point(rng, grid, b, SITE_CLEARANCE_M, [start], 1.2)
    if site is None:
        return None
    spots = [start, site]
    near_walls = _blocks_by_walls(rng, b, grid, spots, int(rng.integers(5, 8))) if by_walls else []
    rest = _blocks_on_floor(rng, grid, b, spots, int(rng.integers(10, 14)) - len(near_walls))
    if rest is None:
        return None
    return reachable_arena(
        name=f"{family}-{seed}",
        description=f"generated by `shelterbot map generate --family {family} --seed {seed}`",
        bounds=b,
        start=Pose(x=start[0], y=start[1], theta=float(rng.uniform(-math.pi, math.pi))),
        sites=[Site(x=site[0], y=site[1])],
        obstacles=walls,
        blocks=near_walls + rest,
        fiducials=outer_fiducials(rng, b),
    )


def _block_at_start(seed: int) -> ArenaMap:
    arena = generate_arena(seed)
    under = Block(x=arena.start.x, y=arena.start.y, colour=COLOURS[seed % 5])
    data = arena.model_dump()
    data.update(
        name=f"block-at-start-{seed}",
        description=f"generated by `shelterbot map generate --family block-at-start --seed {seed}`",
    )
    data["blocks"] = [under.model_dump(), *data["blocks"]]
    return ArenaMap.model_validate(data)


_LAYOUTS = {
    "s-corridor": (_s_corridor, False),
    "rooms": (_rooms, False),
    "pillars": (_pillars, False),
    "dead-ends": (_dead_ends, False),
    "corners": (_pillars, True),
    "challenge-2015": (_challenge_2015, False),
}
FAMILIES = ("classic", *_LAYOUTS, "block-at-start")


def generate(family: str, seed: int) -> ArenaMap:
    """The arena of `family` for `seed` (the same for the same pair), reach-checked."""
    if family == "classic":
        return generate_arena(seed)
    if family == "block-at-start":
        return _block_at_start(seed)
    if family not in _LAYOUTS:
        raise ValueError(f"no arena family '{family}'; the families: {', '.join(FAMILIES)}")
    layout, by_walls = _LAYOUTS[family]
    rng = np.random.default_rng([seed, FAMILIES.index(family)])
    for _attempt in range(300):
        arena = _arena(family, seed, layout, rng, by_walls)
        if arena is not None:
            return arena
    raise RuntimeError(f"no reachable {family} arena found for seed {seed}")
