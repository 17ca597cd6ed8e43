"""Built-in leaves (`wait`, `log`, `succeed`, `fail`), the `condition` and `set` nodes, and the
decorators that need the HAL clock or a condition (`timeout`, `rate`, `guard`).

py_trees' own Timeout and Timer read `time.monotonic()`; ours read the HAL clock so a simulated
round runs faster than real time and gives the same result every time.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any, Literal

import py_trees

from .expressions import Expression
from .registry import Leaf, LeafArgs, RunContext, Status, arg, register

_FIELD_RE = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)\}")


class WaitArgs(LeafArgs):
    seconds: float = arg(unit="s", description="how long to wait", ge=0)


@register
class Wait(Leaf):
    """Keep running for a number of seconds of HAL time, then succeed."""

    kind = "wait"
    Args = WaitArgs
    shorthand = "seconds"
    category = "built-in"

    def start(self) -> None:
        self.end_time = self.ctx.clock.now() + self.args.seconds

    def step(self) -> Status:
        return Status.SUCCESS if self.ctx.clock.now() >= self.end_time else Status.RUNNING


class LogArgs(LeafArgs):
    message: str = arg(description="text to log; {key} is replaced by that blackboard key's value")
    level: Literal["debug", "info", "warning", "error"] = arg("info", description="log level")


@register
class Log(Leaf):
    """Write a message to the log and the trace, then succeed."""

    kind = "log"
    Args = LogArgs
    shorthand = "message"
    category = "built-in"

    def step(self) -> Status:
        values = self._values
        text = _FIELD_RE.sub(lambda m: str(values.get(m.group(1), m.group(0))), self.args.message)
        self.ctx.log(self.args.level, text, self.name)
        return Status.SUCCESS


@register
class Succeed(Leaf):
    """Succeed at once."""

    kind = "succeed"
    category = "built-in"

    def step(self) -> Status:
        return Status.SUCCESS


@register
class Fail(Leaf):
    """Fail at once."""

    kind = "fail"
    category = "built-in"

    def step(self) -> Status:
        return Status.FAILURE


class Condition(py_trees.behaviour.Behaviour):
    """Succeeds while a blackboard expression holds, fails otherwise (never runs)."""

    def __init__(self, name: str, expression: Expression, ctx: RunContext):
        super().__init__(name)
        self.expression = expression
        self.ctx = ctx
        self._values = ctx.blackboard.values

    def update(self) -> Status:
        try:
            return Status.SUCCESS if self.expression(self._values) else Status.FAILURE
        except Exception as exc:
            self.ctx.leaf_error(self, exc)
            return Status.FAILURE


class SetKeys(py_trees.behaviour.Behaviour):
    """Writes blackboard keys (a literal, or an expression of other keys) and succeeds."""

    def __init__(self, name: str, assignments: list[tuple[str, Any]], ctx: RunContext):
        super().__init__(name)
        self.assignments = assignments
        self.ctx = ctx

    def update(self) -> Status:
        board = self.ctx.blackboard
        try:
            for key, value in self.assignments:
                board.set(key, value(board.values) if isinstance(value, Expression) else _fresh(value))
        except Exception as exc:
            self.ctx.leaf_error(self, exc)
            return Status.FAILURE
        return Status.SUCCESS


def _fresh(value: Any) -> Any:
    return list(value) if isinstance(value, list) else dict(value) if isinstance(value, dict) else value


class Timeout(py_trees.decorators.Decorator):
    """Fails, halting its child, when the child is still running after `seconds` of HAL time."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, seconds: float, clock: Any):
        super().__init__(name=name, child=child)
        self.seconds = seconds
        self.clock = clock
        self.finish_time = 0.0

    def initialise(self) -> None:
        self.finish_time = self.clock.now() + self.seconds

    def update(self) -> Status:
        if self.decorated.status == Status.RUNNING and self.clock.now() >= self.finish_time:
            self.feedback_message = "timed out"
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        return self.decorated.status


class Rate(py_trees.decorators.Decorator):
    """Ticks its child at most `hz` times a second; in between it reports the child's last status.

    The replanning idiom: `rate: {hz: 1, child: plan}` replans once a second while the path is followed.
    """

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, hz: float, clock: Any):
        super().__init__(name=name, child=child)
        self.period = 1.0 / hz
        self.clock = clock
        self.next_time = float("-inf")
        self.last = Status.INVALID

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        now = self.clock.now()
        if now >= self.next_time:
            self.next_time = now + self.period
            yield from super().tick()
            self.last = self.status
        else:
            self.status = self.last
            yield self

    def update(self) -> Status:
        return self.decorated.status

    def stop(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.next_time = float("-inf")
            self.last = Status.INVALID
        super().stop(new_status)


class Guard(py_trees.decorators.Decorator):
    """Runs its child only while a condition holds; when it stops holding the child is halted and
    the guard fails (py_trees' EternalGuard, with a mission expression as the condition)."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, expression: Expression, ctx: RunContext):
        super().__init__(name=name, child=child)
        self.expression = expression
        self.ctx = ctx
        self._values = ctx.blackboard.values

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        try:
            holds = bool(self.expression(self._values))
        except Exception as exc:
            self.ctx.leaf_error(self, exc)
            holds = False
        if not holds:
            self.stop(Status.FAILURE)
            yield self
        else:
            yield from super().tick()

    def update(self) -> Status:
        return self.decorated.status
