"""A JSON Schema (draft 2020-12) of mission files, generated from the loader's own pydantic models
and the leaf registry, so editors complete and check exactly what the loader accepts."""

from __future__ import annotations

from typing import Any

from .model import NODE_FIELDS, IncludeFile, MissionFile
from .registry import leaves

DRAFT = "https://json-schema.org/draft/2020-12/schema"
_REF = "#/$defs/{model}"
_NODE = {"$ref": "#/$defs/Node"}
_SUBSTITUTION = {
    "type": "string",
    "pattern": r"^\$\{\s*(params|args)\.[A-Za-z_][A-Za-z0-9_]*\s*\}$",
    "description": "a ${params.NAME} or ${args.NAME} substitution",
}


def _model(model: Any, defs: dict) -> dict:
    schema = model.model_json_schema(ref_template=_REF)
    defs.update(schema.pop("$defs", {}))
    return schema


def _allow_substitution(schema: dict) -> None:
    for name, prop in list(schema.get("properties", {}).items()):
        if name not in ("children", "child", "name"):
            schema["properties"][name] = {"anyOf": [prop, _SUBSTITUTION]}


def _object(key: str, value: dict) -> dict:
    """One node kind as the mission writes it, `{kind: fields}`, titled by its kind for editors."""
    return {
        "title": key,
        "type": "object",
        "properties": {key: value},
        "required": [key],
        "additionalProperties": False,
    }


_NAME_MAPS = ("properties", "$defs", "patternProperties")  # their keys are names, not keywords


def _units_into_descriptions(node: Any, names: bool = False) -> None:
    """Move each field's unit (a keyword no JSON Schema validator knows) into its description."""
    if isinstance(node, dict):
        if not names and isinstance(node.get("unit"), str):
            unit = node.pop("unit")
            node["description"] = (str(node.get("description", "")) + f" (unit: {unit})").strip()
        for key, value in node.items():
            _units_into_descriptions(value, names=not names and key in _NAME_MAPS)
    elif isinstance(node, list):
        for value in node:
            _units_into_descriptions(value)


def mission_schema(include_file: bool = False) -> dict:
    """The schema of a mission file, or with `include_file` of a file missions include (its own
    schema: editors offer a mission's fields in a new file, and an include file's in one marked so)."""
    defs: dict[str, Any] = {}
    variants = []
    for kind, model in NODE_FIELDS.items():
        schema = _model(model, defs)
        props = schema.get("properties", {})
        if "children" in props:
            props["children"] = {"type": "array", "items": _NODE, "minItems": 1}
        if "child" in props:
            props["child"] = _NODE
        _allow_substitution(schema)
        schema["title"] = kind
        defs[f"{kind}_node"] = schema
        value: dict = {"$ref": f"#/$defs/{kind}_node"}
        if kind in ("condition", "subtree"):
            value = {"anyOf": [value, {"type": "string"}]}
        variants.append(_object(kind, value))
    variants.append(
        _object(
            "set",
            {
                "type": "object",
                "description": "blackboard keys to write: a literal, or {expr: ...}",
                "minProperties": 1,
            },
        )
    )
    bare = []
    for kind, cls in sorted(leaves().items()):
        schema = _model(cls.Args, defs)
        schema.setdefault("properties", {})
        _allow_substitution(schema)
        schema["properties"]["name"] = {"type": "string"}
        schema["properties"]["remap"] = {
            "type": "object",
            "description": "{port: blackboard key}",
            "additionalProperties": {"type": "string"},
        }
        schema["description"] = (cls.__doc__ or "").strip()
        schema["title"] = kind
        defs[f"leaf_{kind}"] = schema
        options: list[dict] = [{"$ref": f"#/$defs/leaf_{kind}"}]
        if not schema.get("required"):
            options.append({"type": "null"})
            bare.append(kind)
        if cls.shorthand:
            options.append(schema["properties"][cls.shorthand])
        variants.append(_object(kind, {"anyOf": options}))
    if bare:
        variants.append({"title": "a leaf by its kind alone", "type": "string", "enum": bare})
    defs["Node"] = {"oneOf": variants}

    top = _model(MissionFile, defs)
    top["properties"]["tree"] = _NODE
    if "SubtreeSpec" in defs:
        defs["SubtreeSpec"]["properties"]["tree"] = _NODE
    include = _model(IncludeFile, defs)
    defs["IncludeFile"] = include
    out = {
        "$schema": DRAFT,
        "$id": f"https://shelterbot.dev/schema/{'include' if include_file else 'mission'}.json",
        "title": "shelterbot include file" if include_file else "shelterbot mission file",
        "$ref": "#/$defs/IncludeFile" if include_file else "#/$defs/MissionFile",
        "$defs": {**defs, "MissionFile": top},
    }
    _units_into_descriptions(out)
    return out
