"""Batch throughput: rounds per minute on one worker and on two, with workers that run round after
round (the batch's way) against the baseline of a fresh process per round, measured in the same run.

Target: two workers give at least 1.8x the rounds per minute of one. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

from shelterbot.tools import batch
from shelterbot.tools.batch import Job, run_job


def rounds_per_minute(jobs: list[Job], workers: int, reuse: bool) -> float:
    """Run the jobs on `workers` processes: the batch's own way (`run_local`, workers reused), or a
    fresh process per round."""
    start = time.perf_counter()
    if reuse:
        rows = batch.run_local(jobs, workers, lambda row: None)
    else:
        with ProcessPoolExecutor(
            workers, mp_context=batch._SPAWN, max_tasks_per_child=1, initializer=batch._one_thread_per_worker
        ) as pool:
            rows = list(pool.map(run_job, jobs))
    elapsed = time.perf_counter() - start
    errors = [r["error"] for r in rows if r["error"] != batch.NO_ERROR]
    if errors:
        raise SystemExit(f"rounds failed: {errors[:3]}")
    return len(jobs) / elapsed * 60


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--quick",
        action="store_true",
        help="six 60 s rounds per setting; the fresh-process baseline on two workers only",
    )
    opts = parser.parse_args()
    # Rounds long enough that a worker's start-up (spawn, imports, compiled kernels from the cache:
    # about 3 s) does not decide the figure: with six 20 s rounds it was 1.24x, with twelve 120 s 1.84x.
    n, duration = (6, 60.0) if opts.quick else (12, 120.0)
    jobs = [Job("primary", seed=k, arena_seed=700 + k, duration=duration) for k in range(n)]
    figures: dict = {"rounds": n, "round_s": duration, "cores": os.cpu_count()}
    for label, reuse in (("reused", True), ("fresh", False)):
        two = rounds_per_minute(jobs, 2, reuse)
        figures[label] = {"two_workers_per_min": round(two, 2)}
        if opts.quick and not reuse:
            print(f"{label:6s} workers: 2 -> {two:.1f} rounds/min")
            continue
        one = rounds_per_minute(jobs, 1, reuse)
        figures[label].update(one_worker_per_min=round(one, 2), speedup=round(two / one, 3))
        print(
            f"{label:6s} workers: 1 -> {one:.1f} rounds/min, 2 -> {two:.1f} rounds/min ({two / one:.2f}x, target 1.8x)"
        )
    figures["reused_to_fresh_two_workers"] = round(
        figures["reused"]["two_workers_per_min"] / figures["fresh"]["two_workers_per_min"], 3
    )
    print(
        f"reused workers against a fresh process per round (two workers): {figures['reused_to_fresh_two_workers']:.2f}x"
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
