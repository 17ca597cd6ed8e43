"""Before a run against the wall clock: plan once on the prior map, so that the planners' compiled
kernels are compiled (or loaded from numba's cache) before the first tick, not during one."""

from __future__ import annotations

from ..behaviours.skills.planning import PlannerConfig, nearest_valid, plan, robot_cspace
from ..hal.profiles import RobotProfile
from ..maps.grid import OccupancyGrid
from ..maps.model import ArenaMap


def warm_up_planners(prior: ArenaMap, profile: RobotProfile) -> None:
    """Plan from the map's start to its site (or to the start) with RRT and then BFS, on this robot's
    C-space of the map; the plans themselves are thrown away."""
    space = robot_cspace(OccupancyGrid.from_map(prior, include_hidden=False), profile)
    start = nearest_valid(space, (prior.start.x, prior.start.y, prior.start.theta), radius=0.3)
    if start is None:
        return
    site = (prior.sites[0].x, prior.sites[0].y, 0.0) if prior.sites else start
    goal = nearest_valid(space, site, radius=0.3) or start
    for algorithm in ("rrt", "bfs"):
        plan(space, start, goal, PlannerConfig(algorithm=algorithm, iterations=200, fallback_bfs=False), seed=0)
