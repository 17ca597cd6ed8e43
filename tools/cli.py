"""The `shelterbot` command line: the app, and the command modules that register on it."""

from __future__ import annotations

import sys

import typer

from ..common.errors import UserError, format_diagnostics
from . import cli_batch, cli_maps, cli_missions, cli_robot, cli_ros2, cli_run, cli_vision
from .cli_trace import trace_app

app = typer.Typer(
    name="shelterbot",
    help="Behaviour-tree mission engine for the shelter-building robot.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
for _commands in (cli_missions, cli_run, cli_batch, cli_robot, cli_ros2, cli_vision):
    _commands.register(app)
app.add_typer(trace_app, name="trace")
cli_maps.register(app)


def main() -> None:
    """Run the command line: exit 2 with located errors for bad input, 3 with a crash report for a bug."""
    try:
        app()
    except UserError as exc:
        print(format_diagnostics(exc.diagnostics), file=sys.stderr)
        sys.exit(2)
    except Exception as exc:  # a bug in shelterbot, not in the user's input: say so and keep the details
        from .crash_report import write_crash_report

        report = write_crash_report(exc)
        print(
            f"shelterbot: internal error ({type(exc).__name__}: {exc}).\n"
            f"This is a bug in shelterbot, not in your files. The details are in {report}: please report it.",
            file=sys.stderr,
        )
        sys.exit(3)


if __name__ == "__main__":
    main()
