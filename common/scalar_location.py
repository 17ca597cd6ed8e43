"""Where a character of a YAML string scalar came from in its file: escapes, doubled quotes, folded
and block lines make a value's characters stand apart from their source columns."""

from __future__ import annotations

import re

from .errors import Location

LINE_BREAK = re.compile("\r\n|[\r\n\x85\u2028\u2029]")  # what YAML counts as a line break
_ESCAPE_LENGTH = {"x": 4, "u": 6, "U": 10}  # a double-quoted escape's length in the source


class ScalarLocation(Location):
    """A string scalar whose characters do not stand one-to-one after its start (escapes, quotes
    doubled, folded or block lines): `at` walks the source to find where a character came from."""

    def __init__(self, file: str, line: int, col: int, source: str, start: int, style: str | None, value: str):
        super().__init__(file, line, col)
        object.__setattr__(self, "_scalar", (source, start, style, value))

    def at(self, offset: int) -> Location:
        source, start, style, value = self._scalar
        index = _source_index(source, start, style, value, offset)
        breaks = list(LINE_BREAK.finditer(source, 0, index))
        line_start = breaks[-1].end() if breaks else 0
        return Location(self.file, len(breaks) + 1, index - line_start + 1)


_ESCAPED = {
    "t": "\t",
    "n": "\n",
    "r": "\r",
    "0": "\0",
    " ": " ",
    "_": "\xa0",
    "N": "\x85",
    "L": "\u2028",
    "P": "\u2029",
}


def _source_chars(source: str, start: int, style: str | None):
    """Yield (character, source index, is_raw_blank) for the scalar's source text from its start."""
    p = start
    if style in ("|", ">"):  # the value starts on the line after the block indicator
        found = LINE_BREAK.search(source, start)
        p = found.end() if found else len(source)
    elif style in ("'", '"'):
        p += 1
    while p < len(source):
        c = source[p]
        if style in ("'", '"') and c == style and not (style == "'" and source.startswith("''", p)):
            return
        if style == '"' and c == "\\" and p + 1 < len(source):
            code = source[p + 1]
            if code in "\r\n":  # an escaped line break joins the lines
                p += 2
                continue
            yield _ESCAPED.get(code, code), p, False
            p += _ESCAPE_LENGTH.get(code, 2)
        elif style == "'" and c == "'":
            yield "'", p, False
            p += 2
        else:
            yield c, p, c.isspace()
            p += 1


def _source_index(source: str, start: int, style: str | None, value: str, offset: int) -> int:
    """The index in `source` of the value's character `offset`, for a scalar starting at `start`."""
    chars = _source_chars(source, start, style)
    pending = next(chars, None)
    last = start
    for i, v in enumerate(value[: offset + 1]):
        if not v.isspace():
            while pending is not None and pending[2]:  # blanks and line breaks that folded away
                pending = next(chars, None)
        elif pending is not None and not pending[2] and pending[0] != v:
            if i == offset:
                return pending[1]
            continue  # a space a line fold made: it has no character of its own
        if pending is None:
            return min(last + 1, len(source))
        last = pending[1]
        if i == offset:
            return last
        pending = next(chars, None)
    return last
