"""Planning benchmark: RRT (OMPL) and BFS side by side on every legacy map and on generated arenas,
and path following accuracy on the odometry pose and on the particle filter's pose.

For each map, problems run from the start pose to the construction site (when the robot fits
there) and to random goals at least 1.5 m away where the robot can turn on the spot. Printed per
planner: success rate, median and p95 solve time (targets: RRT median at most 50 ms, BFS at most
100 ms at 2 cm), and path length against the grid-optimal path (the 8-connected shortest path on
the same free grid), as a ratio.
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from pathlib import Path

import numpy as np

from shelterbot.behaviours.skills.control import FollowerParams, PathFollower, Pid, wheel_speeds
from shelterbot.behaviours.skills.localization import LocalizationParams, ParticleFilter
from shelterbot.behaviours.skills.planning import CSpace, PlannerConfig, free_cells, grid_optimal_length, plan
from shelterbot.behaviours.skills.sensing import observation_beams, wheel_travel
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.generate import generate_arena
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map

LEGACY = Path(__file__).resolve().parents[2] / "shared" / "reference" / "legacy-maps"
SIDE = load_profile("rss2015").footprint_side


def problems(arena, rng, goals: int):
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=False), SIDE)
    start = (arena.start.x, arena.start.y, arena.start.theta)
    if not cspace.valid(*start):
        return cspace, []
    out = []
    if arena.sites and cspace.valid(arena.sites[0].x, arena.sites[0].y, 0.0):
        out.append((start, (arena.sites[0].x, arena.sites[0].y, 0.0)))
    free, x0, y0 = free_cells(cspace, 0.02)
    cells = np.argwhere(free)
    for _ in range(200):
        if len(out) >= goals:
            break
        i, j = cells[rng.integers(0, len(cells))]
        goal = (x0 + (j + 0.5) * 0.02, y0 + (i + 0.5) * 0.02, float(rng.uniform(-math.pi, math.pi)))
        # goals where the robot can turn on the spot: a corner may admit one heading only
        if (
            math.hypot(goal[0] - start[0], goal[1] - start[1]) > 1.5
            and cspace.grid.clearance(goal[0], goal[1]) >= cspace.outer
        ):
            if math.isfinite(grid_optimal_length(cspace, start, goal)):
                out.append((start, goal))
    return cspace, out


def _distance_to_path(x: float, y: float, path) -> float:
    best = math.inf
    for a, b in itertools.pairwise(path):
        dx, dy = b[0] - a[0], b[1] - a[1]
        t = max(0.0, min(1.0, ((x - a[0]) * dx + (y - a[1]) * dy) / max(dx * dx + dy * dy, 1e-12)))
        best = min(best, math.hypot(x - a[0] - t * dx, y - a[1] - t * dy))
    return best


def following(arena, estimator: str, seed: int):
    """The document's waypoint test: drive a planned path on an estimated pose (odometry alone, or the
    particle filter) and measure, every step, how far the true robot is from the path. The path is
    planned round the hidden walls too (this measures the following, not the mapping)."""
    profile = load_profile("rss2015")
    arena = arena.model_copy(update={"blocks": []})
    hal = make_sim_hal(arena, profile, seed)
    world = hal.world
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=True), SIDE)
    goal = (arena.sites[0].x, arena.sites[0].y, 0.0)
    result = plan(cspace, world.pose, goal, PlannerConfig(), seed=seed)
    if not result.ok:
        return None
    follower = PathFollower(result.path, FollowerParams(), Pid(2.0, 0, 0.1), Pid(0.8))
    d = profile.drive
    pose = list(world.pose)
    pf = ParticleFilter(
        OccupancyGrid.from_map(arena, include_hidden=False), LocalizationParams(), np.random.default_rng(seed)
    )
    pf.reset_at(tuple(pose))
    last = hal.devices["encoders"].read()
    deviations = []
    for tick in range(1200):
        forward, turn, state = follower.command(tuple(pose), 0.1)
        if state != "running":
            break
        hal.devices["drive"].set_velocity(*wheel_speeds(forward, turn, d.wheel_base, d.wheel_radius))
        hal.clock.sleep_until((tick + 1) * 0.1)
        enc = hal.devices["encoders"].read()
        dl, dr = wheel_travel(last, enc, profile)
        last = enc
        if estimator == "odometry":
            dd, dth = (dl + dr) / 2, (dr - dl) / d.wheel_base
            mid = pose[2] + dth / 2
            pose = [pose[0] + dd * math.cos(mid), pose[1] + dd * math.sin(mid), pose[2] + dth]
        else:
            pf.predict(dl, dr, d.wheel_base)
            beams = observation_beams(hal.devices["sonars"].read(), hal.devices["camera"].read(), profile)
            pf.update(beams, hal.clock.now())
            pose = list(pf.estimate()[0])
        x, y, _ = world.pose
        deviations.append(_distance_to_path(x, y, result.path))
    return deviations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer generated arenas and goals")
    opts = parser.parse_args()
    n_arenas, goals = (4, 3) if opts.quick else (20, 5)
    arenas = [load_map(p)[0] for p in sorted(LEGACY.glob("*"))] if LEGACY.exists() else []
    arenas += [load_map()[0]] + [generate_arena(3000 + k) for k in range(n_arenas)]
    rng = np.random.default_rng(0)
    stats = {"rrt": {"ok": 0, "n": 0, "t": [], "ratio": []}, "bfs": {"ok": 0, "n": 0, "t": [], "ratio": []}}
    warm = CSpace(OccupancyGrid.from_map(arenas[-1], include_hidden=False), SIDE)
    plan(warm, (1, 1, 0), (1.2, 1, 0), PlannerConfig(algorithm="bfs"))  # load the compiled kernels first
    grid_optimal_length(warm, (1, 1, 0), (1.2, 1, 0))
    count = 0
    for arena in arenas:
        cspace, todo = problems(arena, rng, goals)
        for start, goal in todo:
            count += 1
            best = grid_optimal_length(cspace, start, goal)
            for name in ("rrt", "bfs"):
                result = plan(cspace, start, goal, PlannerConfig(algorithm=name, fallback_bfs=False), seed=count)
                s = stats[name]
                s["n"] += 1
                s["t"].append(result.seconds)
                if result.ok and cspace.path_valid(result.path):
                    s["ok"] += 1
                    s["ratio"].append(result.length / best)
    figures: dict = {"maps": len(arenas), "problems": count}
    for name, s in stats.items():
        t = np.array(s["t"]) * 1e3
        figures[name] = {
            "success_rate": round(s["ok"] / max(s["n"], 1), 3),
            "median_ms": round(float(np.median(t)), 2),
            "p95_ms": round(float(np.percentile(t, 95)), 2),
            "length_ratio_median": round(float(np.median(s["ratio"])), 3) if s["ratio"] else None,
            "length_ratio_p95": round(float(np.percentile(s["ratio"], 95)), 3) if s["ratio"] else None,
        }
        f = figures[name]
        target = 50 if name == "rrt" else 100
        print(
            f"{name}: success {f['success_rate']:.3f}; solve median {f['median_ms']:.1f} ms (target {target}), "
            f"p95 {f['p95_ms']:.1f} ms; length / grid optimal: median {f['length_ratio_median']}, "
            f"p95 {f['length_ratio_p95']}"
        )
    figures["rrt_to_bfs_median_time"] = round(figures["rrt"]["median_ms"] / max(figures["bfs"]["median_ms"], 1e-9), 2)
    tracks = [load_map()[0]] + [generate_arena(4000 + k) for k in range(2 if opts.quick else 10)]
    for estimator in ("odometry", "filter"):
        devs = [d for k, arena in enumerate(tracks) if (d := following(arena, estimator, k))]
        flat = np.concatenate(devs)
        figures[f"follow_{estimator}"] = {
            "runs": len(devs),
            "mean_m": round(float(flat.mean()), 4),
            "max_m": round(float(flat.max()), 4),
        }
        f = figures[f"follow_{estimator}"]
        print(
            f"path following on the {estimator} pose ({f['runs']} runs): distance from the path per step "
            f"mean {f['mean_m'] * 100:.1f} cm, max {f['max_m'] * 100:.1f} cm"
        )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
