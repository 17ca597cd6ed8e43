"""Load a mission file: read it, pull in its includes, expand subtrees, and check everything.

Every problem found is collected, each with its file, line and column, and raised together as one
`UserError`. The result is a `Mission`: a tree of checked `NodeSpec`s that `builder` turns into
py_trees behaviours. Nothing here touches the HAL.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from ..common.errors import (
    COMMAND_LINE,
    Diagnostic,
    Location,
    UserError,
    did_you_mean,
)
from ..common.yamlsrc import LMap, loc_of, validation_diagnostics
from ..hal.profiles import RobotProfile
from .blackboard import BUILTIN_KEYS, KeyDecl
from .load.declarations import Declarations
from .load.files import FileReading
from .load.nodes import MAX_DEPTH, MAX_NODES, Nodes, TreeTooDeep, TreeTooLarge
from .load.specs import (  # noqa: F401  (the loader's public names)
    _FIELD_NAMES,
    BUNDLED_MISSIONS,
    LIBRARY_PREFIX,
    Fallback,
    Mission,
    NodeSpec,
    _adapter,
    _Scope,
    _Subtree,
    check_param_value,
    parse_param_text,
)
from .load.subtrees import Subtrees
from .model import (
    MissionFile,
    RoundSpec,
)
from .registry import leaves


def parse_overrides(items: list[str]) -> dict[str, str]:
    """`--set name=value` items as a dict; a malformed item is a usage error."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UserError.single(COMMAND_LINE, "bad-override", f"--set {item!r}: expected name=value")
        out[name.strip()] = value.strip()
    return out


def load_mission(path: str | Path, overrides: dict[str, str] | None = None, robot: str | None = None) -> Mission:
    """Load and check a mission (and its fallback chain); raises UserError listing every problem."""
    path = Path(path)
    overrides = dict(overrides or {})
    diagnostics: list[Diagnostic] = []
    used_overrides: set[str] = set()
    mission = _Loader(path, overrides, robot, diagnostics, used_overrides, ()).load()
    for name in overrides:
        if name not in used_overrides:
            diagnostics.append(
                Diagnostic(
                    Location(COMMAND_LINE, 1, 1),
                    "unknown-param",
                    f"--set {name}: the mission has no parameter '{name}'",
                    did_you_mean(name, _all_params(mission)) if mission else "",
                )
            )
    unique = _without_cascades(list(dict.fromkeys(diagnostics)))
    if unique or mission is None:
        raise UserError(unique or [Diagnostic(Location(str(path), 1, 1), "invalid", "the mission is invalid")])
    return mission


def _without_cascades(diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    """Drop schema complaints about a value whose YAML was already refused (a forbidden tag)."""
    refused = {d.location for d in diagnostics if d.kind in ("yaml-tag", "yaml-value")}
    return [d for d in diagnostics if not (d.location in refused and d.kind == "bad-value")]


def _all_params(mission: Mission | None) -> list[str]:
    names: list[str] = []
    while mission is not None:
        names += list(mission.params)
        mission = mission.fallback.mission if mission.fallback else None
    return names


class _Loader(FileReading, Declarations, Nodes, Subtrees):
    def __init__(
        self,
        path: Path,
        overrides: dict[str, str],
        robot: str | None,
        diagnostics: list[Diagnostic],
        used_overrides: set[str],
        chain: tuple[Path, ...],
    ):
        self.path = path
        self.display = str(path)
        self.root = path.resolve().parent
        self.overrides = overrides
        self.robot_override = robot
        self.errors = diagnostics
        self.used_overrides = used_overrides
        self.chain = chain
        self.subtrees: dict[str, _Subtree] = {}
        self.keys: dict[str, KeyDecl] = {k.name: k for k in BUILTIN_KEYS}
        self.params: dict[str, Any] = {}
        self.files: list[str] = []
        self.leaf_kinds = leaves()
        self.profile: RobotProfile | None = None
        self.substitution_failures = 0

    def error(self, loc: Location, kind: str, message: str, hint: str = "") -> None:
        self.errors.append(Diagnostic(loc, kind, message, hint))

    def pydantic_errors(self, data: Any, exc: ValidationError, what: str, fields: list[str] | None = None):
        default = Location(self.display, 1, 1)
        self.errors.extend(validation_diagnostics(data, exc, what, fields or _FIELD_NAMES, default))

    def validate(self, model: type[BaseModel], data: Any, what: str) -> dict[str, Any] | None:
        """Validate `data` with `model`, reporting errors; returns the valid fields even when some
        are not, so that one bad section does not hide the problems in the others."""
        try:
            return dict(model.model_validate(data))
        except ValidationError as exc:
            self.pydantic_errors(data, exc, what, list(model.model_fields))
        if not isinstance(data, dict):
            return None
        out = {}
        for name in model.model_fields:
            if name in data:
                try:
                    out[name] = _adapter(model, name).validate_python(data[name])
                except ValidationError:
                    pass
        return out

    def load(self) -> Mission | None:
        data = self.read(self.path, self.display)
        if data is None:
            return None
        top = self.validate(MissionFile, data, "the mission") or {}
        self.load_profile(data, top)
        self.declare_keys(data.get("blackboard"), self.key_specs(data, top), self.display)
        self.declare_params(data, top.get("params") or {})
        self.add_subtrees(data, top.get("subtrees") or {}, self.display)
        self.include(data, top.get("include") or [], self.path)
        tree = None
        scope = _Scope(self.display)
        try:
            if "tree" in data:
                tree = self.node(data["tree"], loc_of(data, "tree", data.loc), scope)
            for sub in list(self.subtrees.values()):
                if not sub.used and sub.spec is not None:  # check unused subtrees too, with their defaults
                    self.expand(sub, {}, {}, loc_of(sub.raw, "tree", sub.raw.loc), scope)
        except TreeTooLarge as big:
            chain = " -> ".join(big.stack) or "the tree"
            self.error(
                big.where,
                "too-many-nodes",
                f"the mission grows past {MAX_NODES} nodes once its subtrees are expanded (here, inside {chain})",
                "a subtree used many times by subtrees that are used many times multiplies: use it fewer times",
            )
            return None
        except TreeTooDeep as deep:
            self.error(deep.where, "too-deep", f"nodes are nested more than {MAX_DEPTH} deep here", "flatten the tree")
            return None
        fallback = self.fallback(data, top.get("fallback"), scope)
        if tree is None or self.profile is None:
            return None
        return Mission(
            name=top.get("mission", self.path.stem),
            description=top.get("description", ""),
            path=self.path,
            display=self.display,
            robot=self.profile,
            round=top.get("round") or RoundSpec(),
            params=self.params,
            keys=self.keys,
            tree=tree,
            fallback=fallback,
            files=self.files,
        )

    def fallback(self, data: LMap, spec: Any, scope: _Scope) -> Fallback | None:
        if spec is None:
            return None
        raw = data.get("fallback")
        where = loc_of(raw, "mission", data.loc)
        target = self.path.parent / spec.mission
        if not target.exists():
            self.error(
                where,
                "missing-fallback",
                f"fallback mission '{spec.mission}' does not exist",
                f"looked for {target}",
            )
            return None
        if target.resolve() in {p.resolve() for p in (*self.chain, self.path)}:
            self.error(
                where,
                "fallback-cycle",
                f"fallback '{spec.mission}' leads back to a mission already in the chain",
            )
            return None
        when = None
        if spec.when is not None:
            when = self.expression(spec.when, loc_of(raw, "when", where), scope)
        target = Path(os.path.normpath(target))
        sub = _Loader(
            target,
            self.overrides,
            self.robot_override,
            self.errors,
            self.used_overrides,
            (*self.chain, self.path),
        ).load()
        if sub is None:
            return None
        return Fallback(sub, when, spec.on_failure)
