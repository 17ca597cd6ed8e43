"""Soak: consecutive rounds of the primary mission in one process, on generated arenas, with a
trace each, watching the process's resident memory. Target: after the first round, memory grows by
at most 10% over all the rounds (the ratio printed is last/first-round RSS; baseline: the first
round, measured in the same run).

The last line is one JSON object with every figure. `--quick`: 5 rounds of 60 s.
"""

from __future__ import annotations

import argparse
import gc
import json
import sys
import tempfile
import time
from pathlib import Path

from shelterbot.engine.loader import load_mission
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.generate import generate_arena
from shelterbot.tools.rounds import play_round

ROOT = Path(__file__).resolve().parent.parent


def rss_mb() -> float:
    """The resident set size now (not the peak), from /proc."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="5 rounds of 60 s")
    parser.add_argument("--rounds", type=int, default=50)
    parser.add_argument("--duration", type=float, default=600.0)
    parser.add_argument("--seed", type=int, default=5000)
    args = parser.parse_args()
    rounds, duration = (5, 60.0) if args.quick else (args.rounds, args.duration)
    mission = load_mission(ROOT / "missions" / "primary.yaml")
    memory: list[float] = []
    walls: list[float] = []
    successes = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(rounds):
            arena = generate_arena(args.seed + i)
            hal = make_sim_hal(arena, mission.robot, seed=args.seed + i)
            trace = Path(tmp) / f"round{i}.mcap"
            t0 = time.perf_counter()
            summary, _ = play_round(
                mission, hal, args.seed + i, f"generated:{args.seed + i}", duration, 10.0, trace, handle_signals=False
            )
            walls.append(time.perf_counter() - t0)
            successes += bool(summary["success"])
            trace.unlink()
            del hal, summary
            gc.collect()
            memory.append(rss_mb())
            print(f"round {i + 1}/{rounds}: {walls[-1]:.1f} s, RSS {memory[-1]:.0f} MB", flush=True)
    growth = memory[-1] / memory[0] - 1 if len(memory) > 1 else 0.0
    peak_growth = max(memory[1:], default=memory[0]) / memory[0] - 1
    figures = {
        "rounds": rounds,
        "round_s": duration,
        "rss_after_first_mb": round(memory[0], 1),
        "rss_after_last_mb": round(memory[-1], 1),
        "growth_after_first": round(growth, 4),
        "peak_growth_after_first": round(peak_growth, 4),
        "growth_budget": 0.10,
        "ratio_last_to_first_round": round(memory[-1] / memory[0], 4),
        "median_round_wall_s": round(sorted(walls)[len(walls) // 2], 2),
        "successes": successes,
    }
    print(
        f"RSS {figures['rss_after_first_mb']} MB after the first round, {figures['rss_after_last_mb']} MB after"
        f" round {rounds}: {growth:+.1%} (budget +10%)"
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    sys.exit(main())
