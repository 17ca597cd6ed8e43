"""What loading makes and shares: node specs, missions, scopes, and the helpers every part uses."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from pydantic import BaseModel, TypeAdapter

from ...common.errors import Location
from ...common.yamlsrc import LList, LMap
from ...hal.profiles import RobotProfile
from ..blackboard import KeyDecl
from ..expressions import Expression
from ..model import (
    NODE_FIELDS,
    KeySpec,
    MissionFile,
    ParamSpec,
    RoundSpec,
    SubtreeSpec,
)
from ..registry import Leaf

_SUBST_RE = re.compile(r"\$\{\s*(params|args)\.([A-Za-z_][A-Za-z0-9_]*)\s*\}")


_FIELD_NAMES = sorted(
    {
        n
        for m in (MissionFile, ParamSpec, KeySpec, RoundSpec, SubtreeSpec, *NODE_FIELDS.values())
        for n in m.model_fields
    }
)


LIBRARY_PREFIX = "shelterbot:"  # include: [shelterbot:shared/collect.yaml] pulls in the bundled shared subtrees


BUNDLED_MISSIONS = Path(__file__).resolve().parents[2] / "missions"


@dataclass
class NodeSpec:
    """One checked node of a mission tree."""

    kind: str
    name: str
    loc: Location
    fields: Any = None  # the validated fields model, or a leaf's Args instance
    children: list[NodeSpec] = field(default_factory=list)
    leaf: type[Leaf] | None = None
    keys: dict[str, str] = field(default_factory=dict)  # leaf port -> blackboard key
    expression: Expression | None = None
    assignments: list[tuple[str, Any]] = field(default_factory=list)

    def walk(self):
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class Fallback:
    mission: Mission
    when: Expression | None
    on_failure: bool


@dataclass
class Mission:
    """A loaded, checked mission, ready to build and run."""

    name: str
    description: str
    path: Path
    display: str
    robot: RobotProfile
    round: RoundSpec
    params: dict[str, Any]
    keys: dict[str, KeyDecl]
    tree: NodeSpec
    fallback: Fallback | None = None
    files: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class _Scope:
    """Where a node is being expanded: inside which subtrees, with which arguments and renamings."""

    file: str
    args: dict[str, Any] | None = None
    remap: Callable[[str], str] = str  # key inside the subtree -> key of the mission (identity at top)
    stack: tuple[str, ...] = ()


@dataclass
class _Subtree:
    name: str
    spec: SubtreeSpec | None
    raw: LMap
    file: str
    used: bool = False


@cache
def _adapter(model: type[BaseModel], name: str) -> TypeAdapter:
    return TypeAdapter(model.model_fields[name].annotation)


def check_param_value(spec: ParamSpec, value: Any) -> str:
    """Why `value` does not fit `spec`, or an empty string when it does."""
    types = {"bool": (bool,), "int": (int,), "float": (int, float), "str": (str,)}
    if not isinstance(value, types[spec.type]) or (spec.type in ("int", "float") and isinstance(value, bool)):
        return f"expected {spec.type}, got {value!r}"
    if spec.type == "float" and not math.isfinite(value):
        return f"{value!r} is not a finite number"
    if spec.type == "int" and abs(value) > 10**15:
        return f"{value} is out of range (at most 10^15 either way)"
    if spec.min is not None and value < spec.min:
        return f"{value!r} is below the minimum {spec.min:g}"
    if spec.max is not None and value > spec.max:
        return f"{value!r} is above the maximum {spec.max:g}"
    if spec.choices is not None and value not in spec.choices:
        return f"{value!r} is not one of {spec.choices}"
    return ""


def parse_param_text(spec: ParamSpec, text: str) -> tuple[Any, str]:
    """A `--set` value read as the parameter's type."""
    try:
        if spec.type == "bool":
            low = text.lower()
            if low not in ("true", "false", "1", "0", "yes", "no", "on", "off"):
                return None, f"expected true or false, got {text!r}"
            value: Any = low in ("true", "1", "yes", "on")
        elif spec.type == "int":
            if len(text.strip().lstrip("+-")) > 18:
                return None, f"{text[:20]!r}... is too long for an int"
            value = int(text)
        elif spec.type == "float":
            value = float(text)
        else:
            value = text
    except ValueError:
        return None, f"expected {spec.type}, got {text!r}"
    return value, check_param_value(spec, value)


def _lmap(items: dict, loc: Location, value_loc: Location | None = None) -> LMap:
    out = LMap(items)
    out.loc = loc
    out.key_loc = {k: loc for k in items}
    out.val_loc = {k: value_loc or loc for k in items}
    return out


def _llist(items: list, item_locs: list[Location], loc: Location) -> LList:
    out = LList(items)
    out.loc, out.item_loc = loc, item_locs
    return out


def _complete(model: type[BaseModel], checked: dict) -> bool:
    return all(n in checked for n, f in model.model_fields.items() if f.is_required())


def _annotation(info: Any) -> str:
    if info is None:
        return "value"
    ann = info.annotation
    return ann.__name__ if isinstance(ann, type) else str(ann).replace("typing.", "")
