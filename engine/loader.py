"""Load a mission file: read it, pull in its includes, expand subtrees, and check everything.

Every problem found is collected, each with its file, line and column, and raised together as one
`UserError`. The result is a `Mission`: a tree of checked `NodeSpec`s that `builder` turns into
py_trees behaviours. Nothing here touches the HAL.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from pydantic import BaseModel, TypeAdapter, ValidationError

from ..common.errors import Diagnostic, Location, UserError, did_you_mean
from ..common.yamlsrc import LList, LMap, key_loc_of, load_yaml_file, loc_of, location_of_path, validation_diagnostics
from ..hal.profiles import RobotProfile, load_profile
from .blackboard import BUILTIN_KEYS, KeyDecl, readable_as, type_accepts, writable_as
from .expressions import Expression, ExpressionError, compile_expression
from .model import (
    COMPOSITES,
    DECORATORS,
    NODE_FIELDS,
    SPECIAL_KINDS,
    IncludeFile,
    KeySpec,
    MissionFile,
    ParamSpec,
    RoundSpec,
    SubtreeSpec,
)
from .registry import Leaf, leaves

_SUBST_RE = re.compile(r"\$\{\s*(params|args)\.([A-Za-z_][A-Za-z0-9_]*)\s*\}")
_FIELD_NAMES = sorted(
    {
        n
        for m in (MissionFile, ParamSpec, KeySpec, RoundSpec, SubtreeSpec, *NODE_FIELDS.values())
        for n in m.model_fields
    }
)
COMMAND_LINE = "<command line>"
LIBRARY_PREFIX = "shelterbot:"  # include: [shelterbot:shared/collect.yaml] pulls in the bundled shared subtrees
BUNDLED_MISSIONS = Path(__file__).resolve().parent.parent / "missions"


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


@cache
def _adapter(model: type[BaseModel], name: str) -> TypeAdapter:
    return TypeAdapter(model.model_fields[name].annotation)


class _Loader:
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

    # ---- reporting ---------------------------------------------------------------------------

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

    # ---- the file ----------------------------------------------------------------------------

    def read(self, path: Path, display: str) -> LMap | None:
        try:
            data, errs = load_yaml_file(path, display)
        except UserError as exc:
            self.errors.extend(exc.diagnostics)
            return None
        self.errors.extend(errs)
        self.files.append(display)
        if data is None and not errs:
            self.error(Location(display, 1, 1), "empty-file", "the file is empty")
        if data is not None and not isinstance(data, LMap):
            self.error(Location(display, 1, 1), "not-a-mapping", "the file must be a mapping of sections")
            return None
        return data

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
        if "tree" in data:
            tree = self.node(data["tree"], loc_of(data, "tree", data.loc), scope)
        for sub in list(self.subtrees.values()):
            if not sub.used and sub.spec is not None:  # check unused subtrees too, with their defaults
                self.expand(sub, {}, {}, loc_of(sub.raw, "tree", sub.raw.loc), scope)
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

    def key_specs(self, data: LMap, top: dict) -> dict[str, KeySpec]:
        """The blackboard declarations; when the section as a whole failed to validate, the keys that
        are fine on their own, so that one bad entry does not make every use of the others an error."""
        if "blackboard" in top or not isinstance(data.get("blackboard"), dict):
            return top.get("blackboard") or {}
        specs = {}
        for name, raw in data["blackboard"].items():
            try:
                specs[name] = KeySpec.model_validate(raw)
            except ValidationError:
                pass  # already reported with the section
        return specs

    def load_profile(self, data: LMap, top: dict) -> None:
        name = self.robot_override or top.get("robot") or "rss2015"
        try:
            self.profile = load_profile(name, relative_to=self.path.parent)
        except UserError as exc:
            loc = loc_of(data, "robot", data.loc) if not self.robot_override else Location(COMMAND_LINE, 1, 1)
            for d in exc.diagnostics:
                self.error(loc if d.location.file in ("<robot>", name) else d.location, d.kind, d.message, d.hint)

    def declare_keys(self, raw: Any, specs: dict[str, KeySpec], display: str) -> None:
        for name, spec in specs.items():
            where = key_loc_of(raw, name, Location(display, 1, 1))
            if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", name) or name.startswith("__"):
                self.error(where, "bad-key-name", f"'{name}' is not a valid blackboard key name")
                continue
            known = self.keys.get(name)
            if known is not None and known.builtin:
                self.error(where, "duplicate-key-decl", f"'{name}' is a built-in blackboard key")
                continue
            if known is not None and known.type != spec.type:
                self.error(
                    where,
                    "duplicate-key-decl",
                    f"'{name}' is declared again as {spec.type}, was {known.type}",
                )
                continue
            if spec.default is not None and not type_accepts(spec.type, spec.default):
                dloc = loc_of(raw.get(name) if isinstance(raw, dict) else None, "default", where)
                self.error(dloc, "bad-default", f"default {spec.default!r} of '{name}' is not a {spec.type}")
                continue
            self.keys[name] = KeyDecl(name, spec.type, spec.default, spec.description, spec.carry)

    def declare_params(self, data: LMap, specs: dict[str, ParamSpec]) -> None:
        raw = data.get("params")
        for name, spec in specs.items():
            where = loc_of(raw, name, data.loc)
            value = spec.default
            problem = check_param_value(spec, value)
            if problem:
                self.error(loc_of(raw.get(name), "default", where), "bad-param", f"param '{name}': default {problem}")
            if name in self.overrides:
                self.used_overrides.add(name)
                parsed, problem = parse_param_text(spec, self.overrides[name])
                if problem:
                    self.error(Location(COMMAND_LINE, 1, 1), "bad-override", f"--set {name}: {problem}")
                else:
                    value = parsed
            self.params[name] = value

    def add_subtrees(self, data: LMap, specs: dict[str, SubtreeSpec], display: str) -> None:
        raw = data.get("subtrees")
        if not isinstance(raw, LMap):
            return
        for name, body in raw.items():
            where = key_loc_of(raw, name, data.loc)
            if name in self.subtrees:
                other = self.subtrees[name]
                first = other.raw.loc if isinstance(other.raw, LMap) else Location(other.file, 1, 1)
                self.error(
                    where,
                    "duplicate-name",
                    f"subtree '{name}' is defined twice",
                    f"the other one is at {first}",
                )
                continue
            if isinstance(body, LMap):
                self.subtrees[name] = _Subtree(name, specs.get(name), body, display)

    def include(self, data: LMap, paths: list[str], owner: Path, seen: set[Path] | None = None) -> None:
        seen = seen if seen is not None else {self.path.resolve()}
        raw = data.get("include")
        for i, rel in enumerate(paths):
            where = loc_of(raw, i, data.loc)
            if rel.startswith(LIBRARY_PREFIX):  # the bundled shared subtrees, from a mission anywhere
                target = (BUNDLED_MISSIONS / rel[len(LIBRARY_PREFIX) :]).resolve()
                root = BUNDLED_MISSIONS.resolve()
            else:
                target = (owner.parent / rel).resolve()
                in_library = owner.resolve().is_relative_to(BUNDLED_MISSIONS.resolve())
                root = BUNDLED_MISSIONS.resolve() if in_library else self.root  # library files include each other
            if not target.is_relative_to(root):
                self.error(
                    where,
                    "include-outside",
                    f"include '{rel}' leaves the mission's folder {self.root}",
                    "keep shared subtrees in the mission's folder or below it; the bundled ones are "
                    "included as shelterbot:shared/collect.yaml",
                )
                continue
            if target in seen:
                continue
            seen.add(target)
            if not target.exists():
                self.error(where, "include-missing", f"included file '{rel}' does not exist")
                continue
            display = rel if rel.startswith(LIBRARY_PREFIX) else os.path.normpath(owner.parent / rel)
            inc = self.read(target, display)
            if inc is None:
                continue
            section = self.validate(IncludeFile, inc, "an included file") or {}
            self.declare_keys(inc.get("blackboard"), section.get("blackboard") or {}, display)
            self.add_subtrees(inc, section.get("subtrees") or {}, display)
            self.include(inc, section.get("include") or [], target, seen)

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

    # ---- nodes -------------------------------------------------------------------------------

    def node(self, raw: Any, where: Location, scope: _Scope) -> NodeSpec | None:
        if isinstance(raw, str) and raw in self.leaf_kinds:
            raw_value, kind, loc = None, raw, where
        elif isinstance(raw, LMap) and len(raw) == 1:
            kind = next(iter(raw))
            raw_value, loc = raw[kind], raw.key_loc[kind]
        elif isinstance(raw, LMap) and len(raw) > 1:
            kinds = [k for k in raw if k in NODE_FIELDS or k in self.leaf_kinds or k in SPECIAL_KINDS]
            hint = (
                f"put '{', '.join(k for k in raw if k not in kinds)}' inside the '{kinds[0]}:' mapping"
                if len(kinds) == 1
                else "write each node as its own list item"
            )
            self.error(raw.loc, "bad-node", f"a node is a mapping with one kind, found {', '.join(raw)}", hint)
            return None
        else:
            self.error(
                where,
                "bad-node",
                "expected a node: a mapping such as `sequence: {children: [...]}`",
                "a node is written `KIND: {fields}`; `shelterbot skills` lists the leaves",
            )
            return None
        if kind in COMPOSITES or kind in DECORATORS:
            return self.branch(kind, raw_value, loc, scope)
        if kind == "condition":
            return self.condition(raw_value, raw, loc, scope)
        if kind == "set":
            return self.assignment(raw_value, raw, loc, scope)
        if kind == "subtree":
            return self.subtree_use(raw_value, raw, loc, scope)
        if kind in self.leaf_kinds:
            return self.leaf(kind, raw_value, raw, loc, scope)
        choices = [*NODE_FIELDS, *SPECIAL_KINDS, *self.leaf_kinds]
        hint = did_you_mean(kind, choices) or "run `shelterbot skills` for the list of leaves"
        label = "leaf or node kind" if kind[:1].isupper() else "node kind"
        self.error(loc, "unknown-node", f"unknown {label} '{kind}'", hint)
        return None

    def fields(self, kind: str, value: Any, loc: Location, scope: _Scope) -> tuple[LMap | None, dict | None]:
        if not isinstance(value, LMap):
            self.error(
                loc,
                "bad-node",
                f"'{kind}' takes a mapping of fields",
                f"fields of {kind}: {', '.join(NODE_FIELDS[kind].model_fields)}",
            )
            return None, None
        failures = self.substitution_failures
        value = self.substitute(value, scope, skip=("children", "child"))
        if self.substitution_failures > failures:
            return value, None
        return value, self.validate(NODE_FIELDS[kind], value, f"'{kind}'")

    def branch(self, kind: str, value: Any, loc: Location, scope: _Scope) -> NodeSpec | None:
        value, checked = self.fields(kind, value, loc, scope)
        if value is None:
            return None
        children: list[NodeSpec | None] = []
        if kind in COMPOSITES:
            raw_children = value.get("children")
            if isinstance(raw_children, LList):
                children = [self.node(c, raw_children.item_loc[i], scope) for i, c in enumerate(raw_children)]
        elif "child" in value:
            children = [self.node(value["child"], loc_of(value, "child", loc), scope)]
        if checked is None or any(c is None for c in children) or not _complete(NODE_FIELDS[kind], checked):
            return None
        try:
            model = NODE_FIELDS[kind].model_validate(value)
        except ValidationError as exc:  # cross-field rules, once the fields themselves are fine
            self.pydantic_errors(value, exc, f"'{kind}'")
            return None
        spec = NodeSpec(kind, model.name or kind, loc, model, children=children)  # type: ignore[arg-type]
        if kind == "guard":
            spec.expression = self.expression(model.condition, loc_of(value, "condition", loc), scope)
            if spec.expression is None:
                return None
        if kind == "parallel" and model.policy == "selected":
            names = {c.name for c in spec.children}
            for sel in model.selected:
                if sel not in names:
                    self.error(
                        loc_of(value, "selected", loc),
                        "unknown-child",
                        f"parallel: no child named '{sel}'",
                        did_you_mean(sel, names),
                    )
        return spec

    def condition(self, value: Any, raw: LMap, loc: Location, scope: _Scope) -> NodeSpec | None:
        if isinstance(value, str):
            text, name, text_loc = value, None, loc_of(raw, "condition", loc)
        else:
            value, checked = self.fields("condition", value, loc, scope)
            if not checked or "expr" not in checked:
                return None
            text, name, text_loc = checked["expr"], checked.get("name"), loc_of(value, "expr", loc)
        expression = self.expression(text, text_loc, scope)
        if expression is None:
            return None
        return NodeSpec("condition", name or text, loc, expression=expression)

    def assignment(self, value: Any, raw: LMap, loc: Location, scope: _Scope) -> NodeSpec | None:
        if not isinstance(value, LMap) or not value:
            self.error(
                loc,
                "bad-node",
                "'set' takes a mapping of blackboard keys to values",
                "for example `set: {blocks_stored: 0, count: {expr: count + 1}}`",
            )
            return None
        value = self.substitute(value, scope)
        assignments, ok = [], True
        for name, item in value.items():
            key = scope.remap(name)
            kloc = value.key_loc[name]
            decl = self.keys.get(key)
            if decl is None:
                self.error(
                    kloc,
                    "undeclared-key",
                    f"set: blackboard key '{key}' is not declared",
                    did_you_mean(key, self.keys) or "declare it under blackboard:",
                )
                ok = False
                continue
            if decl.builtin:
                self.error(kloc, "read-only-key", f"set: '{key}' is a built-in key and cannot be written")
                ok = False
                continue
            if isinstance(item, LMap) and set(item) == {"expr"}:
                expression = self.expression(item["expr"], loc_of(item, "expr", kloc), scope)
                ok = ok and expression is not None
                assignments.append((key, expression))
            elif not type_accepts(decl.type, item):
                self.error(
                    loc_of(value, name, kloc),
                    "key-type",
                    f"set: '{key}' is declared {decl.type}, got {item!r}",
                )
                ok = False
            else:
                assignments.append((key, float(item) if decl.type == "float" else item))
        if not ok:
            return None
        return NodeSpec("set", "set " + ", ".join(k for k, _ in assignments), loc, assignments=assignments)

    def leaf(self, kind: str, value: Any, raw: Any, loc: Location, scope: _Scope) -> NodeSpec | None:
        cls = self.leaf_kinds[kind]
        if value is None:
            args_raw: Any = LMap()
            args_raw.loc, args_raw.key_loc, args_raw.val_loc = loc, {}, {}
        elif isinstance(value, LMap):
            args_raw = value
        elif cls.shorthand is not None:
            args_raw = LMap({cls.shorthand: value})
            args_raw.loc, args_raw.key_loc = loc, {cls.shorthand: loc}
            args_raw.val_loc = {cls.shorthand: loc_of(raw, kind, loc)} if isinstance(raw, LMap) else {}
        else:
            self.error(loc, "bad-node", f"leaf '{kind}' takes a mapping of arguments")
            return None
        failures = self.substitution_failures
        args_raw = self.substitute(args_raw, scope)
        if self.substitution_failures > failures:
            return None  # already reported; checking the arguments would only repeat it
        name = args_raw.pop("name", None)
        remap = args_raw.pop("remap", None) or {}
        ok = True
        try:
            args = cls.Args.model_validate(args_raw)
        except ValidationError as exc:
            self.leaf_arg_errors(kind, cls, args_raw, exc, loc)
            args, ok = None, False
        ports = {**cls.reads, **cls.writes}
        optional = {p: t for p, t in cls.optional_reads.items() if p not in ports}
        if not isinstance(remap, dict):
            self.error(loc, "bad-value", f"leaf '{kind}': remap must map port names to blackboard keys")
            remap, ok = {}, False
        for port in remap:
            if port not in ports and port not in optional:
                self.error(
                    key_loc_of(remap, port, loc),
                    "unknown-port",
                    f"leaf '{kind}' has no port '{port}'",
                    did_you_mean(port, {**ports, **optional}) or f"ports: {', '.join({**ports, **optional}) or 'none'}",
                )
                ok = False
        keys = {port: scope.remap(str(remap.get(port, port))) for port in ports}
        for port, wanted in optional.items():  # bound when declared, and then read as declared
            key = scope.remap(str(remap.get(port, port)))
            decl = self.keys.get(key)
            if decl is None:
                continue
            keys[port] = key
            if not readable_as(decl.type, wanted):
                self.error(loc, "key-type", f"leaf '{kind}' reads '{key}' as {wanted}, but it is declared {decl.type}")
                ok = False
        for port, key in keys.items():
            decl = self.keys.get(key)
            if decl is None:
                self.error(
                    loc,
                    "undeclared-key",
                    f"leaf '{kind}' uses blackboard key '{key}', which is not declared",
                    did_you_mean(key, self.keys)
                    or f"declare it under blackboard: as {cls.writes.get(port) or cls.reads.get(port)}",
                )
                ok = False
                continue
            if port in cls.reads and not readable_as(decl.type, cls.reads[port]):
                self.error(
                    loc,
                    "key-type",
                    f"leaf '{kind}' reads '{key}' as {cls.reads[port]}, but it is declared {decl.type}",
                )
                ok = False
            if port in cls.writes:
                if decl.builtin:
                    self.error(loc, "read-only-key", f"leaf '{kind}' writes built-in key '{key}'")
                    ok = False
                elif not writable_as(decl.type, cls.writes[port]):
                    self.error(
                        loc,
                        "key-type",
                        f"leaf '{kind}' writes '{key}' as {cls.writes[port]}, but it is declared {decl.type}",
                    )
                    ok = False
        if self.profile is not None:
            missing = sorted(c for c in cls.capabilities if not self.profile.has(c))
            if missing:
                self.error(
                    loc,
                    "capability",
                    f"leaf '{kind}' needs {', '.join(missing)}, which robot '{self.profile.name}' does not have",
                    "pick a robot profile that has it (robot: / --robot), or another leaf",
                )
                ok = False
        if not ok:
            return None
        return NodeSpec(kind, name or kind, loc, args, leaf=cls, keys=keys)

    def leaf_arg_errors(self, kind: str, cls: type[Leaf], data: LMap, exc: ValidationError, loc: Location):
        fields = cls.Args.model_fields
        for err in exc.errors():
            path = tuple(err["loc"])
            name = str(path[0]) if path else ""
            if err["type"] == "missing":
                info = fields.get(name)
                unit = ""
                if info is not None and isinstance(info.json_schema_extra, dict) and info.json_schema_extra.get("unit"):
                    unit = f" in {info.json_schema_extra['unit']}"
                self.error(
                    loc,
                    "missing-arg",
                    f"leaf '{kind}' needs argument '{name}'",
                    f"add {name}: <{_annotation(info)}{unit}>",
                )
            elif err["type"] == "extra_forbidden":
                self.error(
                    key_loc_of(data, name, loc),
                    "unknown-arg",
                    f"leaf '{kind}' has no argument '{name}'",
                    did_you_mean(name, fields) or f"arguments: {', '.join(fields) or 'none'}",
                )
            else:
                info = fields.get(name)
                self.error(
                    location_of_path(data, path, loc),
                    "bad-arg",
                    f"leaf '{kind}' argument '{name}': {err['msg']}",
                    f"expected {_annotation(info)}" if info else "",
                )

    def subtree_use(self, value: Any, raw: LMap, loc: Location, scope: _Scope) -> NodeSpec | None:
        if isinstance(value, str):
            value = _lmap({"use": value}, loc, loc_of(raw, "subtree", loc))
        value, checked = self.fields("subtree", value, loc, scope)
        if not checked or "use" not in checked:
            return None
        name = checked["use"]
        sub = self.subtrees.get(name)
        if sub is None:
            self.error(
                loc_of(value, "use", loc),
                "unknown-subtree",
                f"no subtree named '{name}'",
                did_you_mean(name, self.subtrees) or "define it under subtrees: or include its file",
            )
            return None
        if name in scope.stack:
            cycle = " -> ".join((*scope.stack[scope.stack.index(name) :], name))
            self.error(
                loc_of(value, "use", loc),
                "subtree-cycle",
                f"subtree cycle: {cycle}",
                "a subtree cannot use itself, directly or through others",
            )
            return None
        child = self.expand(
            sub, checked.get("params") or {}, checked.get("remap") or {}, loc, scope, value.get("params")
        )
        if child is None:
            return None
        return NodeSpec("subtree", checked.get("name") or name, loc, checked, children=[child])

    def expand(
        self, sub: _Subtree, params: dict, remap: dict, loc: Location, scope: _Scope, raw_params: Any = None
    ) -> NodeSpec | None:
        sub.used = True
        if sub.spec is None:
            self.validate(SubtreeSpec, sub.raw, f"subtree '{sub.name}'")
            return None
        args, ok = {}, True
        for pname, pspec in sub.spec.params.items():
            args[pname] = pspec.default
        for pname, pvalue in params.items():
            ploc = loc_of(raw_params, pname, loc)
            pspec = sub.spec.params.get(pname)
            if pspec is None:
                self.error(
                    key_loc_of(raw_params, pname, loc),
                    "unknown-param",
                    f"subtree '{sub.name}' has no parameter '{pname}'",
                    did_you_mean(pname, sub.spec.params) or f"parameters: {', '.join(sub.spec.params) or 'none'}",
                )
                ok = False
                continue
            problem = check_param_value(pspec, pvalue)
            if problem:
                self.error(ploc, "bad-param", f"subtree '{sub.name}' parameter '{pname}': {problem}")
                ok = False
                continue
            args[pname] = float(pvalue) if pspec.type == "float" else pvalue
        if not ok:
            return None
        outer = scope.remap
        renamed = {str(inner): outer(str(key)) for inner, key in remap.items()}
        inner_scope = _Scope(
            sub.file,
            args=args,
            remap=lambda k, _r=renamed, _o=outer: _r[k] if k in _r else _o(k),
            stack=(*scope.stack, sub.name),
        )
        return self.node(sub.raw.get("tree"), loc_of(sub.raw, "tree", sub.raw.loc), inner_scope)

    # ---- values ------------------------------------------------------------------------------

    def expression(self, text: Any, loc: Location, scope: _Scope) -> Expression | None:
        if not isinstance(text, str):
            self.error(loc, "bad-expression", "a condition must be a string expression")
            return None

        def resolve(name: str, namespace: str | None) -> tuple[str, Any]:
            if namespace == "params":
                if name not in self.params:
                    raise ExpressionError(f"unknown parameter 'params.{name}'", 0, did_you_mean(name, self.params))
                return "const", self.params[name]
            if namespace == "args":
                if scope.args is None or name not in scope.args:
                    raise ExpressionError(
                        f"unknown subtree parameter 'args.{name}'", 0, did_you_mean(name, scope.args or {})
                    )
                return "const", scope.args[name]
            key = scope.remap(name)
            if key not in self.keys:
                raise ExpressionError(
                    f"blackboard key '{key}' is not declared",
                    0,
                    did_you_mean(key, self.keys) or "declare it under blackboard:",
                )
            return "key", key

        try:
            return compile_expression(text, resolve)
        except ExpressionError as exc:
            self.error(Location(loc.file, loc.line, loc.col + exc.offset), "bad-expression", exc.message, exc.hint)
            return None

    def substitute(self, data: LMap, scope: _Scope, skip: tuple[str, ...] = ()) -> LMap:
        """Replace `${params.NAME}` and `${args.NAME}` in a node's own values (not its children)."""
        out = _lmap({}, data.loc)
        out.key_loc, out.val_loc = dict(data.key_loc), dict(data.val_loc)
        for key, value in data.items():
            out[key] = value if key in skip else self._subst(value, loc_of(data, key, data.loc), scope)
        return out

    def _subst(self, value: Any, loc: Location, scope: _Scope) -> Any:
        if isinstance(value, str) and "${" in value:
            whole = _SUBST_RE.fullmatch(value.strip())
            if whole:
                return self._lookup(whole.group(1), whole.group(2), loc, scope)
            return _SUBST_RE.sub(lambda m: str(self._lookup(m.group(1), m.group(2), loc, scope)), value)
        if isinstance(value, LMap):
            return self.substitute(value, scope)
        if isinstance(value, LList):
            out = LList(self._subst(v, value.item_loc[i], scope) for i, v in enumerate(value))
            out.loc, out.item_loc = value.loc, value.item_loc
            return out
        return value

    def _lookup(self, namespace: str, name: str, loc: Location, scope: _Scope) -> Any:
        table = self.params if namespace == "params" else (scope.args or {})
        if name not in table:
            self.substitution_failures += 1
            where = "mission parameter" if namespace == "params" else "subtree parameter"
            self.error(
                loc,
                "unknown-param",
                f"${{{namespace}.{name}}}: no {where} '{name}'",
                did_you_mean(name, table)
                or f"declare it under {'params' if namespace == 'params' else 'the subtree params'}:",
            )
            return None
        return table[name]


def check_param_value(spec: ParamSpec, value: Any) -> str:
    """Why `value` does not fit `spec`, or an empty string when it does."""
    types = {"bool": (bool,), "int": (int,), "float": (int, float), "str": (str,)}
    if not isinstance(value, types[spec.type]) or (spec.type in ("int", "float") and isinstance(value, bool)):
        return f"expected {spec.type}, got {value!r}"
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


def _complete(model: type[BaseModel], checked: dict) -> bool:
    return all(n in checked for n, f in model.model_fields.items() if f.is_required())


def _annotation(info: Any) -> str:
    if info is None:
        return "value"
    ann = info.annotation
    return ann.__name__ if isinstance(ann, type) else str(ann).replace("typing.", "")
