"""What a map says that cannot be right, as notes for its reader: a start pose in a wall or off the
world, a site inside an obstacle, obstacles outside the world, polygons that cross themselves.
The map is still used (the simulator starts the robot at the nearest free pose); a start outside
the world rectangle is refused by the loaders' callers (`start_outside`)."""

from __future__ import annotations

from shapely.geometry import Polygon, box

from .grid import OccupancyGrid
from .model import ArenaMap

ROBOT_HALF_M = 0.19  # half the rss2015 base's side: a start nearer a wall than this overlaps it


def start_outside(arena: ArenaMap) -> bool:
    b, s = arena.bounds, arena.start
    return not (b.xmin < s.x < b.xmax and b.ymin < s.y < b.ymax)


def map_problems(arena: ArenaMap, where: str) -> list[str]:
    """Notes on what cannot be right in `arena` (read from `where`); empty when nothing is wrong."""
    notes = []
    b = arena.bounds
    world = box(b.xmin, b.ymin, b.xmax, b.ymax)
    for kind, polygons in (("obstacle", arena.obstacles), ("hidden wall", arena.hidden_walls)):
        for n, points in enumerate(polygons):
            if len(points) < 3:
                continue
            shape = Polygon(points)
            if not shape.is_valid:
                notes.append(f"{where}: {kind} {n} crosses itself (its points are not in order round it)")
            if not shape.buffer(0).within(world.buffer(1e-6)):
                notes.append(f"{where}: {kind} {n} reaches outside the world rectangle: the part outside is ignored")
    grid = OccupancyGrid.from_map(arena, include_hidden=True)
    s = arena.start
    if not start_outside(arena):
        clearance = float(grid.clearance(s.x, s.y))
        if clearance < ROBOT_HALF_M:
            notes.append(
                f"{where}: the start ({s.x:g}, {s.y:g}) is {clearance:.2f} m from a wall or the world's edge, so "
                f"the robot's base ({2 * ROBOT_HALF_M:.2f} m square) overlaps it: the simulated robot starts at the "
                "nearest free pose"
            )
    for n, site in enumerate(arena.sites):
        if float(grid.clearance(site.x, site.y)) <= 0.0:
            notes.append(
                f"{where}: construction site {n} ({site.x:g}, {site.y:g}) lies inside an obstacle: a tower can only "
                "be released beside it"
            )
    return notes
