"""`shelterbot trace ...`: read run traces (MCAP) in the terminal, as an HTML page or an animation."""

from __future__ import annotations

import json
import sys
import webbrowser
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table
from rich.tree import Tree

from ..common.errors import UserError
from .cli_support import ForceOption, err, fail

trace_app = typer.Typer(help="Read run traces (MCAP).", no_args_is_help=True)
out = Console(width=None if sys.stdout.isatty() else 240)  # piped output is not cut at 80 columns

TraceFile = Annotated[Path, typer.Argument(help="trace file (.mcap)")]
_STYLE = {"success": "green", "failure": "red", "running": "yellow", "not ticked": "dim", "invalid": "dim"}


def _claim(output: Path, option: str, inputs: list[Path], force: bool) -> None:
    from .outputs import claim_output

    try:
        claim_output(output, option, inputs, force)
    except UserError as exc:
        raise fail(exc) from None


def _read(file: Path):
    from ..engine.trace import read_trace

    try:
        data = read_trace(file)
    except UserError as exc:
        raise fail(exc) from None
    if not data.trees():
        raise fail(
            UserError.single(
                str(file), "not-a-trace", "this file holds no shelterbot tree", "give a trace written by shelterbot run"
            )
        )
    if not data.complete:
        err.print(f"[yellow]note: {file} was not closed properly (the run was killed?); read up to its last record[/]")
    return data


@trace_app.command("info")
def trace_info(file: TraceFile) -> None:
    """Summarise a trace: channels, ticks, events; says whether the file was closed properly."""
    from ..engine.trace import TOPIC_STATUS

    data = _read(file)
    table = Table("channel", "schema", "messages")
    for topic, msgs in sorted(data.messages.items()):
        table.add_row(topic, data.schemas.get(topic, ""), str(len(msgs)))
    out.print(table)
    ticks = [m["tick"] for _, m in data.topic(TOPIC_STATUS)]
    out.print(f"ticks recorded up to {max(ticks) if ticks else 0}", highlight=False)
    for e in data.events():
        detail = json.dumps({k: v for k, v in e.items() if k not in ("tick", "event")})
        out.print(f"  tick {e['tick']}: {e['event']} {detail}", highlight=False, markup=False)


@trace_app.command("show")
def trace_show(
    file: TraceFile,
    tick: Annotated[int | None, typer.Option(help="the tick to show (default: the last the tree ran)")] = None,
) -> None:
    """The tree at a tick: each node's status, or 'not ticked', and the blackboard then."""
    from .trace_report import Timeline

    timeline = Timeline.of(_read(file))
    at = timeline.last_ticked() if tick is None else tick
    if not 0 <= at <= timeline.last_tick:
        raise typer.BadParameter(f"the trace has ticks 0 to {timeline.last_tick}", param_hint="--tick")
    state = timeline.at(at)
    if state is None:
        out.print(f"nothing recorded by tick {at}")
        return
    nodes = state.tree["nodes"]
    out.print(f"[bold]{state.tree.get('mission', '?')}[/] at tick {at} ({timeline.time_of(at):.1f} s)")
    branches: dict[int, Tree] = {}
    root = None
    for node in nodes:
        i = node["id"]
        status = state.status[i] if i in state.ticked or not state.ticked else "not ticked"
        if status == "invalid":
            status = "not ticked"
        kind = "" if node["kind"] == node["name"] else f"{node['kind']} · "
        where = f"{Path(node['file']).name}:{node['line']}"
        label = f"[{_STYLE[status]}]{node['name']}[/] [dim]{kind}{status} · {where}[/]"
        if node["parent"] < 0 or node["parent"] not in branches:
            root = branches[i] = Tree(label)
        else:
            branches[i] = branches[node["parent"]].add(label)
    if root is not None:
        out.print(root)
    board = timeline.blackboard_at(at)
    if board:
        table = Table("key", "value", title="blackboard")
        for key in sorted(board):
            text = json.dumps(board[key])
            table.add_row(key, text if len(text) < 100 else text[:99] + "…")
        out.print(table)


@trace_app.command("stats")
def trace_stats(
    file: TraceFile,
    as_json: Annotated[bool, typer.Option("--json", help="print JSON instead of a table")] = False,
) -> None:
    """Per node: ticks that returned success / failure / running and the time spent running; nodes
    never ticked are listed apart (branch coverage)."""
    from .trace_report import Timeline, node_stats

    timeline = Timeline.of(_read(file))
    rows = node_stats(timeline)
    never = [r for r in rows if r.ticked == 0]
    if as_json:
        print(
            json.dumps(
                {
                    "nodes": [
                        {
                            **{k: r.node[k] for k in ("id", "name", "kind", "file", "line")},
                            "tree": r.tree,
                            **r.ticks,
                            "running_s": round(r.running_s, 3),
                        }
                        for r in rows
                    ],
                    "never_ticked": [r.node["name"] for r in never],
                    "coverage": round(1 - len(never) / max(len(rows), 1), 4),
                }
            )
        )
        return
    table = Table("tree", "node", "kind", "line", "success", "failure", "running", "running s", title=str(file))
    for r in rows:
        if r.ticked:
            table.add_row(
                str(r.tree), r.node["name"], r.node["kind"], str(r.node["line"]),
                str(r.ticks["success"]), str(r.ticks["failure"]), str(r.ticks["running"]), f"{r.running_s:.1f}",
            )  # fmt: skip
    out.print(table)
    covered = len(rows) - len(never)
    out.print(f"{covered} of {len(rows)} nodes ticked ({covered / max(len(rows), 1):.0%})", highlight=False)
    if never:
        out.print("never ticked:", highlight=False)
        for r in never:
            where = f"{Path(r.node['file']).name}:{r.node['line']}"
            out.print(f"  {r.node['name']} ({r.node['kind']}, {where})", highlight=False, markup=False)


@trace_app.command("diff")
def trace_diff(
    a: Annotated[Path, typer.Argument(help="the first trace")],
    b: Annotated[Path, typer.Argument(help="the second trace")],
    blackboard: Annotated[bool, typer.Option(help="compare blackboard writes too")] = True,
    names: Annotated[
        bool, typer.Option(help="compare node names too (--no-names: a refactor that renamed nodes still agrees)")
    ] = True,
    behaviour: Annotated[
        bool,
        typer.Option(
            "--behaviour", help="compare only what the runs did (blackboard, true pose, commands), not the trees"
        ),
    ] = False,
) -> None:
    """The first tick where two runs diverge, and how. Exit status 1 when they do."""
    from .trace_report import first_behaviour_difference, first_divergence

    if behaviour:
        found = first_behaviour_difference(_read(a), _read(b))
        if found is None:
            out.print("the two runs behave the same: blackboard, true pose and every command agree")
            return
    else:
        found = first_divergence(_read(a), _read(b), blackboard=blackboard, names=names)
    if found is None:
        out.print("the two runs agree at every tick")
        return
    print_divergence(found, "the runs diverge", a.name, b.name)
    raise typer.Exit(1)


def print_divergence(found, heading: str, first: str, second: str) -> None:
    """Where and how two runs part (`trace diff`, `replay`): the tick, which side each value is
    from, then up to 20 differences."""
    out.print(f"{heading} at tick {found.tick} ({found.what}); each line: {first} against {second}:", highlight=False)
    for line in found.details[:20]:
        out.print(f"  {line}", highlight=False, markup=False)


@trace_app.command("view")
def trace_view(
    file: Annotated[Path | None, typer.Argument(help="trace file (.mcap); none with --live")] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="the page (default: beside the trace)")] = None,
    open_: Annotated[bool, typer.Option("--open", help="open the page in a browser")] = False,
    live: Annotated[
        str | None, typer.Option(help="watch a running round instead: the address `--live` printed, ws://HOST:PORT")
    ] = None,
    port: Annotated[int, typer.Option(help="with --live: the page's port on 127.0.0.1 (0: any free one)")] = 0,
    force: ForceOption = False,
) -> None:
    """Write one self-contained HTML page of the run: timeline, tree, map, camera, blackboard, plots.
    With --live, serve the same page fed by a running round until Ctrl-C."""
    from .viewer import write_page

    if live is not None:
        _view_live(live, port, open_)
        return
    if file is None:
        raise typer.BadParameter("give a trace file, or --live ws://HOST:PORT", param_hint="FILE")
    target = output or file.with_suffix(".html")
    _claim(target, "-o", [file], force)
    page = write_page(_read(file), target)
    out.print(f"wrote {page} ({page.stat().st_size / 1e6:.1f} MB)", highlight=False)
    if open_:
        _open_in_browser(page.resolve().as_uri())


def _open_in_browser(url: str) -> None:
    """Open `url` in the user's browser, or say that there is none and where the page is."""
    try:
        opened = webbrowser.open(url)
    except webbrowser.Error:
        opened = False
    if not opened:
        err.print(f"no web browser found on this machine: open {url} in one", highlight=False)


def _view_live(url: str, port: int, open_page: bool) -> None:
    from .live_view import serve

    if not url.startswith(("ws://", "wss://")):
        raise typer.BadParameter(f"{url!r} is not a ws://HOST:PORT address", param_hint="--live")
    try:
        server, feed = serve(url, port=port)
    except OSError as exc:
        raise typer.BadParameter(f"cannot serve the page on port {port}: {exc.strerror}", param_hint="--port") from None
    host, bound = server.server_address[:2]
    page = f"http://{host}:{bound}/"
    out.print(f"live viewer of {url}: {page} (Ctrl-C to stop)", highlight=False)
    if open_page:
        _open_in_browser(page)
    try:
        server.serve_forever(poll_interval=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        feed.closing = True
        server.server_close()


@trace_app.command("export")
def trace_export(
    file: TraceFile,
    output: Annotated[Path, typer.Option("-o", "--output", help="run.gif or run.mp4")],
    fps: Annotated[int, typer.Option(help="frames per second of the animation", min=1, max=60)] = 10,
    speed: Annotated[float, typer.Option(help="seconds of the run per second of animation", min=0.1)] = 10.0,
    width: Annotated[int, typer.Option(help="width in pixels", min=120, max=2000)] = 480,
    force: ForceOption = False,
) -> None:
    """The map view as an animation (GIF or MP4) for reports."""
    from .trace_export import export_animation

    if output.suffix.lower() not in (".gif", ".mp4"):
        raise typer.BadParameter("the output must end in .gif or .mp4", param_hint="--output")
    _claim(output, "-o", [file], force)
    frames = export_animation(_read(file), output, fps=fps, speed=speed, width=width)
    out.print(f"wrote {output} ({frames} frames, {output.stat().st_size / 1e6:.1f} MB)", highlight=False)


@trace_app.command("layout")
def trace_layout(
    output: Annotated[Path | None, typer.Option("-o", "--output", help="the layout file (default: print it)")] = None,
    force: ForceOption = False,
) -> None:
    """The Foxglove layout for shelterbot's channels (map, camera, localization error, log): in
    Foxglove, Layouts -> Import from file. The same file ships as docs/foxglove-layout.json."""
    from .foxglove_layout import layout_json
    from .outputs import write_atomically

    text = layout_json()
    if output is None:
        print(text, end="")
        return
    _claim(output, "-o", [], force)
    write_atomically(output, lambda tmp: tmp.write_text(text))
    out.print(f"wrote {output}", highlight=False)
