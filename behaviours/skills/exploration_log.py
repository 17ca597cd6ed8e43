"""Which exploration goals the robot has chosen, and which it got to: the goals that count as explored."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class ExplorationLog:
    """The exploration goals in the order chosen. A goal counts as explored once the robot reached it,
    or once its area was chosen `attempts` times without being reached (then it is given up)."""

    reach_m: float = 0.4  # a goal is reached when the robot is this near it at the next choice
    area_m: float = 0.6  # goals this near each other are attempts at one area
    attempts: int = 3
    goals: list[tuple[float, float]] = field(default_factory=list)
    reached: list[bool] = field(default_factory=list)
    # per goal: how many missed goals lie within area_m of it (itself included while missed; read for
    # the missed goals only)
    _missed_near: list[int] = field(default_factory=list, init=False, repr=False)

    def _in_area(self, goal: tuple[float, float]) -> list[int]:
        """The indices of the goals within area_m of `goal`."""
        return [k for k, other in enumerate(self.goals) if math.dist(goal, other) <= self.area_m]

    def choose(self, goal: tuple[float, float]) -> None:
        """Record a new goal, not yet reached."""
        new = (float(goal[0]), float(goal[1]))
        near = self._in_area(new)
        for k in near:
            self._missed_near[k] += 1
        self.goals.append(new)
        self.reached.append(False)
        self._missed_near.append(1 + sum(not self.reached[k] for k in near))

    def settle(self, here: tuple[float, float]) -> None:
        """Mark the last goal reached when the robot stands near it (call before choosing the next)."""
        if self.goals and not self.reached[-1] and math.dist(self.goals[-1], here) <= self.reach_m:
            self.reached[-1] = True
            for k in self._in_area(self.goals[-1]):
                self._missed_near[k] -= 1

    def explored(self) -> list[tuple[float, float]]:
        """The goals to keep new goals away from: the reached ones and the areas given up."""
        done = [g for g, hit in zip(self.goals, self.reached, strict=True) if hit]
        given_up = [
            g
            for g, hit, near in zip(self.goals, self.reached, self._missed_near, strict=True)
            if not hit and near >= self.attempts
        ]
        return done + given_up
