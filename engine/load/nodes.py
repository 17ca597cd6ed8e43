"""A mission's nodes: composites, decorators, conditions, assignments and leaves, each checked."""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from ...common.errors import Location, did_you_mean
from ...common.yamlsrc import LList, LMap, key_loc_of, loc_of, location_of_path
from ..blackboard import readable_as, type_accepts, writable_as
from ..expressions import Expression, ExpressionError, compile_expression
from ..model import (
    COMPOSITES,
    DECORATORS,
    NODE_FIELDS,
    SPECIAL_KINDS,
)
from ..registry import Leaf
from .specs import NodeSpec, _annotation, _complete, _llist, _lmap, _Scope

MAX_NODES = 20_000  # nodes in a mission after its subtrees are expanded
MAX_DEPTH = 150  # nodes nested in one another


class TreeTooLarge(Exception):
    """Expansion passed `MAX_NODES`; `stack` is the chain of subtrees it was inside."""

    def __init__(self, where: Location, stack: tuple[str, ...]):
        super().__init__(where)
        self.where, self.stack = where, stack


class TreeTooDeep(Exception):
    """Nodes nested past `MAX_DEPTH`."""

    def __init__(self, where: Location):
        super().__init__(where)
        self.where = where


class Nodes:
    """Checks each node of a tree and turns it into a NodeSpec (leaves against the registry)."""

    def node(self, raw: Any, where: Location, scope: _Scope) -> NodeSpec | None:
        """The node `raw` at `where`; counts it against `MAX_NODES` and its nesting against `MAX_DEPTH`."""
        self.nodes_made = getattr(self, "nodes_made", 0) + 1
        if self.nodes_made > MAX_NODES:
            raise TreeTooLarge(where, scope.stack)
        depth = getattr(self, "node_depth", 0)
        if depth >= MAX_DEPTH:
            raise TreeTooDeep(where)
        self.node_depth = depth + 1
        try:
            return self._node(raw, where, scope)
        finally:
            self.node_depth = depth

    def _node(self, raw: Any, where: Location, scope: _Scope) -> NodeSpec | None:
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
        if kind == "recovery":
            return self.recovery(raw_value, loc, scope)
        if kind in self.leaf_kinds:
            return self.leaf(kind, raw_value, raw, loc, scope)
        choices = [*NODE_FIELDS, *SPECIAL_KINDS, *self.leaf_kinds]
        hint = did_you_mean(kind, choices) or "run `shelterbot skills` for the list of leaves"
        label = "leaf or node kind" if kind[:1].isupper() else "node kind"
        self.error(loc, "unknown-node", f"unknown {label} '{kind}'", hint)
        return None

    def fields(
        self, kind: str, value: Any, loc: Location, scope: _Scope, skip: tuple[str, ...] = ("children", "child")
    ) -> tuple[LMap | None, dict | None]:
        if not isinstance(value, LMap):
            self.error(
                loc,
                "bad-node",
                f"'{kind}' takes a mapping of fields",
                f"fields of {kind}: {', '.join(NODE_FIELDS[kind].model_fields)}",
            )
            return None, None
        failures = self.substitution_failures
        value = self.substitute(value, scope, skip=skip)
        if self.substitution_failures > failures:
            return value, None
        return value, self.validate(NODE_FIELDS[kind], value, f"'{kind}'")

    def recovery(self, value: Any, loc: Location, scope: _Scope) -> NodeSpec | None:
        """`recovery` written out as the nodes it stands for, each checked where the user wrote it."""
        value, checked = self.fields("recovery", value, loc, scope, skip=("child", "recover"))
        if value is None or checked is None or not _complete(NODE_FIELDS["recovery"], checked):
            return None
        recover_loc = loc_of(value, "recover", loc)
        steps = _llist([value["recover"], "fail"], [recover_loc, recover_loc], recover_loc)
        recover = _lmap({"sequence": _lmap({"name": "recover", "children": steps}, recover_loc)}, recover_loc)
        options = _llist([value["child"], recover], [loc_of(value, "child", loc), recover_loc], loc)
        selector = _lmap({"selector": _lmap({"memory": True, "children": options}, loc)}, loc)
        retry = {"attempts": checked["retries"], "child": selector}
        if checked.get("name"):
            retry["name"] = checked["name"]
        return self.node(_lmap({"retry": _lmap(retry, loc)}, loc), loc, scope)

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
            self.error(loc.at(exc.offset), "bad-expression", exc.message, exc.hint)
            return None
