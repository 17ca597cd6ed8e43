"""Wall following (the second implementation): the design document's states, on the left sonars
and the front sonars.

- Find Wall: drive forward until a wall shows ahead or on the left.
- Align With Wall: PID holding `target` metres between the robot's left side and the wall, and the
  robot parallel to it (the two left sonars read alike).
- Wall Ahead: rotate clockwise on the spot until the way ahead is clear.
- Turn At Wall End: the wall on the left has ended: turn counter-clockwise while creeping forward
  until it is found again.

The document's map-informed variant (a potential combining the sonars with the map distances at
the localized pose) is the same follower given the map's distance as well (`Readings.map_left`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import BaseModel, ConfigDict, Field

from .control import Pid


class WallParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    target: float = Field(0.2, gt=0, description="m between the left side and the wall")
    speed: float = Field(0.2, gt=0, le=0.5, description="m/s along the wall")
    ahead_stop: float = Field(0.35, gt=0, description="m: a wall this near ahead means Wall Ahead")
    lost_left: float = Field(0.6, gt=0, description="m: a left reading beyond this means the wall has ended")
    turn_rate: float = Field(1.0, gt=0, description="rad/s when turning on the spot")
    corner_radius: float = Field(0.35, gt=0, description="m: the arc round a wall's end")
    map_weight: float = Field(0.5, ge=0, le=1, description="map-informed: the map's share of the distance error")


@dataclass
class Readings:
    left_front: float
    left_rear: float
    ahead: float  # nearest of the front sonars (and the depth camera's wall ahead, when given)
    map_left: float | None = None  # map-informed: the map's distance from the left side, at the localized pose


class WallFollower:
    def __init__(self, params: WallParams, distance_pid: Pid, angle_pid: Pid, sonar_spacing: float):
        self.p = params
        self.distance = distance_pid
        self.angle = angle_pid
        self.spacing = sonar_spacing  # metres between the two left sonars, front to back
        self.state = "find wall"
        self._last = Readings(math.inf, math.inf, math.inf)

    def _fill(self, r: Readings) -> Readings:
        """A lost reading (NaN) keeps the last valid one; an out-of-range one reads as far away."""

        def pick(new: float, old: float) -> float:
            return old if math.isnan(new) else new

        r = Readings(
            pick(r.left_front, self._last.left_front),
            pick(r.left_rear, self._last.left_rear),
            pick(r.ahead, self._last.ahead),
        )
        self._last = r
        return r

    def command(self, readings: Readings, dt: float) -> tuple[float, float]:
        """(forward m/s, turn rad/s) for this tick; `state` says which of the document's states ran."""
        r = self._fill(readings)
        p = self.p
        if r.ahead < p.ahead_stop:
            self.state = "wall ahead"
        elif self.state == "wall ahead":
            self.state = "align with wall" if r.left_front < p.lost_left else "turn at wall end"
        elif self.state == "find wall":
            if r.left_front < p.lost_left or r.left_rear < p.lost_left:
                self.state = "align with wall"
        elif self.state == "align with wall" and r.left_front > p.lost_left and r.left_rear > p.lost_left:
            self.state = "turn at wall end"
        elif self.state == "turn at wall end" and r.left_front < p.lost_left:
            self.state = "align with wall"
        if self.state == "find wall":
            return p.speed, 0.0
        if self.state == "wall ahead":
            self.distance.reset()
            self.angle.reset()
            return 0.0, -p.turn_rate  # clockwise on the spot
        if self.state == "turn at wall end":
            return p.speed * 0.5, p.speed * 0.5 / p.corner_radius  # counter-clockwise, creeping on
        front = min(r.left_front, p.lost_left)
        rear = min(r.left_rear, p.lost_left)
        side = (front + rear) / 2
        tilt = math.atan2(front - rear, self.spacing)  # positive: turned away from the wall
        error = side - p.target
        if r.map_left is not None:
            # the document's map-informed variant: a potential summing the signed differences between
            # actual and desired distances, from the sonars and from the localized pose on the map
            error = (1 - p.map_weight) * error + p.map_weight * (min(r.map_left, p.lost_left) - p.target)
        turn = self.distance(error, dt) + self.angle(tilt, dt)
        return p.speed * max(0.3, 1.0 - abs(tilt)), max(-1.5, min(1.5, turn))
