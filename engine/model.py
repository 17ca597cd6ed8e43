"""The mission file format as pydantic models: the loader validates with them and `shelterbot
schema` turns the same models into a JSON Schema."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .blackboard import TYPE_NAMES

KeyType = Literal[TYPE_NAMES]  # type: ignore[valid-type]
Node = Any  # a node mapping, checked node by node by the loader (see NODE_FIELDS)


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class ParamSpec(Strict):
    """A typed tunable; `--set name=value` overrides its default."""

    type: Literal["bool", "int", "float", "str"]
    default: bool | int | float | str
    description: str = ""
    min: float | None = None
    max: float | None = None
    choices: list[bool | int | float | str] | None = None
    unit: str | None = None


class KeySpec(Strict):
    """A declared blackboard key. `carry: true` keeps its value across a switch to the fallback."""

    type: KeyType
    default: Any = None
    description: str = ""
    carry: bool = False


class RoundSpec(Strict):
    """The round: its length, and when the hopper is deployed whatever it holds."""

    duration_s: float = Field(600.0, gt=0, description="length of the round")
    deploy_before_end_s: float = Field(
        60.0, ge=0, description="deploy_due becomes true this long before the end of the round"
    )


class FallbackSpec(Strict):
    """Another mission to switch to, and when."""

    mission: str = Field(description="the fallback mission file, relative to this file")
    when: str | None = Field(None, description="switch when this blackboard condition holds")
    on_failure: bool = Field(True, description="also switch when this mission's root fails")


class SubtreeSpec(Strict):
    """A named reusable tree. `${args.NAME}` inside it stands for a bound parameter."""

    description: str = ""
    params: dict[str, ParamSpec] = {}
    tree: Node


class MissionFile(Strict):
    """A mission file's top level."""

    mission: str = Field(description="the mission's name")
    description: str = ""
    robot: str = Field("rss2015", description="the robot profile this mission needs (name or .yaml path)")
    round: RoundSpec = RoundSpec()
    params: dict[str, ParamSpec] = {}
    blackboard: dict[str, KeySpec] = {}
    include: list[str] = []
    subtrees: dict[str, SubtreeSpec] = {}
    tree: Node
    fallback: FallbackSpec | None = None


class IncludeFile(Strict):
    """A file of shared subtrees (and the blackboard keys they use), pulled in with `include:`."""

    description: str = ""
    blackboard: dict[str, KeySpec] = {}
    include: list[str] = []
    subtrees: dict[str, SubtreeSpec] = {}


# ---- node kinds other than leaves ---------------------------------------------------------------


class NodeFields(Strict):
    name: str | None = Field(None, description="a name for the trace and the viewer")


class SequenceFields(NodeFields):
    """Tick children in order until one fails. With memory, a running child resumes next tick."""

    memory: bool = True
    children: list[Node] = Field(min_length=1)


class SelectorFields(NodeFields):
    """Tick children in order until one succeeds. Without memory, higher priorities are re-checked
    every tick (reactive)."""

    memory: bool = False
    children: list[Node] = Field(min_length=1)


class ParallelFields(NodeFields):
    """Tick all children every tick. Succeeds when all / one / the selected children succeed."""

    policy: Literal["all", "one", "selected"] = "all"
    synchronise: bool = Field(True, description="successful children are not ticked again")
    selected: list[str] = Field([], description="names of the children that must succeed (policy: selected)")
    children: list[Node] = Field(min_length=1)

    @model_validator(mode="after")
    def _selected_needs_policy(self) -> ParallelFields:
        if self.policy == "selected" and not self.selected:
            raise ValueError("policy 'selected' needs a non-empty 'selected' list of child names")
        return self


class TimeoutFields(NodeFields):
    """Fail, halting the child, when it runs longer than `seconds`."""

    seconds: float = Field(gt=0, json_schema_extra={"unit": "s"})
    child: Node


class RetryFields(NodeFields):
    """Run the child again after a failure, up to `attempts` times in all."""

    attempts: int = Field(ge=1)
    child: Node


class RecoveryFields(NodeFields):
    """Run the child; when it fails, run `recover` and try the child again, `retries` times in all
    (Nav2's RecoveryNode). It stands for retry(selector(child, sequence "recover"(recover, fail)))."""

    retries: int = Field(ge=1)
    child: Node
    recover: Node


class RepeatFields(NodeFields):
    """Run the child again after each success, `times` successes in all (-1: for ever)."""

    times: int = Field(-1, ge=-1)
    child: Node


class InverterFields(NodeFields):
    """Success becomes failure and failure success."""

    child: Node


class OneShotFields(NodeFields):
    """Run the child to completion once, then keep reporting that result."""

    policy: Literal["on_success", "on_completion"] = "on_success"
    child: Node


class GuardFields(NodeFields):
    """Run the child only while `condition` holds; halt it and fail when it stops holding."""

    condition: str
    child: Node


class RateFields(NodeFields):
    """Tick the child at most `hz` times a second, reporting its last status in between."""

    hz: float = Field(gt=0, json_schema_extra={"unit": "Hz"})
    child: Node


class ConditionFields(NodeFields):
    """Succeed when a blackboard expression holds, fail otherwise. Short form: `condition: "expr"`."""

    expr: str


class SubtreeFields(NodeFields):
    """Use a named subtree, binding its parameters and renaming its blackboard keys."""

    use: str
    params: dict[str, Any] = {}
    remap: dict[str, str] = Field({}, description="{key inside the subtree: key of the caller}")


COMPOSITES = {"sequence": SequenceFields, "selector": SelectorFields, "parallel": ParallelFields}
DECORATORS = {
    "timeout": TimeoutFields,
    "retry": RetryFields,
    "repeat": RepeatFields,
    "inverter": InverterFields,
    "one_shot": OneShotFields,
    "guard": GuardFields,
    "rate": RateFields,
}
NODE_FIELDS: dict[str, type[NodeFields]] = {
    **COMPOSITES,
    **DECORATORS,
    "condition": ConditionFields,
    "subtree": SubtreeFields,
    "recovery": RecoveryFields,
}
SPECIAL_KINDS = ("set",)  # `set: {key: value | {expr: "..."}}`: its keys are blackboard keys
