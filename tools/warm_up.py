"""Before a run against the wall clock: call every compiled kernel the mission's skills use once, on
the prior map, so that each is compiled (or loaded from numba's cache) before the first tick, not
during one: a compile holds the interpreter for seconds, and the backend's readings go stale."""

from __future__ import annotations

import numpy as np

from ..behaviours.skills.localization import Beams, LocalizationParams, ParticleFilter
from ..behaviours.skills.planning import PlannerConfig, nearest_valid, plan, robot_cspace
from ..behaviours.skills.sensing import fiducial_beams, sonar_beams
from ..hal.interfaces import SonarReading
from ..hal.profiles import CameraSpec, RobotProfile
from ..maps.escape import escape_pose
from ..maps.grid import OccupancyGrid
from ..maps.model import ArenaMap

Pose = tuple[float, float, float]


def warm_up(prior: ArenaMap, profile: RobotProfile) -> None:
    """Plan, localize, read depth and cast rays once on `prior` with this robot; every result is
    thrown away."""
    grid = OccupancyGrid.from_map(prior, include_hidden=False)
    start = warm_up_planners(prior, profile, grid)
    if start is not None:
        warm_up_localization(grid, profile, start)
        grid.cast(np.full(9, start[0]), np.full(9, start[1]), start[2], 2.0)  # the wall follower's look ahead


def warm_up_planners(prior: ArenaMap, profile: RobotProfile, grid: OccupancyGrid) -> Pose | None:
    """Plan from the map's start to its site (or to the start) with RRT and then BFS, and look for an
    escape from the start, on this robot's C-space of `grid`; returns the valid start it used."""
    space = robot_cspace(grid, profile)
    start = nearest_valid(space, (prior.start.x, prior.start.y, prior.start.theta), radius=0.3)
    if start is None:
        return None
    site = (prior.sites[0].x, prior.sites[0].y, 0.0) if prior.sites else start
    goal = nearest_valid(space, site, radius=0.3) or start
    for algorithm in ("rrt", "bfs"):
        plan(space, start, goal, PlannerConfig(algorithm=algorithm, iterations=200, fallback_bfs=False), seed=0)
    escape_pose(space, start)
    return start


def warm_up_localization(grid: OccupancyGrid, profile: RobotProfile, start: Pose) -> None:
    """One forced correction of a particle filter at `start`, on every sonar reading 1 m, and on
    depth fiducials from a blank depth image when the robot has a camera."""
    names = tuple(m.name for m in profile.sonars)
    beams = sonar_beams(SonarReading(0.0, names, (1.0,) * len(names)), profile)
    if profile.camera is not None:
        beams = Beams.concat(beams, _depth_beams(profile.camera))
    for model in ("document", "likelihood"):
        params = LocalizationParams(model=model, particles=50, global_check=False)
        pf = ParticleFilter(grid, params, np.random.default_rng(0))
        pf.reset_at(start)
        pf.update(beams, 0.0, force=True)


def _depth_beams(camera: CameraSpec) -> Beams:
    from ..behaviours.skills.depth_fiducials import extract_fiducials

    depth = np.full((camera.height, camera.width), 1.5, np.float32)  # a wall 1.5 m away everywhere
    return fiducial_beams(extract_fiducials(depth, camera), camera)
