"""The typed blackboard a mission declares: one per run, checked on write, cheap to trace.

py_trees' own blackboard is one process-wide store with per-client access records; a mission run
needs its own isolated store (batch runs, the fallback switch), declared types, and a cheap record
of what changed each tick for the trace. That is all this class does.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

TYPE_NAMES = ("bool", "int", "float", "str", "pose", "path", "list", "dict", "any")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _is_pose(v: Any) -> bool:
    return isinstance(v, list | tuple) and len(v) == 3 and all(_is_number(x) for x in v)


_CHECKS = {
    "bool": lambda v: isinstance(v, bool),
    "int": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "float": _is_number,
    "str": lambda v: isinstance(v, str),
    "pose": lambda v: v is None or _is_pose(v),
    "path": lambda v: isinstance(v, list | tuple) and all(_is_pose(p) for p in v),
    "list": lambda v: isinstance(v, list | tuple),
    "dict": lambda v: isinstance(v, dict),
    "any": lambda v: True,
}
_DEFAULTS = {
    "bool": False,
    "int": 0,
    "float": 0.0,
    "str": "",
    "pose": None,
    "path": [],
    "list": [],
    "dict": {},
    "any": None,
}


def type_accepts(type_name: str, value: Any) -> bool:
    return _CHECKS[type_name](value)


def default_for(type_name: str) -> Any:
    value = _DEFAULTS[type_name]
    return list(value) if isinstance(value, list) else dict(value) if isinstance(value, dict) else value


def readable_as(key_type: str, port_type: str) -> bool:
    """Can a leaf that expects `port_type` read a key declared as `key_type`?"""
    return key_type == port_type or "any" in (key_type, port_type) or (key_type, port_type) == ("int", "float")


def writable_as(key_type: str, port_type: str) -> bool:
    """Can a leaf that writes `port_type` write into a key declared as `key_type`?"""
    return key_type == port_type or "any" in (key_type, port_type) or (key_type, port_type) == ("float", "int")


@dataclass(frozen=True)
class KeyDecl:
    name: str
    type: str
    default: Any = None
    description: str = ""
    carry: bool = False
    builtin: bool = False


BUILTIN_KEYS = (
    KeyDecl("tick", "int", 0, "ticks since the round started", builtin=True),
    KeyDecl("round_elapsed_s", "float", 0.0, "seconds since the round started", builtin=True),
    KeyDecl("round_remaining_s", "float", 0.0, "seconds left in the round", builtin=True),
    KeyDecl(
        "deploy_due",
        "bool",
        False,
        "the round's deploy time has come: release whatever is held",
        builtin=True,
    ),
)


class BlackboardTypeError(TypeError):
    pass


class Blackboard:
    """Declared keys with types; `values` is a plain dict that compiled conditions read directly."""

    def __init__(self, decls: Iterable[KeyDecl]):
        self.decls: dict[str, KeyDecl] = {}
        self.values: dict[str, Any] = {}
        self.changed: set[str] = set()
        for decl in (*BUILTIN_KEYS, *decls):
            self.decls[decl.name] = decl
            self.values[decl.name] = default_for(decl.type) if decl.default is None else _copy(decl.default)
        self.changed = set(self.values)
        self._checks = {name: _CHECKS[d.type] for name, d in self.decls.items()}  # the hot path's lookups
        self._floats = {name for name, d in self.decls.items() if d.type == "float"}

    def get(self, key: str) -> Any:
        return self.values[key]

    def set(self, key: str, value: Any) -> None:
        check = self._checks.get(key)
        if check is None:
            raise KeyError(f"blackboard key '{key}' is not declared")
        if not check(value):
            decl = self.decls[key]
            raise BlackboardTypeError(
                f"blackboard key '{key}' is declared {decl.type}, got {type(value).__name__} {value!r}"
            )
        if key in self._floats and type(value) is int:
            value = float(value)
        old = self.values[key]
        if old is value:
            return
        kind = type(value)
        if kind is type(old) and ((kind in _PLAIN and old == value) or (kind not in _PLAIN and _same(old, value))):
            return
        self.values[key] = value
        self.changed.add(key)

    def take_changes(self) -> dict[str, Any]:
        """The keys written with a new value since the last call, and their values."""
        if not self.changed:
            return {}
        out = {k: self.values[k] for k in self.changed}
        self.changed = set()
        return out

    def carried(self) -> dict[str, Any]:
        return {k: self.values[k] for k, d in self.decls.items() if d.carry}


def _copy(value: Any) -> Any:
    if isinstance(value, list):
        return list(value)
    if isinstance(value, dict):
        return dict(value)
    return value


_PLAIN = (int, bool, str)  # compared with == alone (a float may be NaN: `_same` says when two are)


def _same(a: Any, b: Any) -> bool:
    try:
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
            return True
        return type(a) is type(b) and bool(a == b)
    except Exception:
        return False
