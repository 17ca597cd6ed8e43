"""Subtree uses: arguments substituted, bodies expanded in their own scope."""

from __future__ import annotations

from typing import Any

from ...common.errors import Location, did_you_mean
from ...common.yamlsrc import LList, LMap, key_loc_of, loc_of
from ..model import (
    SubtreeSpec,
)
from .specs import _SUBST_RE, NodeSpec, _lmap, _Scope, _Subtree, check_param_value


class Subtrees:
    """Expands each use of a subtree in its own scope, with its arguments substituted."""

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
