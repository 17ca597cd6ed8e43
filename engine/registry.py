"""The leaf registry: every leaf a mission may name, with its typed arguments, the blackboard keys
it reads and writes, and the robot capabilities it needs."""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from importlib.metadata import entry_points
from typing import Any, ClassVar

import py_trees
from pydantic import BaseModel, ConfigDict, Field, create_model

from ..hal.freshness import HalFault
from .context import RunContext

Status = py_trees.common.Status


class LeafArgs(BaseModel):
    """Base of every leaf's argument model: unknown arguments are errors, not silently ignored."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    skill_model: ClassVar[type[BaseModel] | None] = None
    skill_fields: ClassVar[dict[str, str]] = {}  # leaf argument -> the skill model's field

    def skill_params(self, **more: Any) -> Any:
        """The skill's parameter model from these arguments (see `skill_args`), and `more` fields."""
        if self.skill_model is None:
            raise TypeError(f"{type(self).__name__} was not made by skill_args")
        return self.skill_model(**{f: getattr(self, a) for a, f in self.skill_fields.items()}, **more)


def skill_args(name: str, skill: type[BaseModel], fields: Mapping[str, str], **own: Any) -> type[LeafArgs]:
    """A leaf's argument model whose arguments (the keys of `fields`) are its skill model's fields
    (the values) themselves: type, default, limits and description are said once, in the skill.
    `own` adds the leaf's other arguments as `name=(type, arg(...))`."""
    taken = {a: (skill.model_fields[f].annotation, copy.deepcopy(skill.model_fields[f])) for a, f in fields.items()}
    model = create_model(name, __base__=LeafArgs, **taken, **own)
    model.skill_model, model.skill_fields = skill, dict(fields)
    return model


class NoArgs(LeafArgs):
    pass


def arg(default: Any = ..., *, unit: str | None = None, description: str = "", **constraints: Any) -> Any:
    """A leaf argument with its unit and description, shown by `shelterbot skills` and the schema."""
    extra = {"unit": unit} if unit else None
    return Field(default, description=description, json_schema_extra=extra, **constraints)


class Leaf(py_trees.behaviour.Behaviour):
    """Base of every registered leaf.

    Subclasses set `kind`, `Args`, `reads`/`writes` ({port: type}), `optional_reads` (ports read as
    None when the mission declares no key for them) and `capabilities`, and override
    `start` (entering RUNNING), `step` (every tick) and `halt` (left early or finished). An
    exception in any of them makes the leaf fail, and is logged to the trace, instead of crashing.
    Leaves must not touch the HAL in `__init__`: trees are also built just to render them.
    A leaf reaches the blackboard only through `read` and `write` of its declared ports.
    """

    kind: ClassVar[str] = ""
    Args: ClassVar[type[LeafArgs]] = NoArgs
    reads: ClassVar[Mapping[str, str]] = {}
    optional_reads: ClassVar[Mapping[str, str]] = {}
    writes: ClassVar[Mapping[str, str]] = {}
    capabilities: ClassVar[frozenset[str]] = frozenset()
    shorthand: ClassVar[str | None] = None  # the argument a bare scalar value sets
    category: ClassVar[str] = "general"

    def __init__(self, name: str, args: LeafArgs, ctx: RunContext, keys: Mapping[str, str]):
        super().__init__(name)
        self.args = args
        self.ctx = ctx
        self.keys = dict(keys)
        self._values = ctx.blackboard.values
        self._failed_start = False

    def read(self, port: str) -> Any:
        """The value of the key bound to `port` (None for an optional port the mission left unbound)."""
        key = self.keys.get(port)
        if key is None and port in self.optional_reads:
            return None
        return self._values[self.keys[port]]

    def write(self, port: str, value: Any) -> None:
        self.ctx.blackboard.set(self.keys[port], value)

    def start(self) -> None:
        """Called when the leaf starts running."""

    def step(self) -> Status:
        raise NotImplementedError

    def halt(self, new_status: Status) -> None:
        """Called when the leaf finishes or is interrupted (new_status INVALID)."""

    def initialise(self) -> None:
        self._failed_start = False
        try:
            self.start()
        except HalFault:
            raise  # the robot's readings cannot be trusted: the engine ends the run, no leaf decides
        except Exception as exc:
            self._failed_start = True
            self.ctx.leaf_error(self, exc)

    def update(self) -> Status:
        if self._failed_start:
            return Status.FAILURE
        try:
            return self.step()
        except HalFault:
            raise
        except Exception as exc:
            self.ctx.leaf_error(self, exc)
            return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        try:
            self.halt(new_status)
        except Exception as exc:
            self.ctx.leaf_error(self, exc)


_LEAVES: dict[str, type[Leaf]] = {}
_LOADED = False
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
LEAF_PACKAGES = "shelterbot.leaves"  # the entry-point group through which packages add leaves


def register(cls: type[Leaf]) -> type[Leaf]:
    """Class decorator: make a leaf available to missions under `cls.kind`."""
    if not _NAME_RE.match(cls.kind or ""):
        raise ValueError(f"leaf {cls.__name__} needs a kind name")
    if cls.kind in _LEAVES and _LEAVES[cls.kind] is not cls:
        raise ValueError(f"leaf kind '{cls.kind}' is registered twice")
    _LEAVES[cls.kind] = cls
    return cls


def leaves() -> dict[str, type[Leaf]]:
    """Every registered leaf: the engine's built-ins, then the packages of the `shelterbot.leaves`
    entry-point group (this project's `behaviours`, and any other installed), loaded on first use."""
    global _LOADED
    if not _LOADED:
        _LOADED = True
        from . import builtins  # noqa: F401  (registers the built-in leaves)

        found = sorted(entry_points(group=LEAF_PACKAGES), key=lambda e: e.name)
        if not any(e.value == "shelterbot.behaviours" for e in found):
            raise RuntimeError("shelterbot's leaves are not registered: reinstall it (pip install -e .)")
        for entry in found:
            entry.load()
    return _LEAVES


def describe(cls: type[Leaf]) -> dict[str, Any]:
    """A leaf's interface as plain data, for `shelterbot skills`."""
    args = []
    for name, info in cls.Args.model_fields.items():
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        constraints = {}
        for meta in info.metadata:
            for attr in ("ge", "gt", "le", "lt"):
                if getattr(meta, attr, None) is not None:
                    constraints[attr] = getattr(meta, attr)
        args.append(
            {
                "name": name,
                "type": _type_name(info.annotation),
                "default": None if info.is_required() else info.default,
                "required": info.is_required(),
                "unit": extra.get("unit"),
                "description": info.description or "",
                **({"range": constraints} if constraints else {}),
            }
        )
    return {
        "name": cls.kind,
        "category": cls.category,
        "doc": (cls.__doc__ or "").strip(),
        "args": args,
        "reads": dict(cls.reads),
        "optional_reads": dict(cls.optional_reads),
        "writes": dict(cls.writes),
        "capabilities": sorted(cls.capabilities),
    }


def _type_name(annotation: Any) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "")
