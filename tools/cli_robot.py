"""Commands for the real robot and its stand-in: `board-emulator`, `teleop`, `replay`, `calibrate`."""

from __future__ import annotations

import math
import signal
from pathlib import Path
from typing import Annotated

import typer

from ..common.errors import COMMAND_LINE, UserError
from .cli_support import ForceOption, fail, make_backend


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
    camera_port: Annotated[
        int | None, typer.Option(help="serve the camera as MJPEG over HTTP on this port (0: any free one)")
    ] = None,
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
        raise fail(exc) from None

    def log(line: str) -> None:
        print(line, flush=True)

    emulator = BoardEmulator(
        arena, profile, seed, parsed, sensor_hz=sensor_hz, link=link, log=log, camera_port=camera_port
    )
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
    force: ForceOption = False,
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
    from .cli_trace import print_divergence
    from .outputs import claim_output
    from .rounds import play_round
    from .trace_report import Timeline, first_divergence

    out = Console()
    try:
        if output is not None:
            claim_output(output, "-o", [recording, *([mission] if mission else [])], force)
        data = read_trace(recording)
    except UserError as exc:
        raise fail(exc) from None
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
        raise fail(exc) from None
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
    print_divergence(found, "the replay diverges", "the recording", "the replay")
    raise typer.Exit(1)


def teleop(
    hal: Annotated[str, typer.Option(help="sim, or serial:PORT?baud=N (the board or the board emulator)")] = "sim",
    map_file: Annotated[Path | None, typer.Option("--map", help="the prior map (default: the bundled one)")] = None,
    robot: Annotated[str, typer.Option(help="robot profile: a bundled name or a file")] = "rss2015",
    seed: Annotated[int, typer.Option(help="seed of the filter (and of the simulated world)")] = 0,
    start: Annotated[
        str | None,
        typer.Option(
            help="where the robot stands: X,Y,THETA (m, m, rad); default: the map's start in the sim, "
            "unknown on a real robot (localized over the whole map)"
        ),
    ] = None,
) -> None:
    """Drive from the keyboard: w/s forward/back, a/d turn, space stop, +/- speed, q quit. Prints the
    odometry and the localization pose while driving (and when the estimate moves)."""
    from ..hal.profiles import load_profile
    from ..maps.io import load_map
    from . import teleop as teleop_tool

    try:
        arena, _ = load_map(map_file)
        profile = load_profile(robot)
        pose = _pose_option(start) if start else None
        if pose is None and hal == "sim":
            pose = (arena.start.x, arena.start.y, arena.start.theta)  # the simulated robot starts there
        backend = make_backend(hal, profile, map_file, seed, realtime=True)
    except UserError as exc:
        raise fail(exc) from None
    try:
        teleop_tool.main(backend, profile, arena.prior(), seed, start=pose)
    finally:
        backend.close()


def _pose_option(text: str) -> tuple[float, float, float]:
    try:
        x, y, theta = (float(v) for v in text.split(","))
    except ValueError:
        raise UserError.single(
            COMMAND_LINE, "bad-option", f"--start {text!r}: not X,Y,THETA", "e.g. --start 2.77,0.84,1.57"
        ) from None
    if not all(math.isfinite(v) for v in (x, y, theta)):
        raise UserError.single(COMMAND_LINE, "bad-option", f"--start {text!r}: give finite numbers")
    return x, y, theta


calibrate_app = typer.Typer(
    help="The document's calibration procedures, written into a robot profile.", no_args_is_help=True
)
ProfileOption = Annotated[
    Path, typer.Option("--profile", help="the profile file to write (made from --robot when it is not there yet)")
]
RobotOption = Annotated[str, typer.Option(help="the bundled profile to start from")]


def _start_profile(profile_file: Path, robot: str):
    from ..hal.profiles import load_profile

    return load_profile(str(profile_file) if profile_file.exists() else robot)


def _calibrate_on_robot(profile_file: Path, robot: str, hal: str, map_file: Path | None, seed: int, procedure) -> None:
    """Run `procedure(backend, profile) -> profile` on the robot named by `hal`, then write the profile."""
    from .calibrate import save_profile

    try:
        profile = _start_profile(profile_file, robot)
        backend = make_backend(hal, profile, map_file, seed, realtime=True)
        try:
            profile = procedure(backend, profile)
        finally:
            backend.close()
        save_profile(profile, profile_file)
    except UserError as exc:
        raise fail(exc) from None
    _say(f"wrote {profile_file}")


def _ask(prompt: str) -> str:
    try:
        return input(prompt)
    except EOFError:
        return ""


def _say(line: str) -> None:
    print(line, flush=True)


@calibrate_app.command("sonar")
def calibrate_sonar_command(
    profile_file: ProfileOption,
    robot: RobotOption = "rss2015",
    hal: Annotated[str, typer.Option(help="sim, or serial:PORT?baud=N")] = "sim",
    map_file: Annotated[Path | None, typer.Option("--map", help="arena for --hal sim")] = None,
    sonars: Annotated[str, typer.Option(help="comma-separated sonars facing the wall")] = "left_front,left_rear",
    samples: Annotated[int, typer.Option(help="readings per distance", min=3)] = 15,
    drive_step: Annotated[
        float | None, typer.Option(help="back off this far (m) after each distance, instead of moving it by hand")
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the simulated world")] = 0,
) -> None:
    """Prompt for measured distances to a wall, fit the sonar conversion and the outlier range."""
    from .calibrate import calibrate_sonar

    names = tuple(n.strip() for n in sonars.split(",") if n.strip())
    _calibrate_on_robot(
        profile_file,
        robot,
        hal,
        map_file,
        seed,
        lambda backend, profile: calibrate_sonar(backend, profile, _ask, _say, names, samples, drive_step),
    )


@calibrate_app.command("vision")
def calibrate_vision_command(
    profile_file: ProfileOption,
    robot: RobotOption = "rss2015",
    images: Annotated[
        Path | None,
        typer.Option(help="a folder of frames: NAME.png with masks NAME.COLOUR.png, or a truth.json of boxes"),
    ] = None,
    camera: Annotated[str | None, typer.Option(help="for the live tuner: opencv:INDEX, opencv:URL, ...")] = None,
    colour: Annotated[str, typer.Option(help="for the live tuner: the colour to tune")] = "red",
) -> None:
    """HSV thresholds per colour: from a folder of frames with masks, or live with trackbars."""
    from .calibrate import save_profile
    from .calibrate_vision import calibrate_vision_from_samples, live_vision_tuner, load_samples

    try:
        profile = _start_profile(profile_file, robot)
        if profile.vision is None:
            raise UserError.single(str(profile_file), "no-vision", f"robot profile {profile.name} has no vision")
        if images is not None:
            profile = calibrate_vision_from_samples(profile, load_samples(images, profile), _say)
        elif camera is not None:
            from ..hal.cameras import open_camera

            device = open_camera(camera, profile)
            try:
                profile = live_vision_tuner(profile, device, colour, _say)
            finally:
                getattr(device, "close", lambda: None)()
        else:
            raise UserError.single("calibrate vision", "no-source", "give --images FOLDER or --camera SPEC")
        save_profile(profile, profile_file)
    except UserError as exc:
        raise fail(exc) from None
    _say(f"wrote {profile_file}")


@calibrate_app.command("servo")
def calibrate_servo_command(
    profile_file: ProfileOption,
    robot: RobotOption = "rss2015",
    joint: Annotated[str, typer.Option(help="shoulder or elbow")] = "shoulder",
    pulses: Annotated[str, typer.Option(help="comma-separated pulses to measure at (us)")] = "600,1000,1400,1800,2200",
    hal: Annotated[str, typer.Option(help="sim, or serial:PORT?baud=N")] = "sim",
    settle: Annotated[float, typer.Option(help="seconds to let the servo get there", min=0)] = 1.5,
) -> None:
    """Send the joint to a series of pulses and prompt for the measured angle at each: the pulse/angle table."""
    from .calibrate import calibrate_servo

    try:
        steps = tuple(int(p) for p in pulses.split(",") if p.strip())
    except ValueError:
        raise fail(UserError.single("--pulses", "bad-pulses", f"'{pulses}' is not a list of pulses")) from None
    _calibrate_on_robot(
        profile_file,
        robot,
        hal,
        None,
        0,
        lambda backend, profile: calibrate_servo(backend, profile, _ask, _say, joint, steps, settle),
    )


def register(app: typer.Typer) -> None:
    app.command("board-emulator")(board_emulator)
    app.command("replay")(replay)
    app.command("teleop")(teleop)
    app.add_typer(calibrate_app, name="calibrate")
