"""Before a run against the wall clock: plan once on the prior map, so that the planners' compiled
kernels are compiled (or loaded from numba's cache) before the first tick, not during one."""

from __future__ import annotations

import time

from ..behaviours.skills.planning import CSpace, PlannerConfig, nearest_valid, plan
from ..hal.profiles import RobotProfile
from ..maps.grid import OccupancyGrid
from ..maps.model import ArenaMap


def warm_up_planners(prior: ArenaMap, profile: RobotProfile) -> float:
    """Plan from the map's start to its site (or to the start) with RRT and then BFS, on a C-space
    of this robot; returns the seconds it took. The plans themselves are thrown away."""
    began = time.perf_counter()
    hopper = profile.hopper
    tail = (hopper.rear_x, hopper.half_width) if hopper is not None else None
    space = CSpace(OccupancyGrid.from_map(prior, include_hidden=False), profile.footprint_side, tail=tail)
    start = nearest_valid(space, (prior.start.x, prior.start.y, prior.start.theta), radius=0.3)
    if start is not None:
        site = (prior.sites[0].x, prior.sites[0].y, 0.0) if prior.sites else start
        goal = nearest_valid(space, site, radius=0.3) or start
        for algorithm in ("rrt", "bfs"):
            plan(space, start, goal, PlannerConfig(algorithm=algorithm, iterations=200, fallback_bfs=False), seed=0)
    return time.perf_counter() - began
