"""Diagnostics a user can act on: every problem names its file, line and column, and says what to do."""

from __future__ import annotations

import difflib
import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

COMMAND_LINE = "<command line>"  # where a problem in the command's own arguments is reported


@dataclass(frozen=True)
class Location:
    """A place in a source file; line and column count from 1, like compilers and editors do."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"

    def at(self, offset: int) -> Location:
        """Where the character `offset` places into the value that starts here stands."""
        return Location(self.file, self.line, self.col + offset)


@dataclass(frozen=True)
class Diagnostic:
    """One problem in a user's file.

    `kind` is a short stable code (``unknown-leaf``, ``bad-type``, ...) that tests and editors match on;
    `message` says what is wrong and `hint` what to do about it.
    """

    location: Location
    kind: str
    message: str
    hint: str = ""
    severity: str = "error"

    def format(self) -> str:
        text = f"{self.location}: {self.severity}: {self.message} [{self.kind}]"
        if self.hint:
            text += f"\n    hint: {self.hint}"
        return text

    def to_dict(self) -> dict:
        data = asdict(self)
        data.update(data.pop("location"))
        return data


class UserError(Exception):
    """A problem caused by user input: reported as diagnostics, never as a traceback."""

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics = sorted(diagnostics, key=lambda d: (d.location.file, d.location.line, d.location.col, d.kind))
        super().__init__("\n".join(d.format() for d in self.diagnostics))

    @classmethod
    def single(cls, file: str | Path, kind: str, message: str, hint: str = "", line: int = 1, col: int = 1):
        return cls([Diagnostic(Location(str(file), line, col), kind, message, hint)])


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """A 'did you mean' hint for a misspelt name, or an empty string when nothing is close."""
    matches = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f"did you mean '{matches[0]}'?" if matches else ""


def format_diagnostics(diagnostics: Iterable[Diagnostic], fmt: str = "text") -> str:
    items = list(diagnostics)
    if fmt == "json":
        return json.dumps([d.to_dict() for d in items], indent=2)
    return "\n".join(d.format() for d in items)
