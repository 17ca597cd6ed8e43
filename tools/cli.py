"""The `shelterbot` command line: the app, and the command modules that register on it."""

from __future__ import annotations

import copy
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


@app.callback()
def _root() -> None:
    """The app stays a group of commands even when `_app_for` keeps only one."""


def _command_name(info: typer.models.CommandInfo) -> str:
    return info.name or typer.main.get_command_name(info.callback.__name__)


def _app_for(argv: list[str], whole: typer.Typer) -> typer.Typer:
    """A copy of `whole` holding only the command or group (and its command) that `argv` names:
    typer builds every registered command's parser on each call (0.1-0.2 s here). A name it does not
    know, or none, keeps them all, for the full help and click's own error."""
    names = [a for a in argv if not a.startswith("-")]
    if not names:
        return whole
    commands = [c for c in whole.registered_commands if _command_name(c) == names[0]]
    groups = [g for g in whole.registered_groups if g.name == names[0]]
    if not commands and not groups:
        return whole
    narrowed = copy.copy(whole)
    narrowed.registered_commands, narrowed.registered_groups = commands, groups
    if groups and len(names) > 1:
        group = copy.copy(groups[0])
        group.typer_instance = _app_for(names[1:], groups[0].typer_instance)
        narrowed.registered_groups = [group]
    return narrowed


def main() -> None:
    """Run the command line: exit 2 with located errors for bad input, 3 with a crash report for a bug."""
    try:
        _app_for(sys.argv[1:], app)()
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
