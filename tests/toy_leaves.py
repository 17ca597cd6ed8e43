"""Toy leaves for engine tests: small, deterministic, and each with one kind of interface."""

from __future__ import annotations

from shelterbot.engine.registry import Leaf, LeafArgs, Status, arg, register


class CountArgs(LeafArgs):
    step: int = arg(1, description="added each tick")


@register
class ToyCount(Leaf):
    """Adds `step` to its count port each tick and succeeds."""

    kind = "ToyCount"
    Args = CountArgs
    writes = {"count": "int"}
    reads = {"count": "int"}
    category = "test"

    def step(self) -> Status:
        self.write("count", self.read("count") + self.args.step)
        return Status.SUCCESS


class RunForArgs(LeafArgs):
    ticks: int = arg(description="ticks to keep running", ge=0)
    result: str = arg("success", description="success or failure")


@register
class ToyRunFor(Leaf):
    """Runs for a number of ticks, then returns `result`. Records halts in `halts`."""

    kind = "ToyRunFor"
    Args = RunForArgs
    writes = {"halts": "int"}
    reads = {"halts": "int"}
    category = "test"

    def start(self) -> None:
        self.left = self.args.ticks

    def step(self) -> Status:
        if self.left > 0:
            self.left -= 1
            return Status.RUNNING
        return Status.SUCCESS if self.args.result == "success" else Status.FAILURE

    def halt(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.write("halts", self.read("halts") + 1)


class GraspArgs(LeafArgs):
    force: float = arg(2.0, unit="N", description="grip force", ge=0, le=10)


@register
class ToyGrasp(Leaf):
    """Needs an arm; succeeds."""

    kind = "ToyGrasp"
    Args = GraspArgs
    capabilities = frozenset({"arm", "gripper"})
    category = "test"

    def step(self) -> Status:
        return Status.SUCCESS


@register
class ToyReadPose(Leaf):
    """Reads a pose; succeeds when it is set."""

    kind = "ToyReadPose"
    reads = {"pose": "pose"}
    category = "test"

    def step(self) -> Status:
        return Status.SUCCESS if self.read("pose") is not None else Status.FAILURE


@register
class ToyRaise(Leaf):
    """Raises every tick: the engine must turn that into a failure, not a crash."""

    kind = "ToyRaise"
    category = "test"

    def step(self) -> Status:
        raise RuntimeError("toy failure")
