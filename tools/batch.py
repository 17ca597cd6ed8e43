"""Batch runs: many rounds of several missions over generated arenas and map files, locally through
`concurrent.futures` or on a Dask cluster, with every run's summary kept as CSV and JSON and a plot
of success rate and time to tower per mission.

Each local run gets a fresh worker process: OMPL's random stream can be seeded only once per
process, so a fresh process is what makes a run repeat exactly from its seed (Dask workers are
long-lived processes; there a run is repeatable only up to OMPL's draws)."""

from __future__ import annotations

import csv
import json
import math
import multiprocessing
import statistics
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

CSV_FIELDS = [
    "mission",
    "map",
    "seed",
    "success",
    "blocks_collected",
    "blocks_placed",
    "best_tower_blocks",
    "best_tower_distance_m",
    "tower_time_s",
    "time_s",
    "fallback_switch_s",
    "localization_rmse_m",
    "wall_s",
    "error",
]


@dataclass(frozen=True)
class Job:
    """One round: a mission on an arena (a generated one by seed, or a map file) with a seed."""

    mission: str
    seed: int
    arena_seed: int | None = None
    map_file: str | None = None
    duration: float | None = None
    faults: str | None = None
    trace_dir: str | None = None
    family: str = "classic"  # the generator family of a generated arena (maps/families.py)

    @property
    def map_label(self) -> str:
        if self.map_file:
            return self.map_file
        return f"generated:{self.arena_seed}" if self.family == "classic" else f"{self.family}:{self.arena_seed}"


NO_ERROR = "none"  # the error column of a round that raised nothing: a string, never an empty cell


def failed(row: dict) -> bool:
    """Whether a round raised (its row carries the error instead of a score)."""
    return row.get("error", NO_ERROR) != NO_ERROR


def bundled_missions() -> list[str]:
    """The names of the bundled missions (`batch --missions` takes them)."""
    from importlib import resources

    return sorted(
        p.name[: -len(".yaml")] for p in resources.files("shelterbot.missions").iterdir() if p.name.endswith(".yaml")
    )


def mission_path(name: str) -> Path:
    """A bundled mission by name (primary, fallback, drive_over, ...) or a mission file's path; a
    name that is neither is one error that lists the bundled missions."""
    from importlib import resources

    candidate = Path(name)
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        return candidate
    bundled = Path(str(resources.files("shelterbot.missions").joinpath(f"{name}.yaml")))
    if not bundled.is_file():
        from ..common.errors import UserError, did_you_mean

        known = bundled_missions()
        hint = did_you_mean(name, known) or "give a mission file, or a bundled mission: " + ", ".join(known)
        raise UserError.single(
            "--missions", "unknown-mission", f"'{name}' is neither a mission file nor a bundled mission", hint
        )
    return bundled


def make_jobs(
    missions: list[str],
    arenas: int,
    seed: int,
    maps: list[str],
    duration: float | None = None,
    faults: str | None = None,
    trace_dir: str | None = None,
    families: list[str] | None = None,
) -> list[Job]:
    """Every mission on `arenas` generated arenas (seeds seed, seed+1, ...; drawn from `families` in
    turn, the classic generator by default) and on every map file."""
    jobs = []
    kinds = families or ["classic"]
    for mission in missions:
        for k in range(arenas):
            family = kinds[k % len(kinds)]
            jobs.append(
                Job(
                    mission,
                    seed + k,
                    arena_seed=seed + k,
                    duration=duration,
                    faults=faults,
                    trace_dir=trace_dir,
                    family=family,
                )
            )
        for n, path in enumerate(maps):
            jobs.append(Job(mission, seed + n, map_file=path, duration=duration, faults=faults, trace_dir=trace_dir))
    return jobs


def run_job(job: Job) -> dict[str, Any]:
    """Run one round headless and return its row (errors are caught and reported in the row: one
    bad map must not cost the other runs of a batch)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {
        "mission": Path(job.mission).stem,
        "map": job.map_label,
        "seed": job.seed,
        "faults": job.faults,
    }
    try:
        from ..engine.loader import load_mission
        from ..hal.sim import make_sim_hal
        from ..maps.families import generate
        from ..maps.io import load_map
        from ..sim.faults import Faults
        from .rounds import play_round

        loaded = load_mission(mission_path(job.mission))
        arena = generate(job.family, job.arena_seed) if job.map_file is None else load_map(Path(job.map_file))[0]
        backend = make_sim_hal(arena, loaded.robot, job.seed, Faults.parse(job.faults))
        trace = None
        if job.trace_dir:
            trace = (
                Path(job.trace_dir) / f"{row['mission']}-{Path(job.map_label).stem.replace(':', '-')}-{job.seed}.mcap"
            )
        summary, _ = play_round(
            loaded, backend, job.seed, job.map_label, job.duration, trace_path=trace, handle_signals=False
        )
        row.update(summary)
        row["mission"] = Path(job.mission).stem
        best = max(summary.get("towers", []), key=lambda t: (t["blocks"], -t["distance_to_site_m"]), default=None)
        row["best_tower_blocks"] = best["blocks"] if best else 0
        row["best_tower_distance_m"] = best["distance_to_site_m"] if best else None
        row["error"] = NO_ERROR
    except Exception as exc:
        row.update({"success": False, "error": f"{type(exc).__name__}: {exc}"})
    row["wall_s"] = round(time.perf_counter() - t0, 2)
    return row


def _one_thread_per_worker() -> None:
    """Each worker's compiled kernels and OpenCV calls run on one thread: with a worker per core,
    their own threads would only fight over the cores (two workers on two cores ran a round in 66 s
    with numba's, 25 s without, with the same results; OpenCV's cost 2-6% in two paired rounds, and a
    round traced with them and without agrees at every tick)."""
    import cv2
    import numba

    numba.set_num_threads(1)
    cv2.setNumThreads(1)


_SPAWN = multiprocessing.get_context("spawn")  # a forked worker inherits numba's and OMPL's threads, and crashes
ROUNDS_PER_WORKER = 50  # a worker process is renewed after about this many rounds (bounds what any leak could hold)


def run_local(jobs: list[Job], workers: int, on_done: Callable[[dict], None]) -> list[dict]:
    """Run the jobs over a local process pool; a worker runs round after round (each round is a pure
    function of its job: a reused worker writes the same trace as a fresh one). The workers are
    renewed by running the jobs in chunks, each on a new pool: ProcessPoolExecutor's own
    max_tasks_per_child deadlocks on Python 3.11-3.14 once a worker retires with jobs still queued
    (CPython gh-115634)."""
    rows = []
    chunk = max(1, workers) * ROUNDS_PER_WORKER
    for first in range(0, len(jobs), chunk):
        with ProcessPoolExecutor(max_workers=workers, mp_context=_SPAWN, initializer=_one_thread_per_worker) as pool:
            futures = [pool.submit(run_job, job) for job in jobs[first : first + chunk]]
            try:
                for future in as_completed(futures):
                    row = future.result()
                    rows.append(row)
                    on_done(row)
            except KeyboardInterrupt:  # keep what finished; the caller writes it out
                for future in futures:
                    future.cancel()
                raise
    return rows


def run_dask(jobs: list[Job], address: str, on_done: Callable[[dict], None]) -> list[dict]:
    """Send the same jobs to a Dask distributed scheduler at `address`."""
    from distributed import Client
    from distributed import as_completed as dask_completed

    rows = []
    with Client(address) as client:
        futures = client.map(run_job, jobs, pure=False)
        for future in dask_completed(futures):
            row = future.result()
            rows.append(row)
            on_done(row)
    return rows


def sort_rows(rows: Iterable[dict]) -> list[dict]:
    return sorted(rows, key=lambda r: (r["mission"], r["map"], r["seed"]))


def per_mission(rows: list[dict]) -> dict[str, dict[str, Any]]:
    """Success rate, median time to the tower, and more, per mission."""
    out: dict[str, dict[str, Any]] = {}
    for mission in sorted({r["mission"] for r in rows}):
        mine = [r for r in rows if r["mission"] == mission]
        wins = [r for r in mine if r.get("success")]
        times = sorted(r["tower_time_s"] for r in wins if r.get("tower_time_s") is not None)
        out[mission] = {
            "runs": len(mine),
            "successes": len(wins),
            "success_rate": round(len(wins) / len(mine), 4) if mine else 0.0,
            "median_tower_time_s": statistics.median(times) if times else None,
            "mean_blocks_collected": round(sum(r.get("blocks_collected") or 0 for r in mine) / len(mine), 2),
            "errors": sum(1 for r in mine if failed(r)),
            "median_wall_s": statistics.median(r["wall_s"] for r in mine),
        }
    return out


def write_results(rows: list[dict], out_dir: Path, meta: dict[str, Any]) -> dict[str, Path]:
    """runs.csv, runs.json (with the per-mission figures) and summary.png in `out_dir`."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = sort_rows(rows)
    paths = {"csv": out_dir / "runs.csv", "json": out_dir / "runs.json", "png": out_dir / "summary.png"}
    with paths["csv"].open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({k: r.get(k) for k in CSV_FIELDS})
    stats = per_mission(rows)
    paths["json"].write_text(json.dumps({**meta, "missions": stats, "runs": rows}, indent=1), encoding="utf-8")
    plot(rows, stats, paths["png"])
    return paths


def plot(rows: list[dict], stats: dict[str, dict], path: Path) -> None:
    """Success rate per mission (with a 95% Wilson interval) and the time to the tower."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    missions = list(stats)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    rates = [stats[m]["success_rate"] for m in missions]
    lo, hi = (
        zip(*(wilson(stats[m]["successes"], stats[m]["runs"]) for m in missions), strict=True) if missions else ((), ())
    )
    left.bar(
        missions,
        rates,
        yerr=[[r - a for r, a in zip(rates, lo, strict=True)], [b - r for r, b in zip(rates, hi, strict=True)]],
        capsize=6,
        color="#4c78a8",
    )
    left.set_ylim(0, 1)
    left.set_ylabel("success rate")
    left.set_title("standing tower of 6 within 0.3 m")
    times = [
        [r["tower_time_s"] for r in rows if r["mission"] == m and r.get("tower_time_s") is not None] for m in missions
    ]
    if any(times):
        right.boxplot([t or [math.nan] for t in times], tick_labels=missions)
    right.set_ylabel("time to tower (s, simulated)")
    right.set_title("successful runs")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)
