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
    return {"type": "object", "properties": {key: value}, "required": [key], "additionalProperties": False}


def mission_schema() -> dict:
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
        defs[f"leaf_{kind}"] = schema
        options: list[dict] = [{"$ref": f"#/$defs/leaf_{kind}"}]
        if not schema.get("required"):
            options.append({"type": "null"})
            bare.append(kind)
        if cls.shorthand:
            options.append(schema["properties"][cls.shorthand])
        variants.append(_object(kind, {"anyOf": options}))
    if bare:
        variants.append({"type": "string", "enum": bare})
    defs["Node"] = {"oneOf": variants}

    top = _model(MissionFile, defs)
    top["properties"]["tree"] = _NODE
    if "SubtreeSpec" in defs:
        defs["SubtreeSpec"]["properties"]["tree"] = _NODE
    include = _model(IncludeFile, defs)
    defs["IncludeFile"] = include
    return {
        "$schema": DRAFT,
        "$id": "https://shelterbot.dev/schema/mission.json",
        "title": "shelterbot mission file",
        "anyOf": [{"$ref": "#/$defs/MissionFile"}, {"$ref": "#/$defs/IncludeFile"}],
        "$defs": {**defs, "MissionFile": top},
    }
