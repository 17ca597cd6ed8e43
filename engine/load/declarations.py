"""A mission's declarations: its robot, blackboard keys, parameters and subtrees."""

from __future__ import annotations

import re
from typing import Any

from pydantic import ValidationError

from ...common.errors import COMMAND_LINE, Location, UserError
from ...common.yamlsrc import LMap, key_loc_of, loc_of
from ...hal.profiles import load_profile
from ..blackboard import KeyDecl, type_accepts
from ..model import (
    KeySpec,
    ParamSpec,
    SubtreeSpec,
)
from .specs import _Subtree, check_param_value, parse_param_text


class Declarations:
    """Checks the declarations: the robot profile, blackboard keys, parameters and subtree definitions."""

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
