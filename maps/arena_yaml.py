"""The YAML arena format (`docs/maps.md`): read with line-and-column errors, written back plainly."""

from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import ValidationError

from ..common.errors import Diagnostic, Location, UserError
from ..common.yamlsrc import load_yaml_file, validation_diagnostics
from .model import ArenaMap


def load_arena_yaml(path: str | Path) -> ArenaMap:
    path = Path(path)
    display = str(path)
    data, errors = load_yaml_file(path, display)
    if errors:
        raise UserError(errors)
    if not isinstance(data, dict):
        raise UserError([Diagnostic(Location(display, 1, 1), "not-a-mapping", "an arena file is a mapping")])
    try:
        arena = ArenaMap.model_validate(data)
    except ValidationError as exc:
        raise UserError(
            validation_diagnostics(data, exc, "the arena", list(ArenaMap.model_fields), Location(display, 1, 1))
        ) from None
    arena.source = display
    return arena


def arena_to_yaml(arena: ArenaMap) -> str:
    data = arena.model_dump(mode="json")
    data["obstacles"] = [[list(p) for p in poly] for poly in data["obstacles"]]
    data["hidden_walls"] = [[list(p) for p in poly] for poly in data["hidden_walls"]]
    header = "# shelterbot arena (see docs/maps.md)\n"
    return header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


def save_arena_yaml(arena: ArenaMap, path: str | Path) -> None:
    Path(path).write_text(arena_to_yaml(arena), encoding="utf-8")
