"""Planning benchmark: RRT (OMPL) and BFS side by side on every legacy map and on generated arenas.

For each map, problems run from the start pose to the construction site (when the robot fits
there) and to random goals at least 1.5 m away where the robot can turn on the spot. Printed per
planner: success rate, median and p95 solve time (targets: RRT median at most 50 ms, BFS at most
100 ms at 2 cm), and path length against the grid-optimal path (the 8-connected shortest path on
the same free grid), as a ratio.
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from shelterbot.behaviours.planning import CSpace, PlannerConfig, free_cells, grid_optimal_length, plan
from shelterbot.hal.profiles import load_profile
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
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
