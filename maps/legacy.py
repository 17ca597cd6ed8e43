"""Importers for the two map formats of the MIT 6.141 course that ran the challenge.

Lab maze format (`*.map`): line 1 `startX startY`, line 2 `goalX goalY`, line 3 the world
rectangle `x y width height`, then one obstacle polygon per line `x0 y0 x1 y1 ...`.
Challenge format (`challenge_*.txt`, `construction_map_*.txt`): nested `name { ... }` sections.

Rules beyond the original parsers (documented in docs/maps.md):
- sections of the challenge format may come in any order (the original required `obstacles` last);
- vertices may be clockwise or counter-clockwise;
- a lab maze file whose first line holds a single number (`global-nav-maze.map` starts with `.35`)
  is read with that line set aside as a header value, and a note says so;
- the goal (`robot_goal`, line 2) becomes the construction site unless `goal_is_site=False`;
- the start heading is 0 (facing +x): neither format gives one.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from ..common.errors import Diagnostic, Location, UserError
from ..common.yamlsrc import read_text
from .model import COLOURS, ArenaMap, Block, Bounds, Fiducial, Pose, Site

MAX_MAP_BYTES = 8 * 1024 * 1024


@dataclass(frozen=True)
class Token:
    text: str
    line: int
    col: int

    @property
    def shown(self) -> str:
        """The token as an error message quotes it: at most 40 characters."""
        return self.text if len(self.text) <= 40 else f"{self.text[:37]}..."


_LINES = re.compile(r"\r\n|\r|\n")


def _tokens(text: str, comments: bool) -> list[Token]:
    out = []
    for n, raw in enumerate(_LINES.split(text), start=1):  # not splitlines(): \v, \f and U+2028 end no line
        line = raw.split("#", 1)[0] if comments else raw
        for m in re.finditer(r"\S+", line):
            out.append(Token(m.group(0), n, m.start() + 1))
    return out


def _number(tok: Token, display: str) -> float:
    try:
        value = float(tok.text)
    except ValueError:
        raise UserError.single(
            display, "map-syntax", f"expected a number, found '{tok.shown}'", line=tok.line, col=tok.col
        ) from None
    if not math.isfinite(value):
        raise UserError.single(
            display, "map-syntax", f"'{tok.shown}' is not a finite number", line=tok.line, col=tok.col
        )
    return value


def _build(display: str, at: Location, **fields) -> ArenaMap:
    try:
        arena = ArenaMap(**fields)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise UserError([Diagnostic(at, "bad-map", f"{'.'.join(map(str, first['loc']))}: {first['msg']}")]) from None
    arena.source = display
    return arena


# ---- lab maze format --------------------------------------------------------------------------


def load_maze_map(path: str | Path, goal_is_site: bool = True) -> tuple[ArenaMap, list[str]]:
    """Read a `.map` file; returns the arena and notes about rules applied to it."""
    path = Path(path)
    display = str(path)
    text = read_text(path, display, MAX_MAP_BYTES)
    lines = [(n, [t for t in _tokens(raw, False)]) for n, raw in enumerate(_LINES.split(text), start=1)]
    lines = [(n, [Token(t.text, n, t.col) for t in toks]) for n, toks in lines if toks]
    notes = []
    if lines and len(lines[0][1]) == 1 and len(lines) > 1 and len(lines[1][1]) == 2:
        n, toks = lines.pop(0)
        notes.append(
            f"{display}:{n}: the single value '{toks[0].shown}' before the start line was set aside "
            "(not part of the lab maze format)"
        )
    if len(lines) < 3:
        where = lines[-1][0] + 1 if lines else 1
        raise UserError.single(
            display,
            "map-syntax",
            "a lab maze file needs a start line, a goal line and the world rectangle line",
            line=where,
            col=1,
        )
    expect = [("start", 2), ("goal", 2), ("world rectangle (x y width height)", 4)]
    values = []
    for (n, toks), (what, count) in zip(lines[:3], expect, strict=True):
        if len(toks) != count:
            raise UserError.single(
                display,
                "map-syntax",
                f"line {n} should be the {what}: {count} numbers, found {len(toks)}",
                line=n,
                col=toks[0].col,
            )
        values.append([_number(t, display) for t in toks])
    (sx, sy), (gx, gy), (wx, wy, ww, wh) = values
    if ww <= 0 or wh <= 0:
        n, toks = lines[2]
        raise UserError.single(
            display, "bad-map", "the world rectangle needs a positive width and height", line=n, col=toks[2].col
        )
    obstacles = []
    for n, toks in lines[3:]:
        if len(toks) % 2:
            raise UserError.single(
                display,
                "map-syntax",
                f"an obstacle line needs x y pairs; found {len(toks)} values (an odd number)",
                line=n,
                col=toks[-1].col,
            )
        if len(toks) < 6:
            raise UserError.single(
                display, "map-syntax", "an obstacle needs at least 3 points", line=n, col=toks[0].col
            )
        xs = [_number(t, display) for t in toks]
        obstacles.append((n, toks[0].col, list(zip(xs[0::2], xs[1::2], strict=True))))
    _check_polygons(display, obstacles)
    arena = _build(
        display,
        Location(display, 1, 1),
        name=path.stem,
        bounds=Bounds(xmin=wx, ymin=wy, xmax=wx + ww, ymax=wy + wh),
        start=Pose(x=sx, y=sy),
        sites=[Site(x=gx, y=gy)] if goal_is_site else [],
        obstacles=[pts for _, _, pts in obstacles],
    )
    return arena, notes


def _check_polygons(display: str, polygons: list[tuple[int, int, list]]) -> None:
    from shapely.geometry import Polygon

    for line, col, pts in polygons:
        if Polygon(pts).area < 1e-8:
            raise UserError.single(
                display, "bad-map", "this obstacle has no area (its points are in a line)", line=line, col=col
            )


# ---- challenge format -------------------------------------------------------------------------


class _Parser:
    def __init__(self, tokens: list[Token], display: str):
        self.toks = tokens
        self.i = 0
        self.display = display

    def error(self, message: str, tok: Token | None = None, hint: str = "") -> UserError:
        tok = tok or self.peek() or (self.toks[-1] if self.toks else Token("", 1, 1))
        return UserError([Diagnostic(Location(self.display, tok.line, tok.col), "map-syntax", message, hint)])

    def peek(self) -> Token | None:
        return self.toks[self.i] if self.i < len(self.toks) else None

    def take(self, what: str = "more input") -> Token:
        tok = self.peek()
        if tok is None:
            last = self.toks[-1] if self.toks else Token("", 1, 1)
            raise UserError.single(
                self.display,
                "map-syntax",
                f"the file ends where {what} was expected",
                line=last.line,
                col=last.col + len(last.text),
            )
        self.i += 1
        return tok

    def expect(self, text: str) -> Token:
        tok = self.take(f"'{text}'")
        if tok.text != text:
            raise self.error(f"expected '{text}', found '{tok.shown}'", tok)
        return tok

    def number(self) -> float:
        return _number(self.take("a number"), self.display)

    def integer(self) -> int:
        tok = self.take("a whole number")
        if not re.fullmatch(r"[+-]?\d+", tok.text):
            raise self.error(f"expected a whole number, found '{tok.shown}'", tok)
        return int(tok.text)

    def point(self) -> tuple[float, float]:
        self.expect("{")
        x, y = self.number(), self.number()
        self.expect("}")
        return x, y

    def colour(self) -> str:
        tok = self.take("a colour")
        name = tok.text.lower()
        if name not in COLOURS:
            raise self.error(f"unknown colour '{tok.shown}'", tok, f"colours: {', '.join(COLOURS)}")
        return name

    def indexed(self, count_name: str, body) -> list:
        """`count_name N  0 { ... } 1 { ... } ...` with each index in 0..N-1, each once."""
        tok = self.take(f"'{count_name}'")
        if tok.text != count_name:
            raise self.error(f"expected '{count_name}', found '{tok.shown}'", tok)
        count = self.integer()
        items: dict[int, object] = {}
        while self.peek() is not None and self.peek().text != "}":
            itok = self.peek()
            index = self.integer()
            if not 0 <= index < count:
                raise self.error(f"index {index} is outside 0..{count - 1} ({count_name} is {count})", itok)
            if index in items:
                raise self.error(f"index {index} appears twice", itok)
            self.expect("{")
            items[index] = body(itok)
            self.expect("}")
        if len(items) != count:
            raise self.error(f"{count_name} says {count} but {len(items)} were given", tok)
        return [items[i] for i in range(count)]

    def fields(self, handlers: dict) -> None:
        while self.peek() is not None and self.peek().text != "}":
            tok = self.take()
            if tok.text not in handlers:
                raise self.error(f"unknown field '{tok.shown}'", tok, f"fields here: {', '.join(handlers)}")
            handlers[tok.text]()


def load_challenge_map(path: str | Path, goal_is_site: bool = True) -> tuple[ArenaMap, list[str]]:
    """Read a challenge-format map; returns the arena and notes about rules applied to it."""
    path = Path(path)
    display = str(path)
    p = _Parser(_tokens(read_text(path, display, MAX_MAP_BYTES), True), display)
    p.expect("map")
    p.expect("{")
    found: dict[str, object] = {}
    seen: dict[str, Token] = {}

    def fiducial(_tok: Token) -> Fiducial:
        f: dict = {}
        p.fields(
            {
                "position": lambda: f.update(zip(("x", "y"), p.point(), strict=True)),
                "top_color": lambda: f.update(top_colour=p.colour()),
                "bottom_color": lambda: f.update(bottom_colour=p.colour()),
                "top_radius": lambda: f.update(top_radius=p.number()),
                "bottom_radius": lambda: f.update(bottom_radius=p.number()),
            }
        )
        if "x" not in f:
            raise p.error("a fiducial needs a position", _tok)
        f.setdefault("top_colour", "red")
        f.setdefault("bottom_colour", "blue")
        try:
            return Fiducial(**f)
        except ValidationError as exc:
            first = exc.errors()[0]
            raise p.error(f"fiducial {'.'.join(map(str, first['loc']))}: {first['msg']}", _tok) from None

    def construction_object(_tok: Token) -> dict:
        o: dict = {}
        p.fields(
            {
                "position": lambda: o.update(zip(("x", "y"), p.point(), strict=True)),
                "color": lambda: o.update(colour=p.colour()),
                "size": lambda: o.update(size=p.integer()),
            }
        )
        if "x" not in o:
            raise p.error("a construction object needs a position", _tok)
        if o.get("size", 1) not in (1, 2):
            raise p.error(f"a construction object's size is 1 or 2 cubes, not {o['size']}", _tok)
        return o

    def obstacle(tok: Token) -> tuple:
        if p.take("'num_points'").text != "num_points":
            raise p.error("expected 'num_points'", tok)
        n = p.integer()
        pts = []
        for _ in range(n):
            p.integer()  # the point index is read and ignored
            pts.append(p.point())
        if n < 3:
            raise p.error(f"an obstacle needs at least 3 points, this one has {n}", tok)
        return tok.line, tok.col, pts

    sections = {
        "bottom_left": p.point,
        "top_right": p.point,
        "robot_start": p.point,
        "robot_goal": p.point,
        "fiducials": lambda: p.indexed("num_fiducials", fiducial),
        "construction_objects": lambda: p.indexed("num_construction_objects", construction_object),
        "obstacles": lambda: p.indexed("num_obstacles", obstacle),
    }
    while p.peek() is not None and p.peek().text != "}":
        tok = p.take()
        if tok.text not in sections:
            raise p.error(f"unknown section '{tok.shown}'", tok, f"sections: {', '.join(sections)}")
        if tok.text in seen:
            raise p.error(f"section '{tok.shown}' appears twice", tok)
        seen[tok.text] = tok
        if tok.text in ("bottom_left", "top_right", "robot_start", "robot_goal"):
            found[tok.text] = p.point()
        else:
            p.expect("{")
            found[tok.text] = sections[tok.text]()
            p.expect("}")
    p.expect("}")
    stray = []
    while p.peek() is not None and p.peek().text == "}":  # a closing brace too many: a team's map has one
        stray.append(p.take())
    if p.peek() is not None:
        raise p.error(f"unexpected '{p.peek().text}' after the end of the map")
    for needed in ("bottom_left", "top_right"):
        if needed not in found:
            raise UserError.single(display, "bad-map", f"the map has no '{needed}' section", line=1, col=1)
    (x0, y0), (x1, y1) = found["bottom_left"], found["top_right"]
    if x1 <= x0 or y1 <= y0:
        t = seen["top_right"]
        raise UserError.single(
            display, "bad-map", "top_right must lie above and right of bottom_left", line=t.line, col=t.col
        )
    obstacles = found.get("obstacles", [])
    _check_polygons(display, obstacles)
    colours = iter(COLOURS * 10)
    blocks = [
        Block(x=o["x"], y=o["y"], colour=o.get("colour") or next(colours), size=o.get("size", 1))
        for o in found.get("construction_objects", [])
    ]
    notes = [f"{display}:{t.line}:{t.col}: a stray '}}' after the end of the map was ignored" for t in stray]
    if any("colour" not in o for o in found.get("construction_objects", [])):
        notes.append(f"{display}: construction objects without a colour were given colours in turn")
    start = found.get("robot_start", (x0 + 0.3, y0 + 0.3))
    goal = found.get("robot_goal")
    arena = _build(
        display,
        Location(display, 1, 1),
        name=path.stem,
        bounds=Bounds(xmin=x0, ymin=y0, xmax=x1, ymax=y1),
        start=Pose(x=start[0], y=start[1]),
        sites=[Site(x=goal[0], y=goal[1])] if goal is not None and goal_is_site else [],
        obstacles=[pts for _, _, pts in obstacles],
        blocks=blocks,
        fiducials=found.get("fiducials", []),
    )
    return arena, notes
