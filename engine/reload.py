"""Hot reload (`run --watch`, `sim --watch`): the mission's files are watched, and a saved edit is
validated once the file holds still; the engine puts a valid one in place of the running tree at the
next tick boundary and reports an invalid one (file:line:col) while the old tree keeps running."""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..common.errors import UserError
from .loader import Mission, load_mission

RECHECK_S = 2.0  # contents are hashed at least this often, for edits a coarse file clock hides


@dataclass
class Reload:
    """A saved edit: the reloaded mission chain, or why it was refused."""

    digest: str  # sha256 of every watched file's contents
    changed: list[str]
    mission: Mission | None = None
    error: UserError | None = None
    files: list[str] = field(default_factory=list)


def mission_files(mission: Mission) -> list[str]:
    """Every file the mission chain was read from (the missions, their includes and subtrees)."""
    files: dict[str, None] = {}
    current: Mission | None = mission
    while current is not None:
        files.update(dict.fromkeys([current.display, *current.files]))
        current = current.fallback.mission if current.fallback else None
    return list(files)


def _stamp(path: str) -> tuple[int, int, int] | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size, st.st_ino)


def _contents(files: list[str]) -> dict[str, bytes]:
    out = {}
    for name in files:
        try:
            out[name] = Path(name).read_bytes()
        except OSError:
            out[name] = b""
    return out


def _digest(contents: dict[str, bytes]) -> str:
    h = hashlib.sha256()
    for name in sorted(contents):
        h.update(name.encode() + b"\0" + contents[name] + b"\0")
    return h.hexdigest()


class MissionWatcher:
    """Watches a loaded mission's files; `poll()` says whether a saved edit is waiting."""

    def __init__(self, path: str | Path, mission: Mission, overrides: dict[str, str] | None = None):
        self.path = Path(path)
        self.overrides = dict(overrides or {})
        self.files = mission_files(mission)
        self._contents = _contents(self.files)
        self.digest = _digest(self._contents)
        self._stamps = {f: _stamp(f) for f in self.files}
        self._hashed = time.monotonic()
        self._settled = True  # the files' stamps held still since the last poll

    def poll(self) -> Reload | None:
        """None while nothing changed; else the edit, loaded and checked (the same file twice: once).
        A file whose stamp just changed is read one poll later, once it holds still: a save caught
        half-written is not an edit."""
        stamps = {f: _stamp(f) for f in self.files}
        now = time.monotonic()
        if stamps != self._stamps:
            self._stamps, self._settled = stamps, False
            return None
        if self._settled and now - self._hashed < RECHECK_S:
            return None
        self._settled, self._hashed = True, now
        contents = _contents(self.files)
        digest = _digest(contents)
        if digest == self.digest:
            return None
        changed = [f for f in self.files if contents[f] != self._contents.get(f)]
        self._contents, self.digest = contents, digest
        try:
            mission = load_mission(self.path, self.overrides)
        except UserError as exc:
            return Reload(digest, changed, error=exc, files=self.files)
        self.files = mission_files(mission)  # an edit may add or drop an include
        self._contents = _contents(self.files)
        self._stamps = {f: _stamp(f) for f in self.files}
        self.digest = _digest(self._contents)
        return Reload(self.digest, changed, mission=mission, files=self.files)
