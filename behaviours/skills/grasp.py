"""The arm's grasp sequence as a skill over the HAL's arm: close on the block, lift, check the jaws,
move over the hopper's funnel, release. Plain Python; the GraspBlock leaf steps it once a tick."""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

from ...hal.interfaces import Arm, ArmState
from ...hal.profiles import ArmSpec
from .arm import reach

# Arm poses in the robot frame (x forward, z up): the gripper tip's target
POSES = {
    "ready": (0.30, 0.03),  # low in front of the base, jaws open round where a block will come
    "carry": (0.30, 0.35),  # lifted clear of the floor
    "stow": (0.05, 0.45),  # folded up out of the camera's way
}
SETTLE_US = 25.0  # servo read-back this close to the command counts as arrived

GraspEvent = Literal["running", "lifted", "dropped", "released"]


def pose_target(arm: ArmSpec, name: str) -> tuple[float, float]:
    """The gripper tip's target (x forward, z up, robot frame, m) for a named pose."""
    return (arm.funnel_x, arm.funnel_z) if name == "funnel" else POSES[name]


def pose_pulses(arm: ArmSpec, name: str, gripper_us: float) -> tuple[float, float, float] | None:
    """The (shoulder, elbow, gripper) pulses of a named pose, or None when it is out of the arm's reach."""
    p = reach(arm, *pose_target(arm, name))
    return None if p is None else (p.shoulder_us, p.elbow_us, gripper_us)


def settled(state: ArmState, target: tuple[float, float, float]) -> bool:
    """Whether every servo reads back within SETTLE_US of its target (shoulder, elbow, gripper)."""
    got = (state.shoulder_us, state.elbow_us, state.gripper_us)
    return all(abs(a - b) < SETTLE_US for a, b in zip(got, target, strict=True))


class Grasp:
    """One grasp, from the jaws round the block to the release over the funnel.

    `step(now, holding)` advances it once the arm has arrived (and, closing, held `hold_s`); it
    returns "lifted" the tick the lifted block is seen held, "dropped" when it is not (the jaws
    open again), "released" at the end, and "running" otherwise."""

    def __init__(self, arm: Arm, spec: ArmSpec, hold_s: float, now: float):
        self.arm, self.spec, self.hold_s = arm, spec, hold_s
        self.stage, self.stage_t = 0, now
        self.target: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._command("ready", spec.gripper_closed_us)

    def _command(self, pose: str, gripper_us: float) -> None:
        x, z = pose_target(self.spec, pose)
        p = reach(self.spec, x, z)
        self.target = (p.shoulder_us, p.elbow_us, gripper_us)
        self.arm.command(*self.target)

    def arrived(self) -> bool:
        """Whether every servo reads back within SETTLE_US of its command."""
        return settled(self.arm.read(), self.target)

    def step(self, now: float, holding: Callable[[], bool]) -> GraspEvent:
        if not self.arrived() or now - self.stage_t < (self.hold_s if self.stage == 0 else 0.0):
            return "running"
        event: GraspEvent = "running"
        closed, open_ = self.spec.gripper_closed_us, self.spec.gripper_open_us
        if self.stage == 0:  # closed on it: lift
            self._command("carry", closed)
        elif self.stage == 1:  # lifted: is it still in the jaws?
            if not holding():
                self._command("ready", open_)
                return "dropped"
            event = "lifted"
            self._command("funnel", closed)
        elif self.stage == 2:  # over the funnel: let go
            self._command("funnel", open_)
        else:
            return "released"
        self.stage += 1
        self.stage_t = now
        return event
