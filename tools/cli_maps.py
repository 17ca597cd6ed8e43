"""`shelterbot map show|convert|generate`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..common.errors import UserError
from .cli_support import ForceOption, err, fail, load_map_or_exit, out
from .outputs import claim_output, write_atomically


def _claim(output: Path, option: str, inputs: list[Path], force: bool) -> None:
    try:
        claim_output(output, option, inputs, force)
    except UserError as exc:
        raise fail(exc) from None


def map_show(
    file: Annotated[
        Path | None, typer.Argument(help="map file: .yaml arena, .map lab maze or .txt challenge (default: bundled)")
    ] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="write a picture (.png, .svg, .pdf)")] = None,
    goal_is_site: Annotated[bool, typer.Option(help="legacy maps: the robot goal is the construction site")] = True,
    force: ForceOption = False,
) -> None:
    """Describe a map, or draw it: walls, hidden walls dashed, blocks in their colours, markers, start, site."""
    if output is not None:
        _claim(output, "-o", [file] if file else [], force)
    arena = load_map_or_exit(file, goal_is_site)
    if output is not None:
        from ..maps.draw import draw_map

        write_atomically(output, lambda tmp: draw_map(arena, tmp))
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


def map_convert(
    file: Annotated[Path, typer.Argument(help="map file to convert")],
    output: Annotated[Path, typer.Option("-o", "--output", help="the YAML arena to write")],
    goal_is_site: Annotated[bool, typer.Option(help="legacy maps: the robot goal is the construction site")] = True,
    force: ForceOption = False,
) -> None:
    """Convert a map (either legacy format) to the YAML arena format."""
    from ..maps.arena_yaml import save_arena_yaml

    _claim(output, "-o", [file], force)
    arena = load_map_or_exit(file, goal_is_site)
    write_atomically(output, lambda tmp: save_arena_yaml(arena, tmp))
    err.print(f"wrote {output}", highlight=False)


def map_generate(
    seed: Annotated[int, typer.Option(help="the arena's seed: the same seed gives the same arena")] = 0,
    family: Annotated[
        str,
        typer.Option(help="classic, s-corridor, rooms, pillars, dead-ends, corners, block-at-start or challenge-2015"),
    ] = "classic",
    output: Annotated[Path | None, typer.Option("-o", "--output", help="write the YAML here (default: print)")] = None,
    force: ForceOption = False,
) -> None:
    """Generate a random arena of a family (the classic challenge-like one by default), checked for
    reachability: the same family and seed give the same arena."""
    from ..common.errors import UserError, did_you_mean
    from ..maps.arena_yaml import arena_to_yaml
    from ..maps.families import FAMILIES, generate

    if family not in FAMILIES:
        hint = did_you_mean(family, FAMILIES) or "families: " + ", ".join(FAMILIES)
        raise fail(UserError.single("--family", "unknown-family", f"no arena family '{family}'", hint))
    if output is not None:
        _claim(output, "-o", [], force)
    text = arena_to_yaml(generate(family, seed))
    if output is None:
        print(text, end="")
    else:
        write_atomically(output, lambda tmp: tmp.write_text(text, encoding="utf-8"))
        err.print(f"wrote {output}", highlight=False)


map_app = typer.Typer(help="Show, convert and generate maps.", no_args_is_help=True)


def register(app: typer.Typer) -> None:
    map_app.command("show")(map_show)
    map_app.command("convert")(map_convert)
    map_app.command("generate")(map_generate)
    app.add_typer(map_app, name="map")
