"""Fault matrix: the primary and the fallback missions on generated arenas, under each fault alone,
against the no-fault baseline measured in the same run (the ratio printed is the success rate
under the fault over the baseline's).

Faults: 20% sonar dropouts, encoder slip, 30% camera frame drops, 20% grasp failures, a kidnap at
mid-round, an extra hidden wall across a corridor, and the loose blocks pushed away at 2 minutes.
Success is the challenge's (a standing tower of six within 0.3 m of the site at the end); for the
primary, a run that switched to the fallback and built the tower counts. Target (issue 9): at
least 70% for the primary under every single fault. Every round runs in a fresh process.

The last line is one JSON object. `--quick`: one arena, one-minute rounds (it checks the bench runs;
its rates mean nothing; the primary alone).
"""

from __future__ import annotations

import argparse
import json
import os
import time

from rich.console import Console
from rich.table import Table

from shelterbot.tools.batch import failed, make_jobs, run_local, wilson

FAULTS = {
    "none": None,
    "sonar dropouts 20%": "sonar_dropout=0.2",
    "encoder slip 2%": "encoder_slip=0.02",
    "camera drops 30%": "camera_drop=0.3",
    "grasp failures 20%": "grasp_failure=0.2",
    "kidnap at 300 s": "kidnap_at_s=300",
    "extra wall in a corridor": "extra_wall=true",
    "blocks pushed at 120 s": "push_blocks_at_s=120",
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="one arena, 60 s rounds, the primary alone")
    parser.add_argument("--arenas", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000, help="first generated arena")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--missions", default="primary,fallback")
    args = parser.parse_args()
    arenas, duration = (1, 60.0) if args.quick else (args.arenas, None)
    missions = ["primary"] if args.quick else args.missions.split(",")
    jobs = [job for spec in FAULTS.values() for job in make_jobs(missions, arenas, args.seed, [], duration, spec)]
    t0 = time.perf_counter()
    done = [0]

    def progress(row: dict) -> None:
        done[0] += 1
        print(
            f"  {done[0]}/{len(jobs)} {row['mission']} {row['map']} {row.get('faults') or 'none'}: "
            f"{'success' if row.get('success') else 'no'}",
            flush=True,
        )

    rows = run_local(jobs, args.workers, progress)
    wall = time.perf_counter() - t0
    by_spec = {spec: name for name, spec in FAULTS.items()}
    table: dict[str, dict[str, dict]] = {}
    for row in rows:
        name = by_spec.get(row.get("faults"), row.get("faults") or "none")
        cell = table.setdefault(name, {}).setdefault(row["mission"], {"n": 0, "wins": 0, "errors": 0})
        cell["n"] += 1
        cell["wins"] += bool(row.get("success"))
        cell["errors"] += failed(row)
    figures: dict[str, dict] = {}
    view = Table("fault", *[f"{m} success" for m in missions], *[f"{m} vs baseline" for m in missions])
    for name in FAULTS:
        cells = table.get(name, {})
        rates, ratios = [], []
        for m in missions:
            c = cells.get(m, {"n": 0, "wins": 0, "errors": 0})
            base = table.get("none", {}).get(m, {"n": 0, "wins": 0})
            rate = c["wins"] / c["n"] if c["n"] else 0.0
            base_rate = base["wins"] / base["n"] if base["n"] else 0.0
            lo, hi = wilson(c["wins"], c["n"])
            ratio = rate / base_rate if base_rate else None
            figures.setdefault(name, {})[m] = {
                "runs": c["n"],
                "successes": c["wins"],
                "success_rate": round(rate, 3),
                "ci95": [round(lo, 3), round(hi, 3)],
                "ratio_to_baseline": None if ratio is None else round(ratio, 3),
                "errors": c["errors"],
            }
            rates.append(f"{c['wins']}/{c['n']} ({rate:.0%}, {lo:.0%}-{hi:.0%})")
            ratios.append("-" if ratio is None else f"{ratio:.2f}")
        view.add_row(name, *rates, *ratios)
    Console(width=160).print(view)
    primary = [figures[n]["primary"]["success_rate"] for n in FAULTS if "primary" in figures.get(n, {})]
    worst = f"the primary's worst single fault: {min(primary):.0%} (target 70%)" if primary else "the primary not run"
    print(f"{len(rows)} rounds in {wall:.0f} s; {worst}")
    print(json.dumps({"arenas": arenas, "round_s": duration or 600, "wall_s": round(wall, 1), "faults": figures}))


if __name__ == "__main__":
    main()
