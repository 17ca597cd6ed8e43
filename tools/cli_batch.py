"""`shelterbot batch`: many rounds over generated arenas and map files, locally or on Dask."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer

from ..common.errors import UserError
from .cli_support import (
    err,
    fail,
    out,
)


def batch(
    missions: Annotated[
        str, typer.Option(help="comma-separated missions: bundled names or files")
    ] = "primary,fallback",
    arenas: Annotated[int, typer.Option(help="generated arenas to run each mission on", min=0)] = 10,
    seed: Annotated[int, typer.Option(help="first arena seed (and run seed): seed, seed+1, ...")] = 0,
    maps: Annotated[
        list[Path] | None, typer.Option("--maps", help="map files to run on as well (repeat the option)")
    ] = None,
    workers: Annotated[int, typer.Option(help="local worker processes (0: the CPU count)", min=0)] = 0,
    dask: Annotated[str | None, typer.Option(help="send the runs to this Dask scheduler (tcp://host:port)")] = None,
    duration: Annotated[float | None, typer.Option(help="round length in seconds (default: the mission's)")] = None,
    faults: Annotated[str | None, typer.Option(help="faults for every run, e.g. sonar_dropout=0.2")] = None,
    traces: Annotated[bool, typer.Option(help="write a trace of every run to OUTPUT/traces")] = False,
    output: Annotated[Path, typer.Option("-o", "--output", help="results folder")] = Path("results"),
) -> None:
    """Many rounds headless: each mission on generated arenas (and map files), with a progress bar,
    a results table, and runs.csv, runs.json and summary.png in the results folder. Exit 0 when
    every run finished (whatever its score), 1 when some run raised, 2 on bad input."""
    import os

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ..engine.loader import load_mission
    from ..maps.io import load_map
    from ..sim.faults import Faults
    from . import batch as batching
    from .outputs import claim_folder

    names = [m.strip() for m in missions.split(",") if m.strip()]
    try:
        for name in names:  # bad input is reported before any run starts
            load_mission(batching.mission_path(name))
        for path in maps or []:
            load_map(path)
        Faults.parse(faults)
        claim_folder(output, "-o")  # before any run: the results must have somewhere to go
    except UserError as exc:
        raise fail(exc) from None
    trace_dir = str(output / "traces") if traces else None
    if trace_dir:
        Path(trace_dir).mkdir(parents=True, exist_ok=True)
    jobs = batching.make_jobs(names, arenas, seed, [str(p) for p in maps or []], duration, faults, trace_dir)
    if not jobs:
        raise fail(UserError.single("--arenas", "nothing-to-run", "no runs: give --arenas N or --maps FILE"))
    workers = workers or os.cpu_count() or 1
    rows: list[dict] = []
    t0 = time.perf_counter()
    with Progress(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=err
    ) as progress:
        task = progress.add_task("rounds", total=len(jobs))

        def done(row: dict) -> None:
            rows.append(row)
            wins = sum(1 for r in rows if r.get("success"))
            progress.update(task, advance=1, description=f"rounds ({wins} succeeded)")

        try:
            if dask:
                batching.run_dask(jobs, dask, done)
            else:
                batching.run_local(jobs, workers, done)
        except KeyboardInterrupt:
            err.print(f"interrupted: writing the {len(rows)} finished runs", highlight=False)
    meta = {
        "missions": names,
        "arenas": arenas,
        "seed": seed,
        "maps": [str(p) for p in maps or []],
        "workers": "dask " + dask if dask else workers,
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    paths = batching.write_results(rows, output, meta)
    stats = batching.per_mission(rows)
    from rich.table import Table

    table = Table("mission", "runs", "succeeded", "rate", "95% interval", "median time to tower", "blocks (mean)")
    for name, st in stats.items():
        lo, hi = batching.wilson(st["successes"], st["runs"])
        t = st["median_tower_time_s"]
        table.add_row(
            name,
            str(st["runs"]),
            str(st["successes"]),
            f"{st['success_rate']:.0%}",
            f"{lo:.0%}-{hi:.0%}",
            "-" if t is None else f"{t:.0f} s",
            f"{st['mean_blocks_collected']:.1f}",
        )
    out.print(table)
    out.print(f"wrote {paths['csv']}, {paths['json']}, {paths['png']}", highlight=False)
    failed = [r for r in rows if batching.failed(r)]
    for r in failed[:5]:
        err.print(f"  {r['mission']} on {r['map']} (seed {r['seed']}): {r['error']}", highlight=False)
    raise typer.Exit(1 if failed or len(rows) < len(jobs) else 0)


def register(app: typer.Typer) -> None:
    app.command()(batch)
