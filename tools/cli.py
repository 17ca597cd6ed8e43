"""The `shelterbot` command line."""

from __future__ import annotations

import json
import signal
import sys
import time
from enum import StrEnum
from importlib import resources
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from ..common.errors import UserError, format_diagnostics
from .cli_robot import register as register_robot_commands
from .cli_support import fail, make_backend
from .cli_trace import trace_app

app = typer.Typer(
    name="shelterbot",
    help="Behaviour-tree mission engine for the shelter-building robot.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(trace_app, name="trace")
register_robot_commands(app)
map_app = typer.Typer(help="Show, convert and generate maps.", no_args_is_help=True)
app.add_typer(map_app, name="map")
out = Console()
err = Console(stderr=True)


class Format(StrEnum):
    text = "text"
    json = "json"


def bundled_mission(name: str) -> Path:
    return Path(str(resources.files("shelterbot.missions").joinpath(name)))


def _setup_logging(verbose: bool) -> None:
    import logging

    from rich.logging import RichHandler

    handler = RichHandler(console=err, show_time=False, show_path=False, markup=False)
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO, handlers=[handler], format="%(message)s")


SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", help="override a mission parameter: name=value", metavar="NAME=VALUE"),
]


@app.command()
def validate(
    files: Annotated[list[Path], typer.Argument(help="mission files to check")],
    robot: Annotated[str | None, typer.Option(help="check against this robot profile instead")] = None,
    fmt: Annotated[Format, typer.Option("--format", help="text (compiler style) or json")] = Format.text,
    overrides: SetOption = None,
) -> None:
    """Check mission files: exit 0 when all are valid, 1 when any is not."""
    from ..engine.loader import load_mission, parse_overrides

    try:
        sets = parse_overrides(overrides or [])
    except UserError as exc:
        raise fail(exc) from None
    results = []
    for path in files:
        try:
            load_mission(path, sets, robot)
            results.append({"file": str(path), "valid": True, "diagnostics": []})
        except UserError as exc:
            results.append({"file": str(path), "valid": False, "diagnostics": exc.diagnostics})
    bad = [r for r in results if not r["valid"]]
    if fmt == Format.json:
        payload = [{**r, "diagnostics": [d.to_dict() for d in r["diagnostics"]]} for r in results]
        print(json.dumps({"valid": not bad, "files": payload}, indent=2))
    else:
        for r in results:
            if r["diagnostics"]:
                print(format_diagnostics(r["diagnostics"]))
        count = sum(len(r["diagnostics"]) for r in results)
        summary = f"{len(files)} file(s) checked: " + (f"{len(bad)} invalid, {count} error(s)" if bad else "all valid")
        err.print(summary, markup=False, highlight=False)
    raise typer.Exit(1 if bad else 0)


@app.command()
def skills(
    fmt: Annotated[Format, typer.Option("--format", help="text or json")] = Format.text,
) -> None:
    """List every leaf a mission can use: arguments, units, blackboard keys and capabilities."""
    from ..engine.registry import describe, leaves

    entries = [describe(cls) for _, cls in sorted(leaves().items())]
    if fmt == Format.json:
        print(json.dumps(entries, indent=2, default=str))
        return
    for e in entries:
        table = Table(
            title=f"[bold]{e['name']}[/]  [dim]{e['category']}[/]",
            title_justify="left",
            caption=e["doc"].splitlines()[0] if e["doc"] else "",
            caption_justify="left",
            expand=False,
        )
        for col in ("argument", "type", "default", "unit", "description"):
            table.add_column(col)
        for a in e["args"]:
            default = "[red]required[/]" if a["required"] else repr(a["default"])
            desc = a["description"] + (f" {a['range']}" if a.get("range") else "")
            table.add_row(a["name"], a["type"], default, a["unit"] or "", desc)
        out.print(table)
        extra = []
        if e["reads"]:
            extra.append("reads " + ", ".join(f"{k}:{v}" for k, v in e["reads"].items()))
        if e["optional_reads"]:
            extra.append("reads if declared " + ", ".join(f"{k}:{v}" for k, v in e["optional_reads"].items()))
        if e["writes"]:
            extra.append("writes " + ", ".join(f"{k}:{v}" for k, v in e["writes"].items()))
        if e["capabilities"]:
            extra.append("needs " + ", ".join(e["capabilities"]))
        if extra:
            out.print("  " + "; ".join(extra), highlight=False)
        out.print()


@app.command()
def schema(
    output: Annotated[Path | None, typer.Option("-o", "--output", help="write the schema here")] = None,
) -> None:
    """Print (or write) the JSON Schema of mission files, for editors' YAML plugins."""
    from ..engine.schema import mission_schema

    text = json.dumps(mission_schema(), indent=2)
    if output is None:
        print(text)
    else:
        output.write_text(text + "\n", encoding="utf-8")
        err.print(f"wrote {output}", highlight=False)


@app.command()
def render(
    file: Annotated[Path, typer.Argument(help="mission file")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help=".txt .dot .svg .png or .pdf")] = None,
    overrides: SetOption = None,
) -> None:
    """Draw a mission's tree: unicode text, or DOT / SVG / PNG by the output's extension."""
    from ..engine.loader import load_mission, parse_overrides
    from .render import render as draw

    try:
        text = draw(load_mission(file, parse_overrides(overrides or [])), output)
    except UserError as exc:
        raise fail(exc) from None
    if text is not None:
        print(text)
    else:
        err.print(f"wrote {output}", highlight=False)


RunOption = Annotated[bool, typer.Option("--json", help="print the result as one JSON object")]


@app.command()
def run(
    mission: Annotated[Path | None, typer.Argument(help="mission file (default: the bundled primary mission)")] = None,
    start: Annotated[
        Path | None, typer.Option("--mission", help="the mission file to start from (same as MISSION)")
    ] = None,
    hal: Annotated[
        str,
        typer.Option(
            help="backend: sim (the simulated robot), serial:PORT?baud=N (the board, or the board emulator),"
            " or clock (built-in leaves only)"
        ),
    ] = "sim",
    map_file: Annotated[
        Path | None,
        typer.Option("--map", help="arena for --hal sim; the prior map for serial (default: the bundled one)"),
    ] = None,
    camera: Annotated[
        str | None,
        typer.Option(help="camera for --hal serial: opencv:INDEX, opencv:FILE, opencv:URL, openni2, trace:RUN.mcap"),
    ] = None,
    record_frames: Annotated[
        bool, typer.Option("--record-frames", help="record every camera frame losslessly (for an exact replay)")
    ] = False,
    faults: Annotated[str | None, typer.Option(help="sim faults, e.g. sonar_dropout=0.2,kidnap_at_s=120")] = None,
    realtime: Annotated[bool, typer.Option(help="pace the run to the wall clock")] = False,
    seed: Annotated[int, typer.Option(help="seed of every random number generator")] = 0,
    duration: Annotated[float | None, typer.Option(help="round length in seconds (default: the mission's)")] = None,
    rate: Annotated[float, typer.Option(help="tick rate in Hz")] = 10.0,
    trace: Annotated[Path | None, typer.Option(help="trace file (default: runs/MISSION-TIME.mcap)")] = None,
    no_trace: Annotated[bool, typer.Option("--no-trace", help="write no trace")] = False,
    as_json: RunOption = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="print no mission log lines")] = False,
    overrides: SetOption = None,
) -> None:
    """Run a mission. Exit 0 when it succeeded, 1 when not, 2 on bad input, 130/143 on a signal.

    On the simulated robot success is the challenge's: a standing tower of six blocks within 0.3 m
    of the construction site when the run ends. Elsewhere it is the mission's root succeeding."""
    _execute(
        start or mission,
        hal,
        map_file,
        faults,
        realtime,
        seed,
        duration,
        rate,
        trace,
        no_trace,
        as_json,
        quiet,
        overrides,
        camera,
        record_frames,
    )


@app.command()
def sim(
    mission: Annotated[Path | None, typer.Argument(help="mission file (default: the bundled primary mission)")] = None,
    map_file: Annotated[Path | None, typer.Option("--map", help="arena (default: the bundled one)")] = None,
    seed: Annotated[int, typer.Option(help="seed of every random number generator")] = 0,
    duration: Annotated[float | None, typer.Option(help="round length in seconds (default: the mission's)")] = None,
    faults: Annotated[str | None, typer.Option(help="faults, e.g. sonar_dropout=0.2,kidnap_at_s=120")] = None,
    trace: Annotated[Path | None, typer.Option(help="trace file (default: runs/MISSION-TIME.mcap)")] = None,
    no_trace: Annotated[bool, typer.Option("--no-trace", help="write no trace")] = False,
    realtime: Annotated[bool, typer.Option(help="pace the simulation to the wall clock")] = False,
    record_frames: Annotated[
        bool, typer.Option("--record-frames", help="record every camera frame losslessly (for an exact replay)")
    ] = False,
    as_json: RunOption = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="print no mission log lines")] = False,
    overrides: SetOption = None,
) -> None:
    """One full round in the headless simulation: blocks collected, towers and their distance from
    the site, time used, the fallback switch, localization error against the truth. Exit 0 when a
    standing tower of six stands within 0.3 m of the site, 1 when not, 2 on bad input."""
    _execute(
        mission,
        "sim",
        map_file,
        faults,
        realtime,
        seed,
        duration,
        10.0,
        trace,
        no_trace,
        as_json,
        quiet,
        overrides,
        None,
        record_frames,
    )


def _execute(
    mission,
    hal,
    map_file,
    faults,
    realtime,
    seed,
    duration,
    rate,
    trace,
    no_trace,
    as_json,
    quiet,
    overrides,
    camera=None,
    record_frames=False,
) -> None:
    from ..engine.loader import load_mission, parse_overrides
    from ..hal.freshness import HalFault
    from .rounds import FAULT_EXIT, play_round, record_connection_fault

    path = mission or bundled_mission("primary.yaml")
    prior = None
    trace_path = None
    map_label = str(map_file.resolve()) if map_file else "bundled:default"
    try:
        loaded = load_mission(path, parse_overrides(overrides or []))
        if not no_trace:
            trace_path = trace or Path("runs") / f"{loaded.name}-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
        if hal.startswith("serial:"):
            prior = _load_map_or_exit(map_file).prior()
        backend = make_backend(hal, loaded.robot, map_file, seed, faults, realtime, camera)
    except UserError as exc:
        raise fail(exc) from None
    except HalFault as exc:
        record_connection_fault(trace_path, loaded, seed, hal, map_label, rate, str(exc))
        _say_fault(str(exc), trace_path)
        raise typer.Exit(FAULT_EXIT) from None
    if not quiet:
        _setup_logging(False)
    try:
        summary, result = play_round(
            loaded,
            backend,
            seed,
            map_label,
            duration,
            rate,
            trace_path,
            hal,
            prior_map=prior,
            record_frames=record_frames,
        )
    finally:
        backend.close()  # the serial backend sends STOP and closes the port
    succeeded = bool(summary["success"])
    if as_json:
        print(json.dumps(summary))
    else:
        colour = "green" if succeeded else "red"
        out.print(
            f"[{colour}]{'success' if succeeded else 'no success'}[/] ({result.outcome}: {result.reason})",
            highlight=False,
        )
        out.print(
            f"  mission {result.mission}, {result.ticks} ticks, {result.time_s:.1f} s"
            + (f", switched to the fallback at {result.switched_at_s:.1f} s" if result.switched_at_s else ""),
            highlight=False,
        )
        for tower in summary.get("towers", []):
            out.print(
                f"  tower of {tower['blocks']} at ({tower['x']:.2f}, {tower['y']:.2f}), "
                f"{tower['distance_to_site_m']:.2f} m from the site",
                highlight=False,
            )
        if "blocks_collected" in summary:
            out.print(f"  blocks collected {summary['blocks_collected']}", highlight=False)
        if summary.get("localization_rmse_m") is not None:
            out.print(f"  localization error (RMS) {summary['localization_rmse_m'] * 100:.1f} cm", highlight=False)
        if trace_path:
            out.print(f"  trace {trace_path}", highlight=False)
    if result.outcome == "stopped" and result.reason in ("SIGINT", "SIGTERM"):
        raise typer.Exit(128 + getattr(signal, result.reason).value)
    if result.outcome == "fault":
        _say_fault(result.reason, trace_path)
        raise typer.Exit(FAULT_EXIT)
    raise typer.Exit(0 if succeeded else 1)


def _say_fault(reason: str, trace_path: Path | None) -> None:
    """The one line a fault ends a run with, on stderr."""
    where = f"; the trace {trace_path} records it" if trace_path else ""
    err.print(f"fault: {reason}. Every actuator was sent STOP{where}.", highlight=False, soft_wrap=True)


@app.command()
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

    names = [m.strip() for m in missions.split(",") if m.strip()]
    try:
        for name in names:  # bad input is reported before any run starts
            load_mission(batching.mission_path(name))
        for path in maps or []:
            load_map(path)
        Faults.parse(faults)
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
    failed = [r for r in rows if r.get("error")]
    for r in failed[:5]:
        err.print(f"  {r['mission']} on {r['map']} (seed {r['seed']}): {r['error']}", highlight=False)
    raise typer.Exit(1 if failed or len(rows) < len(jobs) else 0)


def _load_map_or_exit(file: Path | None, goal_is_site: bool = True):
    from ..maps.io import load_map

    try:
        arena, notes = load_map(file, goal_is_site)
    except UserError as exc:
        raise fail(exc) from None
    for note in notes:
        err.print(f"note: {note}", markup=False, highlight=False)
    return arena


@map_app.command("show")
def map_show(
    file: Annotated[
        Path | None, typer.Argument(help="map file: .yaml arena, .map lab maze or .txt challenge (default: bundled)")
    ] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="write a picture (.png, .svg, .pdf)")] = None,
    goal_is_site: Annotated[bool, typer.Option(help="legacy maps: the robot goal is the construction site")] = True,
) -> None:
    """Describe a map, or draw it: walls, hidden walls dashed, blocks in their colours, markers, start, site."""
    arena = _load_map_or_exit(file, goal_is_site)
    if output is not None:
        from ..maps.draw import draw_map

        draw_map(arena, output)
        err.print(f"wrote {output}", highlight=False)
        return
    b = arena.bounds
    out.print(
        f"[bold]{arena.name}[/]  {b.width:.2f} x {b.height:.2f} m  ({b.xmin:g}, {b.ymin:g}) to ({b.xmax:g}, {b.ymax:g})"
    )
    out.print(
        f"  {len(arena.obstacles)} obstacles, {len(arena.hidden_walls)} hidden walls, "
        f"{len(arena.blocks)} blocks, {len(arena.fiducials)} fiducials",
        highlight=False,
    )
    out.print(
        f"  start ({arena.start.x:.3f}, {arena.start.y:.3f}, {arena.start.theta:.2f} rad); sites "
        + ", ".join(f"({s.x:.3f}, {s.y:.3f})" for s in arena.sites),
        highlight=False,
    )


@map_app.command("convert")
def map_convert(
    file: Annotated[Path, typer.Argument(help="map file to convert")],
    output: Annotated[Path, typer.Option("-o", "--output", help="the YAML arena to write")],
    goal_is_site: Annotated[bool, typer.Option(help="legacy maps: the robot goal is the construction site")] = True,
) -> None:
    """Convert a map (either legacy format) to the YAML arena format."""
    from ..maps.arena_yaml import save_arena_yaml

    save_arena_yaml(_load_map_or_exit(file, goal_is_site), output)
    err.print(f"wrote {output}", highlight=False)


@map_app.command("generate")
def map_generate(
    seed: Annotated[int, typer.Option(help="the arena's seed: the same seed gives the same arena")] = 0,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="write the YAML here (default: print)")] = None,
) -> None:
    """Generate a random challenge-like arena, checked for reachability."""
    from ..maps.arena_yaml import arena_to_yaml
    from ..maps.generate import generate_arena

    text = arena_to_yaml(generate_arena(seed))
    if output is None:
        print(text, end="")
    else:
        output.write_text(text, encoding="utf-8")
        err.print(f"wrote {output}", highlight=False)


def main() -> None:
    try:
        app()
    except UserError as exc:
        print(format_diagnostics(exc.diagnostics), file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
