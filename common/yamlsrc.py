"""Safe YAML reading that remembers where every value came from.

Mappings load as `LMap` and sequences as `LList`: plain dicts and lists that also carry the
location of themselves, of each key and of each value, so any later check can point at the exact
line and column. Only the YAML core types are built; a tag such as ``!!python/object`` is refused.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml

from .errors import Diagnostic, Location, UserError
from .scalar_location import LINE_BREAK, ScalarLocation

MAX_FILE_BYTES = 4 * 1024 * 1024
MAX_NODES = 200_000  # after alias expansion; stops "billion laughs" files
MAX_YAML_DEPTH = 200  # mappings and lists nested in one another

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_CORE_TAGS = {
    "tag:yaml.org,2002:" + t
    for t in ("map", "seq", "str", "int", "float", "bool", "null", "timestamp", "binary", "merge")
}


class LMap(dict):
    """A dict that knows where it, its keys and its values stand in the source."""

    loc: Location
    key_loc: dict[str, Location]
    val_loc: dict[str, Location]


class LList(list):
    """A list that knows where it and each item stand in the source."""

    loc: Location
    item_loc: list[Location]


def loc_of(container: Any, key: Any, default: Location) -> Location:
    """The location of `container[key]`, or of the container, or `default`."""
    if isinstance(container, LMap):
        return container.val_loc.get(key, container.loc)
    if isinstance(container, LList):
        if isinstance(key, int) and 0 <= key < len(container.item_loc):
            return container.item_loc[key]
        return container.loc
    return default


def key_loc_of(container: Any, key: Any, default: Location) -> Location:
    if isinstance(container, LMap):
        return container.key_loc.get(key, container.loc)
    return loc_of(container, key, default)


def location_of_path(root: Any, path: tuple, default: Location, key: bool = False) -> Location:
    """Walk `path` (a pydantic error `loc`) from `root` and return the deepest known location."""
    here: Any = root
    best = getattr(root, "loc", default)
    for i, step in enumerate(path):
        last = i == len(path) - 1
        if isinstance(here, dict | list):
            try:
                present = step in here if isinstance(here, dict) else 0 <= int(step) < len(here)
            except (TypeError, ValueError):
                present = False
            if not present:
                return best
            best = key_loc_of(here, step, best) if (key and last) else loc_of(here, step, best)
            here = here[step]
        else:
            return best
    return best


class _Converter:
    def __init__(self, display: str, loader: Any, text: str = ""):
        self.display = display
        self.text = text
        self._line_starts: list[int] | None = None
        self.loader = loader
        self.errors: list[Diagnostic] = []
        self.count = 0
        self.active: set[int] = set()

    def loc(self, node: yaml.Node) -> Location:
        return Location(self.display, node.start_mark.line + 1, node.start_mark.column + 1)

    def value_loc(self, node: yaml.Node, value: Any = None) -> Location:
        """Where a value's text starts: inside the quotes of a quoted scalar; a string whose characters
        do not stand one-to-one in the source gets a ScalarLocation, so columns within it add up."""
        loc = self.loc(node)
        if not isinstance(node, yaml.ScalarNode):
            return loc
        quoted = node.style in ("'", '"')
        inner = Location(loc.file, loc.line, loc.col + 1) if quoted else loc
        spread = node.style in ("|", ">") or node.end_mark.line != node.start_mark.line
        if isinstance(value, str) and (
            spread or (quoted and node.end_mark.column - node.start_mark.column != len(value) + 2)
        ):
            start = self.line_starts()[node.start_mark.line] + node.start_mark.column
            return ScalarLocation(inner.file, inner.line, inner.col, self.text, start, node.style, value)
        return inner

    def line_starts(self) -> list[int]:
        if self._line_starts is None:
            self._line_starts = [0, *(m.end() for m in LINE_BREAK.finditer(self.text))]
        return self._line_starts

    def fail(self, node: yaml.Node, kind: str, message: str, hint: str = "") -> None:
        self.errors.append(Diagnostic(self.loc(node), kind, message, hint))

    def check_tag(self, node: yaml.Node) -> bool:
        if node.tag in _CORE_TAGS:
            return True
        self.fail(
            node,
            "yaml-tag",
            f"YAML tag '{node.tag.replace('tag:yaml.org,2002:', '!!')}' is not allowed",
            "mission and map files are plain data: remove the tag",
        )
        return False

    def convert(self, node: yaml.Node, depth: int = 0) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            if self.count == MAX_NODES + 1:
                self.fail(node, "too-large", f"the file expands to more than {MAX_NODES} values")
            return None
        if depth > MAX_YAML_DEPTH:
            self.fail(node, "too-deep", f"values are nested more than {MAX_YAML_DEPTH} deep here")
            return None
        if not self.check_tag(node):
            return None
        if isinstance(node, yaml.ScalarNode):
            try:
                value = self.loader.construct_object(node, deep=True)
            except yaml.YAMLError as exc:
                self.fail(node, "yaml-value", f"bad YAML value: {getattr(exc, 'problem', exc)}")
                return None
            except ValueError:  # an integer past Python's 4300-digit conversion limit
                self.fail(
                    node, "yaml-value", f"the number has {len(node.value)} digits: too large", "write a smaller number"
                )
                return None
            if isinstance(value, bytes):
                self.fail(node, "yaml-value", "binary values are not allowed")
                return None
            return value
        if id(node) in self.active:
            self.fail(node, "yaml-alias", "an alias refers to a node that contains it")
            return None
        self.active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return self._sequence(node, depth)
            return self._mapping(node, depth)
        finally:
            self.active.discard(id(node))

    def _sequence(self, node: yaml.SequenceNode, depth: int) -> LList:
        out = LList()
        out.loc = self.loc(node)
        out.item_loc = []
        for item in node.value:
            out.append(self.convert(item, depth + 1))
            out.item_loc.append(self.value_loc(item, out[-1]))
        return out

    def _mapping(self, node: yaml.MappingNode, depth: int) -> LMap:
        own = {id(k) for k, _v in node.value if k.tag != "tag:yaml.org,2002:merge"}
        merged: set[str] = set()  # keys a `<<:` brought: a key written after them overrides them
        try:
            self.loader.flatten_mapping(node)  # applies `<<:` merge keys
        except yaml.YAMLError as exc:
            self.fail(node, "yaml-merge", f"bad merge key: {getattr(exc, 'problem', exc)}")
        out = LMap()
        out.loc = self.loc(node)
        out.key_loc = {}
        out.val_loc = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                self.fail(key_node, "yaml-key", "mapping keys must be plain names")
                continue
            key = self.convert(key_node, depth + 1)
            if not isinstance(key, str | int | float | bool) or key is None:
                self.fail(key_node, "yaml-key", "mapping keys must be plain names")
                continue
            key = str(key) if not isinstance(key, str) else key
            if key in merged:
                del out[key]  # YAML's merge: the later value wins over a merged one
                merged.discard(key)
            if id(key_node) not in own:
                merged.add(key)
            if key in out:
                first = out.key_loc[key]
                self.fail(
                    key_node,
                    "duplicate-key",
                    f"key '{key}' appears twice in this mapping",
                    f"the first one is at line {first.line}, column {first.col}",
                )
                continue
            out[key] = self.convert(value_node, depth + 1)
            out.key_loc[key] = self.loc(key_node)
            out.val_loc[key] = self.value_loc(value_node, out[key])
        return out


def read_text(path: Path, display: str, max_bytes: int = MAX_FILE_BYTES) -> str:
    """Read a user's file: a regular file only (not a FIFO or a device, which could block or never
    end), at most `max_bytes`, UTF-8 without NUL; otherwise one clear error, located where it can be."""
    try:
        info = os.stat(path)
    except OSError as exc:
        raise UserError.single(display, "file", f"cannot read the file: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        kind = "a folder" if stat.S_ISDIR(info.st_mode) else "not a regular file (a FIFO, a device or a socket)"
        raise UserError.single(display, "file", f"cannot read the file: it is {kind}", "give a regular file")
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise UserError.single(display, "file", f"cannot read the file: {exc.strerror}") from None
    if len(data) > max_bytes:
        raise UserError.single(
            display,
            "too-large",
            f"the file is over {max_bytes / 1e6:.0f} MB; files of at most {max_bytes / 1e6:.0f} MB are read",
            "split it into smaller files with include:",
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _line_col(data, exc.start)
        raise UserError.single(
            display, "encoding", f"the file is not UTF-8 text ({exc.reason})", "save it as UTF-8", line, col
        ) from None
    nul = text.find("\x00")
    if nul >= 0:
        line, col = _line_col(data, len(text[:nul].encode("utf-8")))
        raise UserError.single(display, "encoding", "the file holds a NUL character", "remove it", line, col)
    return text


def _line_col(data: bytes, offset: int) -> tuple[int, int]:
    """The 1-based line and column (in characters) of byte `offset`; lines end at \\n."""
    before = data[:offset]
    line_start = before.rfind(b"\n") + 1
    return before.count(b"\n") + 1, len(before[line_start:].decode("utf-8", "replace")) + 1


def load_yaml_text(text: str, display: str) -> tuple[Any, list[Diagnostic]]:
    """Parse YAML text into located values; returns the data and every problem found."""
    loader = _Loader(text)
    try:
        try:
            node = loader.get_single_node()
        except yaml.MarkedYAMLError as exc:
            mark = exc.problem_mark or exc.context_mark
            line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
            problem = exc.problem or "syntax error"
            hint = "check the indentation and quoting around here"
            if exc.context:
                problem = f"{problem} ({exc.context})"
                if exc.context_mark is not None and exc.context_mark is not mark:
                    start = exc.context_mark
                    what = exc.context.removeprefix("while ")
                    hint = f"{what} that started at line {start.line + 1}, column {start.column + 1}"
            return None, [
                Diagnostic(Location(display, line, col), "yaml-syntax", f"YAML syntax error: {problem}", hint)
            ]
        except yaml.YAMLError as exc:
            return None, [Diagnostic(Location(display, 1, 1), "yaml-syntax", f"YAML error: {exc}")]
        except RecursionError:
            mark = loader.get_mark()
            return None, [
                Diagnostic(
                    Location(display, mark.line + 1, mark.column + 1),
                    "too-deep",
                    f"values are nested too deep to read (more than about {MAX_YAML_DEPTH} levels)",
                    "flatten the file",
                )
            ]
        if node is None:
            return None, []
        conv = _Converter(display, loader, text)
        data = conv.convert(node)
        return data, conv.errors
    finally:
        loader.dispose()


def load_yaml_file(path: Path, display: str | None = None) -> tuple[Any, list[Diagnostic]]:
    display = display or str(path)
    return load_yaml_text(read_text(path, display), display)


def _is_variant(part: Any) -> bool:
    """pydantic names union members in error paths ('int', 'list[float]'); they are not keys."""
    return isinstance(part, str) and (part in ("bool", "int", "float", "str") or "[" in part)


def validation_diagnostics(
    data: Any, exc: Any, what: str, fields: Any = (), default: Location | None = None
) -> list[Diagnostic]:
    """A pydantic ValidationError on located data, as diagnostics that point at the right place.

    `fields` are the names a misspelt field is compared against for a did-you-mean."""
    from .errors import did_you_mean

    start = getattr(data, "loc", default or Location("<input>", 1, 1))
    out = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        kind, name = err["type"], str(loc[-1]) if loc else ""
        if kind == "missing":
            where = location_of_path(data, loc[:-1], start)
            out.append(Diagnostic(where, "missing-field", f"{what} needs '{name}'"))
        elif kind == "extra_forbidden":
            where = location_of_path(data, loc, start, key=True)
            out.append(Diagnostic(where, "unknown-field", f"{what} has no field '{name}'", did_you_mean(name, fields)))
        else:
            where = location_of_path(data, loc, start)
            dotted = ".".join(str(p) for p in loc if not _is_variant(p))
            out.append(Diagnostic(where, "bad-value", f"{what}: {dotted + ': ' if dotted else ''}{err['msg']}"))
    return out
