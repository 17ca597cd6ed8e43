"""Mission benchmark: the missions end to end in the headless simulation.

Prints, per mission, the success rate (a standing tower of six within 0.3 m of the site when the
10-minute round ends) on generated arenas with hidden walls and on the legacy challenge maps, the
wall time of a full round (its ratio to the round's 600 s of simulated time is the real-time
factor), and the mission time against an oracle lower bound, as a ratio: the shortest tour from the
start over the six blocks nearest it and on to the site, on the true map's free grid, driven at the
robot's top speed, plus the pick-up time of six blocks; and the share of the six blocks left at
the site (a round counts at most six), which for the drive-over design is the share of its wall.

Targets (issue 6): primary at least 90% of 100 generated arenas and every legacy challenge map,
fallback at least 75%, a round in at most 30 s of wall time. Rounds use the hard camera
(`--faults camera_realism=1`: textures, clutter, casts, blur) unless `--faults ""` is given.
Every round runs in a fresh process (`shelterbot batch`'s pool), so each repeats exactly from its seed.
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import os
import statistics
import time
from pathlib import Path

import numpy as np

from shelterbot.behaviours.skills.planning import CSpace, grid_optimal_length
from shelterbot.hal.profiles import load_profile
from shelterbot.maps.families import FAMILIES, generate
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
from shelterbot.tools.batch import failed, make_jobs, per_mission, run_local, wilson

LEGACY = Path(__file__).resolve().parents[2] / "shared" / "reference" / "legacy-maps"
CHALLENGE_MAPS = ["challenge_2012.txt", "challenge_2015.txt", "construction_map_2011.txt", "construction_map_2012.txt"]
PROFILE = load_profile("rss2015")
PICKUP_S = 6.0  # grasp, lift, drop in the funnel, flipper delay: measured in traces (GraspBlock to SwitchFlipper)
REACH_M = 0.3  # the base stops this short of a block to pick it up


def oracle_seconds(arena) -> float | None:
    """The lower bound: shortest start -> 6 nearest blocks -> site tour at top speed, plus pick-ups."""
    space = CSpace(OccupancyGrid.from_map(arena, include_hidden=True), PROFILE.footprint_side)
    start = (arena.start.x, arena.start.y, 0.0)
    site = (arena.sites[0].x, arena.sites[0].y, 0.0) if arena.sites else None
    if site is None or len(arena.blocks) < 6:
        return None
    blocks = [(b.x, b.y, 0.0) for b in arena.blocks]
    from_start = sorted(((grid_optimal_length(space, start, b), b) for b in blocks), key=lambda t: t[0])
    nearest = [b for d, b in from_start if math.isfinite(d)][:6]
    if len(nearest) < 6:
        return None
    points = [start, *nearest, site]
    dist = np.zeros((8, 8))
    for i, j in itertools.combinations(range(8), 2):
        dist[i, j] = dist[j, i] = grid_optimal_length(space, points[i], points[j])
    best = math.inf
    for order in itertools.permutations(range(1, 7)):
        legs = [(0, order[0]), *itertools.pairwise(order), (order[-1], 7)]
        # each leg to or from a block is shorter by the reach: the base stops short of it
        length = sum(max(0.0, dist[a, b] - REACH_M * ((1 <= a <= 6) + (1 <= b <= 6))) for a, b in legs)
        best = min(best, length)
    return best / PROFILE.drive.speed_limit + 6 * PICKUP_S


def _seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f} s"


def _share_placed(rows: list[dict]) -> float:
    """The mean share of the six blocks of a tower (or wall) that a round left at the site, each round capped at six."""
    return round(sum(min(r.get("blocks_placed") or 0, 6) / 6 for r in rows) / len(rows), 3) if rows else 0.0


def _median_ratio(rows: list[dict], oracle: dict) -> float | None:
    """The median time-to-tower / oracle over the rounds that built (the issue's target is on these)."""
    ratios = [
        r["tower_time_s"] / oracle[r["map"]] for r in rows if r.get("tower_time_s") is not None and r["map"] in oracle
    ]
    return round(statistics.median(ratios), 2) if ratios else None


def _per_family(rows: list[dict], labels: dict[str, str], oracle: dict[str, float]) -> dict[str, dict]:
    """Success rate (with its 95% interval), blocks and time/oracle per arena family."""
    out = {}
    for family in sorted({labels[r["map"]] for r in rows}):
        mine = [r for r in rows if labels[r["map"]] == family]
        wins = sum(1 for r in mine if r.get("success"))
        lo, hi = wilson(wins, len(mine))
        out[family] = {
            "rounds": len(mine),
            "success_rate": round(wins / len(mine), 3),
            "success_95ci": [round(lo, 3), round(hi, 3)],
            "mean_blocks_collected": round(statistics.mean(r.get("blocks_collected") or 0 for r in mine), 2),
            "mean_share_of_six_placed": _share_placed(mine),
            "median_oracle_ratio": _median_ratio(mine, oracle),
        }
        print(
            f"  {family:<15} {wins}/{len(mine)} ({lo:.0%}-{hi:.0%}), blocks {out[family]['mean_blocks_collected']}, "
            f"placed {out[family]['mean_share_of_six_placed']:.0%} of six, "
            f"time/oracle {out[family]['median_oracle_ratio']}"
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one arena per mission, 5-minute rounds (under a minute)")
    parser.add_argument("--arenas", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1000, help="first arena seed (arenas unseen in tuning)")
    parser.add_argument("--missions", default="primary,fallback")
    parser.add_argument(
        "--families", default="classic", help=f"arena families, drawn in turn ({', '.join(FAMILIES)}, or all)"
    )
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument(
        "--faults", default="camera_realism=1", help="sim settings of every round (default: the hard camera)"
    )
    args = parser.parse_args()
    missions = args.missions.split(",")
    families = list(FAMILIES) if args.families == "all" else args.families.split(",")
    arenas = 1 if args.quick else args.arenas
    maps = [] if args.quick else [str(LEGACY / m) for m in CHALLENGE_MAPS if (LEGACY / m).exists()]
    duration = 300.0 if args.quick else None  # quick: half rounds, to check the bench runs, not for its figures
    jobs = make_jobs(missions, arenas, args.seed, maps, duration, faults=args.faults or None, families=families)
    t0 = time.perf_counter()
    done = [0]

    def progress(row: dict) -> None:
        done[0] += 1
        print(
            f"  [{done[0]}/{len(jobs)}] {row['mission']:<9} {row['map']:<40} "
            f"{'success' if row.get('success') else 'no tower':<9} blocks {row.get('blocks_collected')} "
            f"tower at {_seconds(row.get('tower_time_s'))} wall {row['wall_s']:.0f} s "
            f"{row['error'] if failed(row) else ''}",
            flush=True,
        )

    rows = run_local(jobs, args.workers, progress)
    wall = time.perf_counter() - t0
    stats = per_mission(rows)
    oracle = {}
    labels = {}  # generated arena label -> its family
    for job in jobs:
        if job.map_file is None and job.map_label not in labels:
            labels[job.map_label] = job.family
            o = oracle_seconds(generate(job.family, job.arena_seed))
            if o is not None:
                oracle[job.map_label] = o
    for m in maps:
        o = oracle_seconds(load_map(Path(m))[0])
        if o is not None:
            oracle[m] = o
    figures: dict = {
        "arenas": arenas,
        "seed": args.seed,
        "faults": args.faults,
        "wall_s": round(wall, 1),
        "workers": args.workers,
    }
    for mission, st in stats.items():
        mine = [r for r in rows if r["mission"] == mission]
        generated = [r for r in mine if r["map"] in labels]
        legacy = [r for r in mine if r["map"] not in labels]
        wins = sum(1 for r in generated if r.get("success"))
        lo, hi = wilson(wins, len(generated))
        round_wall = statistics.median(r["wall_s"] for r in mine) * (600.0 / (duration or 600.0))
        figures[mission] = {
            "generated_success_rate": round(wins / len(generated), 3) if generated else None,
            "generated_success_95ci": [round(lo, 3), round(hi, 3)],
            "legacy_successes": {Path(r["map"]).name: bool(r.get("success")) for r in legacy},
            "median_round_wall_s": round(round_wall, 1),
            "real_time_factor": round(600.0 / round_wall, 1),
            "median_oracle_ratio": _median_ratio(mine, oracle),
            "median_oracle_ratio_generated": _median_ratio(generated, oracle),
            "mean_blocks_collected": st["mean_blocks_collected"],
            "mean_share_of_six_placed": _share_placed(generated),
            "errors": st["errors"],
            "families": _per_family(generated, labels, oracle),
        }
        print(
            f"{mission}: {wins}/{len(generated)} generated arenas ({lo:.0%}-{hi:.0%}), legacy "
            f"{sum(1 for r in legacy if r.get('success'))}/{len(legacy)}; a round in {round_wall:.1f} s wall "
            f"({600 / round_wall:.0f}x real time, target >= 20x); time to tower / oracle "
            f"{figures[mission]['median_oracle_ratio']} ({figures[mission]['median_oracle_ratio_generated']} on the "
            "generated arenas); of the six, "
            f"{figures[mission]['mean_share_of_six_placed']:.0%} placed at the site (generated arenas)"
        )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
