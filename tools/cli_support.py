"""What every `shelterbot` command shares: one way to report a user's mistake, one way to build
the HAL backend named on the command line."""

from __future__ import annotations

import sys
from enum import StrEnum
from importlib import resources
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from ..common.errors import UserError, format_diagnostics

ForceOption = Annotated[bool, typer.Option("--force", help="replace an existing file that shelterbot did not write")]


def fail(exc: UserError, code: int = 2) -> typer.Exit:
    """Print the diagnostics (file, line, column, what to do) and return the exit to raise."""
    print(format_diagnostics(exc.diagnostics), file=sys.stderr)
    return typer.Exit(code)


def make_backend(
    name: str,
    profile: Any,
    map_file: Path | None = None,
    seed: int = 0,
    faults: str | None = None,
    realtime: bool = False,
    camera: str | None = None,
) -> Any:
    """The HAL backend `name` (clock, sim, serial:PORT?...) for a robot profile."""
    from ..hal.base import clock_only_hal

    if name == "clock":
        return clock_only_hal(realtime)
    if name == "ros2" or name.startswith("ros2:"):
        from ..hal.ros2_backend import make_ros2_hal

        return make_ros2_hal(name, profile)
    if name.startswith("serial:"):
        from ..hal.cameras import open_camera
        from ..hal.serial_backend import make_serial_hal

        return make_serial_hal(name, profile, open_camera(camera, profile) if camera else None)
    if name == "sim":
        from ..hal.sim import make_sim_hal
        from ..maps.io import load_map
        from ..sim.faults import Faults

        arena, _ = load_map(map_file)
        backend = make_sim_hal(arena, profile, seed, Faults.parse(faults))
        if realtime:
            backend.clock.pace_to_wall()
        return backend
    raise UserError.single(
        "--hal",
        "bad-hal",
        f"unknown HAL backend '{name}'",
        "available: sim, serial:PORT?baud=N, ros2[:NAMESPACE], clock",
    )


out = Console()


err = Console(stderr=True, soft_wrap=True)  # a file name in a message is never cut in two


class Format(StrEnum):
    text = "text"
    json = "json"


def bundled_mission(name: str) -> Path:
    return Path(str(resources.files("shelterbot.missions").joinpath(name)))


def setup_logging(verbose: bool) -> None:
    import logging

    from rich.logging import RichHandler

    handler = RichHandler(console=err, show_time=False, show_path=False, markup=False)
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO, handlers=[handler], format="%(message)s")


SetOption = Annotated[
    list[str] | None,
    typer.Option("--set", help="override a mission parameter: name=value", metavar="NAME=VALUE"),
]


def load_map_or_exit(file: Path | None, goal_is_site: bool = True):
    from ..maps.io import load_map

    try:
        arena, notes = load_map(file, goal_is_site)
    except UserError as exc:
        raise fail(exc) from None
    for note in notes:
        err.print(f"note: {note}", markup=False, highlight=False)
    return arena
