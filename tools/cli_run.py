"""`shelterbot run` and `shelterbot sim`: one round of a mission on a HAL backend."""

from __future__ import annotations

import contextlib
import json
import math
import shlex
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from ..common.errors import COMMAND_LINE, Diagnostic, Location, UserError
from .cli_support import (
    ForceOption,
    SetOption,
    bundled_mission,
    err,
    fail,
    load_map_or_exit,
    make_backend,
    out,
    setup_logging,
)

RunOption = Annotated[bool, typer.Option("--json", help="print the result as one JSON object")]


def run(
    mission: Annotated[Path | None, typer.Argument(help="mission file (default: the bundled primary mission)")] = None,
    start: Annotated[
        Path | None, typer.Option("--mission", help="the mission file to start from (same as MISSION)")
    ] = None,
    hal: Annotated[
        str,
        typer.Option(
            help="backend: sim (the simulated robot), serial:PORT?baud=N (the board, or the board emulator),"
            " ros2[:NAMESPACE] (a ROS 2 robot, or `shelterbot ros2-sim`), or clock (built-in leaves only)"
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
    live: Annotated[
        str | None,
        typer.Option(help="serve the run live to Foxglove or `trace view --live` on [HOST:]PORT (host 127.0.0.1)"),
    ] = None,
    watch: Annotated[
        bool, typer.Option("--watch", help="reload the mission when its file or an include is saved")
    ] = False,
    as_json: RunOption = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="print no mission log lines")] = False,
    overrides: SetOption = None,
    force: ForceOption = False,
) -> None:
    """Run a mission. Exit 0 when it succeeded, 1 when not, 2 on bad input, 130/143 on a signal.

    On the simulated robot success is the challenge's: a standing tower of six blocks within 0.3 m
    of the construction site when the run ends. Elsewhere it is the mission's root succeeding."""
    execute(
        RunOptions(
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
            overrides or [],
            camera,
            record_frames,
            force,
            live,
            watch,
        )
    )


def sim(
    mission: Annotated[Path | None, typer.Argument(help="mission file (default: the bundled primary mission)")] = None,
    map_file: Annotated[Path | None, typer.Option("--map", help="arena (default: the bundled one)")] = None,
    seed: Annotated[int, typer.Option(help="seed of every random number generator")] = 0,
    duration: Annotated[float | None, typer.Option(help="round length in seconds (default: the mission's)")] = None,
    faults: Annotated[str | None, typer.Option(help="faults, e.g. sonar_dropout=0.2,kidnap_at_s=120")] = None,
    trace: Annotated[Path | None, typer.Option(help="trace file (default: runs/MISSION-TIME.mcap)")] = None,
    no_trace: Annotated[bool, typer.Option("--no-trace", help="write no trace")] = False,
    live: Annotated[
        str | None,
        typer.Option(help="serve the run live to Foxglove or `trace view --live` on [HOST:]PORT (host 127.0.0.1)"),
    ] = None,
    realtime: Annotated[bool, typer.Option(help="pace the simulation to the wall clock")] = False,
    record_frames: Annotated[
        bool, typer.Option("--record-frames", help="record every camera frame losslessly (for an exact replay)")
    ] = False,
    watch: Annotated[
        bool, typer.Option("--watch", help="reload the mission when its file or an include is saved")
    ] = False,
    as_json: RunOption = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="print no mission log lines")] = False,
    overrides: SetOption = None,
    force: ForceOption = False,
) -> None:
    """One full round in the headless simulation: blocks collected, towers and their distance from
    the site, time used, the fallback switch, localization error against the truth. Exit 0 when a
    standing tower of six stands within 0.3 m of the site, 1 when not, 2 on bad input."""
    execute(
        RunOptions(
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
            overrides or [],
            None,
            record_frames,
            force,
            live,
            watch,
        )
    )


@dataclass(frozen=True)
class RunOptions:
    """What `run` and `sim` were asked for: the mission, the backend and how to run and report it."""

    mission: Path | None
    hal: str
    map_file: Path | None
    faults: str | None
    realtime: bool
    seed: int
    duration: float | None
    rate: float
    trace: Path | None
    no_trace: bool
    as_json: bool
    quiet: bool
    overrides: list[str]
    camera: str | None = None
    record_frames: bool = False
    force: bool = False
    live: str | None = None
    watch: bool = False


def check_numbers(o: RunOptions) -> None:
    """Refuse a round length, tick rate or seed that no round can have (exit 2 before anything runs)."""
    problems = []
    if o.duration is not None and not (math.isfinite(o.duration) and 0 < o.duration <= 86400):
        problems.append(f"--duration {o.duration}: a round lasts more than 0 s and at most a day (86400 s)")
    if not (math.isfinite(o.rate) and 0.1 <= o.rate <= 1000):
        problems.append(f"--rate {o.rate}: the tick rate is from 0.1 to 1000 Hz")
    if not 0 <= o.seed < 2**63:
        problems.append(f"--seed {o.seed}: a seed is from 0 to 2^63 - 1")
    if problems:
        raise UserError([Diagnostic(Location(COMMAND_LINE, 1, 1), "bad-option", p) for p in problems])
    if o.live is not None:
        from ..engine.live import parse_address

        parse_address(o.live)


def execute(o: RunOptions) -> None:
    """Load, connect, play one round, print its summary, and exit with the run's code."""
    from ..engine.device_check import check_devices
    from ..engine.live import LiveServer, parse_address
    from ..engine.loader import load_mission, parse_overrides
    from ..hal.freshness import HalFault
    from .outputs import claim_output
    from .rounds import FAULT_EXIT, play_round, record_connection_fault

    path = o.mission or bundled_mission("primary.yaml")
    try:
        check_numbers(o)
    except UserError as exc:
        raise fail(exc) from None
    prior = None
    trace_path = None
    map_label = str(o.map_file.resolve()) if o.map_file else "bundled:default"
    try:
        loaded = load_mission(path, parse_overrides(o.overrides or []))
        if not o.no_trace:
            trace_path = o.trace or Path("runs") / f"{loaded.name}-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
            if o.trace is None:
                trace_path.parent.mkdir(parents=True, exist_ok=True)
            inputs = [Path(f) for f in loaded.files] + [path] + ([o.map_file] if o.map_file else [])
            claim_output(trace_path, "--trace", inputs, o.force)
        if o.hal.startswith(("serial:", "ros2")):
            prior = load_map_or_exit(o.map_file).prior()
            from .warm_up import warm_up

            warm_up(prior, loaded.robot)  # no compile stalls a tick on the robot
        backend = make_backend(o.hal, loaded.robot, o.map_file, o.seed, o.faults, o.realtime, o.camera)
        try:
            check_devices(loaded, set(backend.devices), o.hal.split("?")[0])
        except UserError:
            backend.close()  # nothing ran; the serial backend still sends STOP
            raise
    except UserError as exc:
        raise fail(exc) from None
    except HalFault as exc:
        record_connection_fault(trace_path, loaded, o.seed, o.hal, map_label, o.rate, str(exc))
        _say_fault(str(exc), trace_path)
        raise typer.Exit(FAULT_EXIT) from None
    if not o.quiet:
        setup_logging(False)
    live = watcher = None
    if o.watch:
        from ..engine.reload import MissionWatcher

        watcher = MissionWatcher(path, loaded, parse_overrides(o.overrides or []))
        err.print(f"watching {len(watcher.files)} mission file(s): a saved edit replaces the tree", highlight=False)
    try:
        if o.live is not None:
            live = LiveServer(parse_address(o.live))
            err.print(f"live: {live.address.url()} (Foxglove, or `shelterbot trace view --live`)", highlight=False)
        progress = None
        if err.is_terminal and not o.as_json:
            from .run_progress import RoundProgress

            progress = RoundProgress(err, o.duration if o.duration is not None else loaded.round.duration_s)
        with progress if progress is not None else contextlib.nullcontext():
            summary, result = play_round(
                loaded,
                backend,
                o.seed,
                map_label,
                o.duration,
                o.rate,
                trace_path,
                o.hal,
                prior_map=prior,
                record_frames=o.record_frames,
                live=live,
                watcher=watcher,
                observer=progress.tick if progress is not None else None,
            )
    except UserError as exc:
        raise fail(exc) from None
    finally:
        backend.close()  # the serial backend sends STOP and closes the port
        if live is not None:
            live.close()
    succeeded = bool(summary["success"])
    if o.as_json:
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
            out.print(f"  trace {trace_path}", highlight=False, soft_wrap=True)
            look = f"  look at it: shelterbot trace view {shlex.quote(str(trace_path))} --open"
            out.print(look, highlight=False, soft_wrap=True, markup=False)
    if result.outcome == "stopped" and result.reason in ("SIGINT", "SIGTERM"):
        raise typer.Exit(128 + getattr(signal, result.reason).value)
    if result.outcome == "fault":
        _say_fault(result.reason, trace_path)
        raise typer.Exit(FAULT_EXIT)
    raise typer.Exit(0 if succeeded else 1)


def _say_fault(reason: str, trace_path: Path | None) -> None:
    """The one line a fault ends a run with, on stderr."""
    where = f"; the trace {trace_path} records it" if trace_path else ""
    err.print(f"fault: {reason}. Every actuator was sent STOP{where}.", highlight=False)


def register(app: typer.Typer) -> None:
    app.command()(run)
    app.command()(sim)
