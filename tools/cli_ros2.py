"""`shelterbot ros2-sim`: the simulated robot served on ROS 2 topics, for `run --hal ros2`."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Annotated

import typer

from ..common.errors import UserError
from .cli_support import fail


def ros2_sim(
    map_file: Annotated[Path | None, typer.Option("--map", help="arena (default: the bundled one)")] = None,
    seed: Annotated[int, typer.Option(help="seed of the simulated world")] = 0,
    robot: Annotated[str, typer.Option(help="robot profile: a bundled name or a file")] = "rss2015",
    faults: Annotated[str | None, typer.Option(help="sim faults, e.g. sonar_dropout=0.2")] = None,
    namespace: Annotated[str, typer.Option(help="the robot's ROS 2 namespace, e.g. /robot1")] = "",
    sim_time: Annotated[bool, typer.Option("--sim-time", help="publish /clock from the simulated world")] = False,
    duration: Annotated[float | None, typer.Option(help="stop after this many seconds", min=0)] = None,
) -> None:
    """Serve the simulated robot as a ROS 2 robot in real time: odometry, sonars (Range), bumpers,
    camera and depth images, arm and hopper states; it obeys cmd_vel and the arm and hopper commands.
    Topics follow the robot profile's `ros2` section. SIGINT or SIGTERM end it."""
    from ..hal.profiles import load_profile
    from ..hal.ros2_backend import parse_namespace
    from ..hal.ros2_sim import Ros2SimRobot
    from ..maps.io import load_map
    from ..sim.faults import Faults

    try:
        arena, _ = load_map(map_file)
        profile = load_profile(robot)
        ns = parse_namespace(f"ros2:{namespace}") if namespace else ""
        served = Ros2SimRobot(
            arena, profile, seed, Faults.parse(faults), ns, sim_time, log=lambda s: print(s, flush=True)
        )
    except UserError as exc:
        raise fail(exc) from None
    signal.signal(signal.SIGINT, lambda *_: served.stop())
    signal.signal(signal.SIGTERM, lambda *_: served.stop())
    served.serve(duration)


def register(app: typer.Typer) -> None:
    app.command("ros2-sim")(ros2_sim)
