"""The leaf registry: every leaf a mission may name, with its typed arguments, the blackboard keys
it reads and writes, and the robot capabilities it needs."""

from __future__ import annotations

import importlib
import logging
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import py_trees
from pydantic import BaseModel, ConfigDict, Field

from ..hal.freshness import HalFault

if TYPE_CHECKING:
    from .blackboard import Blackboard

Status = py_trees.common.Status
log = logging.getLogger("shelterbot")
_LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING, "error": logging.ERROR}


class LeafArgs(BaseModel):
    """Base of every leaf's argument model: unknown arguments are errors, not silently ignored."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class NoArgs(LeafArgs):
    pass


def arg(default: Any = ..., *, unit: str | None = None, description: str = "", **constraints: Any) -> Any:
    """A leaf argument with its unit and description, shown by `shelterbot skills` and the schema."""
    extra = {"unit": unit} if unit else None
    return Field(default, description=description, json_schema_extra=extra, **constraints)


@dataclass
class RunContext:
    """What leaves may use while they run: the blackboard, the HAL and its clock, the trace, the RNG."""

    blackboard: Blackboard
    clock: Any
    hal: Any = None
    trace: Any = None
    rng: Any = None
    params: dict[str, Any] = field(default_factory=dict)
    prior_map: Any = None  # the map the robot is given (no hidden walls, no blocks)
    services: dict[str, Any] = field(default_factory=dict)  # state leaves share: the filter, the robot's map

    def read(self, device: str) -> Any:
        """A device's reading, taken once per tick and shared by every leaf that asks this tick."""
        now = self.clock.now()
        cached = self.services.get(("reading", device))
        if cached is not None and cached[0] == now:
            return cached[1]
        dev = self.hal.devices.get(device) if self.hal is not None else None
        if dev is None:
            raise RuntimeError(f"the HAL has no '{device}' device")
        value = dev.read()
        self.services[("reading", device)] = (now, value)
        return value

    def log(self, level: str, text: str, node: str = "") -> None:
        t = self.clock.now()
        log.log(_LEVELS.get(level, logging.INFO), "%8.2f s  %s", t, text)
        if self.trace is not None:
            self.trace.log(t, level, text, node)

    def leaf_error(self, node: py_trees.behaviour.Behaviour, exc: BaseException) -> None:
        """A leaf raised: it fails, the error goes into the trace, and the tree carries on."""
        self.log("error", f"{node.name}: {type(exc).__name__}: {exc}", node.name)


class Leaf(py_trees.behaviour.Behaviour):
    """Base of every registered leaf.

    Subclasses set `kind`, `Args`, `reads`/`writes` ({port: type}) and `capabilities`, and override
    `start` (entering RUNNING), `step` (every tick) and `halt` (left early or finished). An
    exception in any of them makes the leaf fail, and is logged to the trace, instead of crashing.
    Leaves must not touch the HAL in `__init__`: trees are also built just to render them.
    """

    kind: ClassVar[str] = ""
    Args: ClassVar[type[LeafArgs]] = NoArgs
    reads: ClassVar[Mapping[str, str]] = {}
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
_BEHAVIOUR_MODULES = ("shelterbot.engine.builtins", "shelterbot.behaviours")


def register(cls: type[Leaf]) -> type[Leaf]:
    """Class decorator: make a leaf available to missions under `cls.kind`."""
    if not _NAME_RE.match(cls.kind or ""):
        raise ValueError(f"leaf {cls.__name__} needs a kind name")
    if cls.kind in _LEAVES and _LEAVES[cls.kind] is not cls:
        raise ValueError(f"leaf kind '{cls.kind}' is registered twice")
    _LEAVES[cls.kind] = cls
    return cls


def leaves() -> dict[str, type[Leaf]]:
    """Every registered leaf, importing the behaviour packages on first use."""
    global _LOADED
    if not _LOADED:
        _LOADED = True
        for module in _BEHAVIOUR_MODULES:
            importlib.import_module(module)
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
        "writes": dict(cls.writes),
        "capabilities": sorted(cls.capabilities),
    }


def _type_name(annotation: Any) -> str:
    if isinstance(annotation, type):
        return annotation.__name__
    return str(annotation).replace("typing.", "")
