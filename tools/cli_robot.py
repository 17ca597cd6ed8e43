"""Commands for the real robot and its stand-in: `board-emulator`, `teleop`, `replay`, `calibrate`."""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import Annotated

import typer

from ..engine.errors import UserError, format_diagnostics


def _fail(exc: UserError) -> typer.Exit:
    print(format_diagnostics(exc.diagnostics), file=sys.stderr)
    return typer.Exit(2)


def board_emulator(
    map_file: Annotated[Path | None, typer.Option("--map", help="arena (default: the bundled one)")] = None,
    seed: Annotated[int, typer.Option(help="seed of the simulated world")] = 0,
    robot: Annotated[str, typer.Option(help="robot profile: a bundled name or a file")] = "rss2015",
    faults: Annotated[str | None, typer.Option(help="sim faults, e.g. sonar_dropout=0.2")] = None,
    link: Annotated[
        Path | None, typer.Option(help="keep a symlink to the pty here (it survives a simulated unplug)")
    ] = None,
    sensor_hz: Annotated[int, typer.Option(help="sensor reports per second", min=1, max=200)] = 20,
    duration: Annotated[float | None, typer.Option(help="stop after this many seconds")] = None,
) -> None:
    """Speak the board protocol on a pseudo-terminal, backed by the simulated robot, in real time.

    Prints the pty's path first; then every actuator change, the true pose each second, and the
    watchdog's stops. SIGUSR1 unplugs the board for a second; SIGINT or SIGTERM end it."""
    from ..hal.board_emulator import BoardEmulator
    from ..hal.profiles import load_profile
    from ..maps.io import load_map
    from ..sim.faults import Faults

    try:
        arena, _ = load_map(map_file)
        profile = load_profile(robot)
        parsed = Faults.parse(faults)
    except UserError as exc:
        raise _fail(exc) from None

    def log(line: str) -> None:
        print(line, flush=True)

    emulator = BoardEmulator(arena, profile, seed, parsed, sensor_hz=sensor_hz, link=link, log=log)
    signal.signal(signal.SIGINT, lambda *_: emulator.stop())
    signal.signal(signal.SIGTERM, lambda *_: emulator.stop())
    signal.signal(signal.SIGUSR1, lambda *_: emulator.unplug(1.0))
    emulator.serve(duration)


def replay(
    recording: Annotated[Path, typer.Argument(help="a trace recorded by shelterbot run or sim (.mcap)")],
    mission: Annotated[Path | None, typer.Argument(help="the mission to replay (default: the recorded one)")] = None,
    map_file: Annotated[Path | None, typer.Option("--map", help="the prior map (default: the recorded run's)")] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="the replay's own trace")] = None,
    blackboard: Annotated[bool, typer.Option(help="count different blackboard writes as divergence too")] = False,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override a mission parameter: name=value")] = None,
) -> None:
    """Run a mission against a recorded run's sensor data, open loop, and report the first tick where
    its decisions (node statuses, which nodes were ticked) differ from the recording. Exit 0 when
    they never do, 1 when they do, 2 on bad input."""
    import tempfile

    from rich.console import Console

    from ..engine.loader import load_mission, parse_overrides
    from ..engine.trace import read_trace
    from ..hal.replay import make_replay_hal
    from ..maps.io import load_map
    from .rounds import play_round
    from .trace_report import Timeline, first_divergence

    out = Console()
    if not recording.exists():
        raise _fail(UserError.single(str(recording), "file", "no such trace file"))
    data = read_trace(recording)
    meta = data.metadata
    try:
        path = mission or (Path(meta["mission"]) if meta.get("mission") else None)
        if path is None or not path.exists():
            raise UserError.single(
                str(recording), "no-mission", f"the recorded mission {path} is not here", "name the mission to replay"
            )
        loaded = load_mission(path, parse_overrides(set_ or []))
        label = meta.get("map", "")
        if map_file is None and label and label != "bundled:default" and not Path(label).exists():
            raise UserError.single(
                str(recording), "no-map", f"the recorded run's map '{label}' is not here", "give it with --map FILE"
            )
        chosen = map_file or (Path(label) if label and label != "bundled:default" else None)
        arena, _ = load_map(chosen)
        hal = make_replay_hal(data, loaded.robot)
    except UserError as exc:
        raise _fail(exc) from None
    recorded = Timeline.of(data)
    seed = int(meta.get("seed", 0))
    rate = float(meta.get("rate_hz", 10.0))
    duration = recorded.last_tick / rate  # as many ticks as the recording
    trace = output or Path(tempfile.mkdtemp(prefix="replay-")) / "replay.mcap"
    _, result = play_round(
        loaded, hal, seed, str(chosen or "bundled:default"), duration, rate, trace, "replay", prior_map=arena.prior()
    )
    found = first_divergence(data, read_trace(trace), blackboard=blackboard)
    out.print(f"replayed {result.ticks} ticks of {recording} (seed {seed}); trace {trace}", highlight=False)
    if found is None:
        out.print("[green]no divergence[/]: every decision matches the recording")
        return
    out.print(f"[red]diverges at tick {found.tick}[/] ({found.what}):", highlight=False)
    for line in found.details[:20]:
        out.print(f"  {line}", highlight=False, markup=False)
    raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.command("board-emulator")(board_emulator)
    app.command("replay")(replay)
