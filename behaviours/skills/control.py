"""Control skills: PID, path following, collision detection from bumpers or a stall, and the
collision state's back-up-and-turn. Plain Python; the leaves in `navigation.py` wrap them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from pydantic import BaseModel, ConfigDict, Field

from ...hal.kinematics import wheel_speeds  # noqa: F401  (the skills' name for it)

Pose = tuple[float, float, float]


def wrap(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))


@dataclass
class Pid:
    kp: float
    ki: float = 0.0
    kd: float = 0.0
    limit: float = math.inf
    _integral: float = 0.0
    _last: float | None = None

    def __call__(self, error: float, dt: float) -> float:
        if dt <= 0:
            dt = 1e-3
        self._integral += error * dt
        derivative = 0.0 if self._last is None else (error - self._last) / dt
        self._last = error
        out = self.kp * error + self.ki * self._integral + self.kd * derivative
        return max(-self.limit, min(self.limit, out))

    def reset(self) -> None:
        self._integral, self._last = 0.0, None


class FollowerParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    max_speed: float = Field(0.3, gt=0, le=0.5, description="top forward speed", json_schema_extra={"unit": "m/s"})
    max_turn: float = Field(1.5, gt=0, description="rad/s")
    waypoint_tolerance: float = Field(
        0.06, gt=0, description="a waypoint is reached this close", json_schema_extra={"unit": "m"}
    )
    turn_in_place: float = Field(0.5, gt=0, description="rad: turn on the spot when the heading is off by more")
    stray_distance: float = Field(
        0.2, gt=0, description="more than this off the path: strayed (the document's)", json_schema_extra={"unit": "m"}
    )
    obstacle_stop: float = Field(0.22, gt=0, description="m: a front sonar nearer than this stops forward motion")
    front_offset: float = Field(0.19, ge=0, description="m from the robot's centre to its front sonars")
    stuck_after_s: float = Field(6.0, gt=0, description="s without progress (nearer the waypoint or turned to it)")
    braking: float = Field(
        0.4,
        gt=0,
        description="deceleration for the next stop, beside the distance PID",
        json_schema_extra={"unit": "m/s^2"},
    )


@dataclass
class PathFollower:
    """PID on the heading to the next waypoint; for speed, the faster of steady braking and the
    distance PID on the distance to the next stop (a sharp corner or the end). The document's
    strayed test (more than 0.2 m from the path) says when to replan."""

    path: list[Pose]
    params: FollowerParams
    heading: Pid
    distance: Pid
    index: int = 1
    deviations: list[float] = field(default_factory=list)
    _best: tuple[int, float, float] = (0, math.inf, math.inf)  # waypoint, nearest distance, smallest heading error
    _no_progress_s: float = 0.0
    _run_on: list[float] = field(init=False, repr=False)  # per waypoint: path length on to the next stop

    def __post_init__(self) -> None:
        self._run_on = self._lengths_to_stops()

    def _lengths_to_stops(self) -> list[float]:
        """For each waypoint, the path length from it to the next waypoint where the robot must stop:
        a corner sharper than turn_in_place (it turns there on the spot), or the path's end."""
        n = len(self.path)
        run_on = [0.0] * n
        for i in range(n - 2, 0, -1):
            (ax, ay, _), (bx, by, _), (cx, cy, _) = self.path[i - 1], self.path[i], self.path[i + 1]
            corner = abs(wrap(math.atan2(cy - by, cx - bx) - math.atan2(by - ay, bx - ax)))
            if corner <= self.params.turn_in_place:
                run_on[i] = math.hypot(cx - bx, cy - by) + run_on[i + 1]
        return run_on

    def off_path(self, pose: Pose) -> float:
        """Distance from the pose to the path segment being driven."""
        a, b = self.path[self.index - 1], self.path[min(self.index, len(self.path) - 1)]
        ax, ay, bx, by = a[0], a[1], b[0], b[1]
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy
        t = 0.0 if length2 < 1e-12 else max(0.0, min(1.0, ((pose[0] - ax) * dx + (pose[1] - ay) * dy) / length2))
        return math.hypot(pose[0] - (ax + t * dx), pose[1] - (ay + t * dy))

    def _progressed(self, dist: float, error: float) -> bool:
        index, best_dist, best_error = self._best
        if index != self.index or dist < best_dist - 0.02 or error < best_error - 0.05:
            self._best = (self.index, min(dist, best_dist) if index == self.index else dist, error)
            return True
        return False

    def command(self, pose: Pose, dt: float, front_clearance: float = math.inf) -> tuple[float, float, str]:
        """(forward m/s, turn rad/s, state): state is running, done, strayed, blocked or stuck (no
        progress for stuck_after_s)."""
        p = self.params
        while self.index < len(self.path):
            wx, wy, _ = self.path[self.index]
            if math.hypot(wx - pose[0], wy - pose[1]) > p.waypoint_tolerance:
                break
            self.index += 1
            self.heading.reset()
        if self.index >= len(self.path):
            return 0.0, 0.0, "done"
        off = self.off_path(pose)
        self.deviations.append(off)
        if off > p.stray_distance:
            return 0.0, 0.0, "strayed"
        wx, wy, _ = self.path[self.index]
        dist = math.hypot(wx - pose[0], wy - pose[1])
        error = wrap(math.atan2(wy - pose[1], wx - pose[0]) - pose[2])
        if self._progressed(dist, abs(error)):
            self._no_progress_s = 0.0
        else:
            self._no_progress_s += dt
            if self._no_progress_s > p.stuck_after_s:  # pinned, or circling: let the tree decide
                return 0.0, 0.0, "stuck"
        turn = max(-p.max_turn, min(p.max_turn, self.heading(error, dt)))
        if abs(error) > p.turn_in_place:
            return 0.0, turn, "running"
        # slow down for the next stop (a sharp corner or the end), not for each waypoint on the way:
        # at a steady deceleration, and by the distance PID only for the last of it
        to_stop = dist + self._run_on[self.index]
        braking = math.sqrt(2.0 * p.braking * max(0.0, to_stop - p.waypoint_tolerance))
        forward = min(p.max_speed, max(self.distance(to_stop, dt), braking)) * math.cos(error)
        # something close ahead, and nearer than the waypoint: the way is blocked (a wall beyond the
        # waypoint is not in the way)
        if front_clearance < p.obstacle_stop and front_clearance + p.front_offset < dist and forward > 0:
            return 0.0, 0.0, "blocked"
        return forward, turn, "running"


@dataclass
class StallDetector:
    """The document's test for a robot pinned against something: the wheels are driven but the
    encoders show no motion for a while."""

    min_command: float = 0.05  # m/s commanded
    max_motion: float = 0.01  # m/s measured
    min_turn_command: float = 0.3  # rad/s commanded, turning on the spot
    max_turn_motion: float = 0.05  # rad/s measured
    after_s: float = 0.6
    _since: float | None = None

    def update(
        self, t: float, commanded: float, measured: float, commanded_turn: float = 0.0, measured_turn: float = 0.0
    ) -> bool:
        """True once the base has been driven (forward, or turning: a square base's corner can catch
        a wall mid-turn) without moving for `after_s`."""
        pinned = abs(commanded) > self.min_command and abs(measured) < self.max_motion
        pinned_turning = abs(commanded_turn) > self.min_turn_command and abs(measured_turn) < self.max_turn_motion
        if pinned or pinned_turning:
            self._since = t if self._since is None else self._since
            return t - self._since >= self.after_s
        self._since = None
        return False
