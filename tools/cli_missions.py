"""Commands about mission files: `validate`, `skills`, `schema`, `render`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from ..common.errors import COMMAND_LINE, UserError, format_diagnostics
from .cli_support import (
    ForceOption,
    Format,
    SetOption,
    err,
    fail,
    out,
)


def validate(
    files: Annotated[list[Path], typer.Argument(help="mission files to check")],
    robot: Annotated[str | None, typer.Option(help="check against this robot profile instead")] = None,
    fmt: Annotated[Format, typer.Option("--format", help="text (compiler style) or json")] = Format.text,
    overrides: SetOption = None,
) -> None:
    """Check mission files: exit 0 when all are valid, 1 when any is not, 2 on a usage error (an
    unknown --robot or --set name)."""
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
    usage = any(d.location.file == COMMAND_LINE for r in results for d in r["diagnostics"])
    raise typer.Exit(2 if usage else 1 if bad else 0)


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
            caption=_first_paragraph(e["doc"]),
            caption_justify="left",
            expand=False,
        )
        for col in ("argument", "type", "default", "unit", "description"):
            table.add_column(col)
        for a in e["args"]:
            default = "[red]required[/]" if a["required"] else repr(a["default"])
            desc = a["description"] + (f" ({_range_text(a['range'])})" if a.get("range") else "")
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


def _first_paragraph(doc: str | None) -> str:
    """A docstring's first paragraph as one line (its lines joined, not cut at the first)."""
    lines = []
    for line in (doc or "").strip().splitlines():
        if not line.strip():
            break
        lines.append(line.strip())
    return " ".join(lines)


_BOUNDS = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤"}


def _range_text(bounds: dict) -> str:
    return ", ".join(f"{_BOUNDS.get(k, k)} {v}" for k, v in bounds.items())


def schema(
    output: Annotated[Path | None, typer.Option("-o", "--output", help="write the schema here")] = None,
    include_file: Annotated[
        bool, typer.Option("--include", help="the schema of files missions include, not of missions")
    ] = False,
    modeline: Annotated[
        bool, typer.Option("--modeline", help="with -o: print the line a YAML file carries to use it")
    ] = False,
    force: ForceOption = False,
) -> None:
    """Print (or write) the JSON Schema of mission files (or with --include, of included files), for
    editors' YAML plugins: yaml-language-server reads `# yaml-language-server: $schema=FILE`."""
    from ..engine.schema import mission_schema
    from .outputs import claim_output, write_atomically

    text = json.dumps(mission_schema(include_file), indent=2) + "\n"
    if output is None:
        if modeline:
            raise typer.BadParameter("--modeline needs -o FILE: the line points to that file", param_hint="--modeline")
        print(text, end="")
        return
    try:
        claim_output(output, "-o", [], force)
    except UserError as exc:
        raise fail(exc) from None
    write_atomically(output, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    err.print(f"wrote {output}", highlight=False)
    if modeline:
        print(f"# yaml-language-server: $schema={output.resolve()}")


def render(
    file: Annotated[Path, typer.Argument(help="mission file")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help=".txt .dot .svg .png or .pdf")] = None,
    overrides: SetOption = None,
    force: ForceOption = False,
) -> None:
    """Draw a mission's tree: unicode text, or DOT / SVG / PNG by the output's extension."""
    from ..engine.loader import load_mission, parse_overrides
    from .outputs import claim_output, write_atomically
    from .render import render as draw

    try:
        if output is not None:
            claim_output(output, "-o", [file], force)
        content = draw(load_mission(file, parse_overrides(overrides or [])), output)
    except UserError as exc:
        raise fail(exc) from None
    if output is None:
        print(content)
        return
    if isinstance(content, str):
        write_atomically(output, lambda tmp: tmp.write_text(content, encoding="utf-8"))
    else:
        write_atomically(output, lambda tmp: tmp.write_bytes(content))
    err.print(f"wrote {output}", highlight=False)


def register(app: typer.Typer) -> None:
    for command in (validate, skills, schema, render):
        app.command()(command)
