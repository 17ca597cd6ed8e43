"""Where things are for the leaves: the construction site, released towers, the C-space and what the robot can reach."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ...engine.registry import RunContext
from .access import block_memory, robot_map, robot_profile

if TYPE_CHECKING:
    from ..skills.planning import CSpace

TOWER_HALF_M = 0.09  # a released 3x2 tower's half-width, and a little (as the robot's map draws it)


TOWER_HALF_BARE_M = 0.056  # and as it stands: two 5 cm columns side by side


def site(ctx: RunContext) -> tuple[float, float]:
    """The construction site: the map's, or the roomiest free point of the robot's map."""
    from ..skills.planning import construction_site

    return construction_site(cspace(ctx), [(s.x, s.y) for s in ctx.prior_map.sites])


def tower_places(ctx: RunContext) -> list[tuple[float, float]]:
    """The site and the towers released elsewhere, (x, y) in m: a block near one is a tower's,
    never one to collect (a tower at the site may be one the robot did not release)."""
    return [site(ctx), *((tx, ty) for tx, ty, _ in ctx.world.released_towers)]


def near_a_tower(places: list[tuple[float, float]], x: float, y: float, radius: float) -> bool:
    """Whether (x, y) lies within `radius` of one of `places` (tower_places' answer, got once)."""
    return any(math.hypot(x - tx, y - ty) <= radius for tx, ty in places)


def tower_in_the_way(pose, ahead_m: float, half_width_m: float, towers: list[tuple[float, float, float]]) -> bool:
    """Whether driving straight on `ahead_m` from `pose` would bring the base (half-width
    `half_width_m`, its front `half_width_m` ahead of the centre) into a released tower."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    for tx, ty, _ in towers:
        dx, dy = tx - pose[0], ty - pose[1]
        along, across = dx * c + dy * s, -dx * s + dy * c
        if 0.0 < along < half_width_m + ahead_m + TOWER_HALF_BARE_M and abs(across) < half_width_m + TOWER_HALF_BARE_M:
            return True
    return False


def range_to_towers(
    x: float, y: float, heading: float, towers: list[tuple[float, float, float]], half: float, cone: float = 0.0
) -> float:
    """How far from (x, y) a ray along `heading`, or along either edge of a `cone` round it, meets
    the square (half-side `half`) of a released tower; inf when none is met."""
    nearest = math.inf
    for a in (heading - cone / 2, heading, heading + cone / 2) if cone else (heading,):
        dx, dy = math.cos(a), math.sin(a)
        for tx, ty, _ in towers:
            near, far = 0.0, math.inf
            for o, d, c in ((x, dx, tx), (y, dy, ty)):
                if abs(d) < 1e-12:
                    if abs(o - c) > half:
                        near, far = math.inf, 0.0
                    continue
                t1, t2 = (c - half - o) / d, (c + half - o) / d
                near, far = max(near, min(t1, t2)), min(far, max(t1, t2))
            if near <= far:
                nearest = min(nearest, near)
    return nearest


def footprint_cspace(ctx: RunContext, grid) -> CSpace:
    """The C-space of `grid` for this robot: its square base and the hopper behind it."""
    from ..skills.planning import robot_cspace

    return robot_cspace(grid, robot_profile(ctx))


def cspace(ctx: RunContext) -> CSpace:
    """The C-space of the robot's own map (rebuilt when mapping has grown it)."""
    rmap = robot_map(ctx)
    cached = ctx.world.cspace
    if cached is None or cached.grid is not rmap.grid:
        cached = ctx.world.cspace = footprint_cspace(ctx, rmap.grid)
    return cached


def cspace_with_blocks(
    ctx: RunContext, pose, goal=None, keep_clear: float = 0.22, goal_clear: float = 0.35
) -> CSpace | None:
    """The robot's map with the loose blocks it remembers drawn in as obstacles, or None when it
    remembers none. Left out: those within `keep_clear` of the robot (it may be touching them) and,
    when with them the goal pose itself collides, those within `goal_clear` of the goal (the base's
    corners and the hopper reach 0.27 m from its centre), so that blocks round the goal never make
    it unreachable."""

    def with_blocks(*keep_out: tuple[float, float, float]) -> CSpace | None:
        squares = block_memory(ctx).obstacles((pose[0], pose[1], keep_clear), *keep_out)
        return footprint_cspace(ctx, robot_map(ctx).grid.with_polygons(squares)) if squares else None

    space = with_blocks()
    if space is None or goal is None or space.valid(*goal):
        return space
    return with_blocks((goal[0], goal[1], goal_clear))


def reachable(ctx: RunContext, pose) -> object:
    """The cells the planner can drive to from `pose` in the robot's map (2 cm grid)."""
    from ..skills.planning import reachable_cells

    return reachable_cells(cspace(ctx), tuple(pose))
