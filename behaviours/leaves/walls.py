"""The fallback's wall following leaves: reflexive, and map-informed while localized."""

from __future__ import annotations

import math

from ...engine.registry import Leaf, LeafArgs, Status, arg, register
from ..skills.control import Pid
from .access import robot_map, robot_profile
from .driving import drive, stop
from .places import TOWER_HALF_BARE_M, TOWER_HALF_M, cspace, footprint_cspace, range_to_towers


class WallArgs(LeafArgs):
    target: float = arg(0.2, unit="m", description="distance from the left side to the wall", gt=0)
    speed: float = arg(0.2, unit="m/s", description="speed along the wall", gt=0, le=0.5)


@register
class FollowWall(Leaf):
    """Follow the wall on the left at `target` metres (the document's second implementation: Find
    Wall, Align With Wall, Wall Ahead, Turn At Wall End). Runs until halted; writes wall_state."""

    kind = "FollowWall"
    Args = WallArgs
    writes = {"wall_state": "str"}
    capabilities = frozenset({"drive", "sonars"})
    category = "control"

    def start(self) -> None:
        from ..skills.wallfollow import WallFollower, WallParams

        profile = robot_profile(self.ctx)
        gains = profile.pid.get("wall")
        kp, kd = (gains.kp, gains.kd) if gains else (2.5, 0.4)
        left = sorted((m for m in profile.sonars if m.name.startswith("left")), key=lambda m: -m.x)
        self.names = (left[0].name, left[-1].name)
        self.mounts = {m.name: m for m in left}
        spacing = abs(left[0].x - left[-1].x) or 0.2
        self.follower = WallFollower(
            WallParams(target=self.args.target, speed=self.args.speed), Pid(kp, 0.0, kd), Pid(1.5, 0.0, 0.1), spacing
        )
        self.last_t = self.ctx.clock.now()

    def step(self) -> Status:
        from ..skills.wallfollow import Readings

        now = self.ctx.clock.now()
        son = self.ctx.read("sonars")
        ahead = min(
            (r for n, r in zip(son.names, son.ranges, strict=True) if n.startswith("front") and r == r),
            default=math.nan,
        )
        known = self.map_ahead()
        if known is not None and known < ahead:  # nearer than the sonar (a lost reading stays lost)
            ahead = known
        left_front, left_rear = (self.with_towers(son, name) for name in self.names)
        readings = Readings(left_front, left_rear, ahead, self.map_left())
        forward, turn = self.follower.command(readings, now - self.last_t)
        self.last_t = now
        if abs(forward) < 0.02 and turn and self.turn_hits_a_tower(math.copysign(1.0, turn)):
            forward, turn = self.make_room(ahead, turn)
        drive(self.ctx, forward, turn)
        self.write("wall_state", self.follower.state)
        return Status.RUNNING

    def halt(self, new_status: Status) -> None:
        stop(self.ctx)

    def map_left(self) -> float | None:
        return None

    def map_ahead(self) -> float | None:
        return None

    def with_towers(self, sonars, name: str) -> float:
        return sonars[name]

    def turn_hits_a_tower(self, sign: float) -> bool:
        return False

    def make_room(self, ahead: float, turn: float) -> tuple[float, float]:
        return 0.0, turn


@register
class FollowWallMapped(FollowWall):
    """The document's map-informed wall following: as FollowWall, with the distance error a blend of
    the left sonars' and the map's distance from the left side at the localized pose (smoother, and
    robust to a lost sonar reading), what the robot's map has ahead counted as a wall ahead, and a
    tower it built on its left as a wall there (no sonar sees a tower). Runs until halted."""

    kind = "FollowWallMapped"
    reads = {"pose": "pose"}
    writes = {"wall_state": "str"}

    def map_left(self) -> float | None:
        pose = self.read("pose")
        if pose is None:
            return None
        x, y, th = pose
        half = robot_profile(self.ctx).footprint_side / 2
        grid = robot_map(self.ctx).grid
        return float(grid.clearance(x - half * math.sin(th), y + half * math.cos(th)))

    def map_ahead(self) -> float | None:
        """The map's range ahead of the front face: the nearest of rays along it, corner to corner."""
        pose = self.read("pose")
        if pose is None:
            return None
        x, y, th = pose
        half = robot_profile(self.ctx).footprint_side / 2
        import numpy as np

        c, s = math.cos(th), math.sin(th)
        side = np.linspace(-half, half, 9)  # 5 cm apart: a tower is 10 cm wide
        return float(robot_map(self.ctx).grid.cast(x + half * c - side * s, y + half * s + side * c, th, 2.0).min())

    def with_towers(self, sonars, name: str) -> float:
        """The sonar's reading, or the range along its cone to a tower the robot built if that is
        nearer (no sonar sees a tower; the robot's map has it): a tower on the left is a wall."""
        reading = sonars[name]
        pose, towers = self.read("pose"), self.ctx.world.released_towers
        if pose is None or not towers:
            return reading
        mount = self.mounts[name]
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        ox, oy = x + c * mount.x - s * mount.y, y + s * mount.x + c * mount.y
        tower = range_to_towers(
            ox, oy, th + mount.theta, towers, TOWER_HALF_M, robot_profile(self.ctx).sonar.beam_width
        )
        return tower if tower < reading or (reading != reading and math.isfinite(tower)) else reading

    def turn_hits_a_tower(self, sign: float) -> bool:
        """Whether turning on the spot `sign`-wise (the next 0.6 rad) sweeps the footprint, hopper and
        all, into a tower the robot built (no sonar sees one)."""
        pose = self.read("pose")
        if pose is None:
            return False
        import numpy as np

        x, y, th = pose
        return self._touches_a_tower(x, y, th + sign * np.linspace(0.0, 0.6, 7), TOWER_HALF_M + 0.02)

    def make_room(self, ahead: float, turn: float) -> tuple[float, float]:
        """Instead of that turn: back away a little when nothing is behind (the walls, and the towers
        as they stand), else creep on while there is room ahead; with neither, turn after all."""
        x, y, th = self.read("pose")
        bx, by = x - 0.04 * math.cos(th), y - 0.04 * math.sin(th)
        walls = footprint_cspace(self.ctx, robot_map(self.ctx).walls_grid()).without_margin()
        if walls.rear_free(bx, by, th) and not self._touches_a_tower(bx, by, [th], TOWER_HALF_BARE_M + 0.02):
            return -0.08, 0.0
        return (0.05, 0.0) if ahead > 0.12 else (0.0, turn)

    def _touches_a_tower(self, x: float, y: float, headings, half: float) -> bool:
        """Whether the footprint's outline at (x, y), at any of `headings`, comes within `half` of a
        released tower's centre (a square's half-side)."""
        towers = self.ctx.world.released_towers
        if not towers:
            return False
        import numpy as np

        outline = cspace(self.ctx).without_margin().outline
        for a in headings:
            c, s = math.cos(a), math.sin(a)
            px, py = x + c * outline[:, 0] - s * outline[:, 1], y + s * outline[:, 0] + c * outline[:, 1]
            for tx, ty, _ in towers:
                if (np.maximum(np.abs(px - tx), np.abs(py - ty)) < half).any():
                    return True
        return False
