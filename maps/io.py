"""Load any map file by its format: the YAML arena format or either legacy format."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..common.errors import UserError
from .arena_yaml import load_arena_yaml
from .legacy import load_challenge_map, load_maze_map
from .model import ArenaMap

DEFAULT_ARENA = "default.yaml"


def bundled_arena_path(name: str = DEFAULT_ARENA) -> Path:
    return Path(str(resources.files("shelterbot.maps.arenas").joinpath(name)))


def load_map(path: str | Path | None = None, goal_is_site: bool = True) -> tuple[ArenaMap, list[str]]:
    """A map and notes about rules applied while reading it. No path: the bundled default arena."""
    path = Path(path) if path is not None else bundled_arena_path()
    if not path.exists():
        raise UserError.single(str(path), "file", "no such map file")
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return _checked(load_arena_yaml(path), [], path)
    if suffix == ".map":
        return _checked(*load_maze_map(path, goal_is_site), path)
    if suffix == ".txt":
        return _checked(*load_challenge_map(path, goal_is_site), path)
    raise UserError.single(
        str(path),
        "map-format",
        f"unknown map format '{suffix}'",
        "use .yaml (arena), .map (lab maze) or .txt (challenge map)",
    )


def _checked(arena: ArenaMap, notes: list[str], path: Path) -> tuple[ArenaMap, list[str]]:
    """The map with notes on what cannot be right in it; a start off the world is refused."""
    from .sanity import map_problems, start_outside

    if start_outside(arena):
        b, s = arena.bounds, arena.start
        raise UserError.single(
            str(path),
            "start-outside",
            f"the start ({s.x:g}, {s.y:g}) lies outside the world ({b.xmin:g}, {b.ymin:g}) to ({b.xmax:g}, {b.ymax:g})",
            "give a start inside the world rectangle",
        )
    return arena, [*notes, *map_problems(arena, str(path))]
