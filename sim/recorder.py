"""Record the simulator's truth into a run's trace, in Foxglove's well-known schemas.

`/sim/scene` (`foxglove.SceneUpdate`) carries the arena once, as entities `walls/prior`,
`walls/hidden`, `sites` and `fiducials`, then the entity `blocks` (loose blocks, standing and fallen
stacks) again whenever one moved; `/sim/pose` (`foxglove.PoseInFrame`) the robot's true pose every
tick, and `/sim/localization_error` how far the estimate is from it. The viewer draws these beside
what the robot believed; Foxglove's 3D panel shows them as is.
Skills never read them: they are the simulator's, for people and for scoring.
"""

from __future__ import annotations

import math
from typing import Any

from foxglove.channels import PoseInFrameChannel, SceneUpdateChannel
from foxglove.messages import (
    Color,
    CubePrimitive,
    Duration,
    KeyValuePair,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Vector3,
)

from ..common.messages import foxglove_pose, pose_in_frame, stamp
from ..common.trace_messages import LocalizationError
from ..maps.model import BLOCK_SIZE_M
from .camera import COLOURS_RGB
from .world import SimWorld

_WALL_COLOURS = {"walls/prior": (0.15, 0.15, 0.18, 1.0), "walls/hidden": (0.85, 0.35, 0.1, 1.0)}
_MOVED_M = 0.005
TOPIC_LOCALIZATION_ERROR = "/sim/localization_error"


def _colour(rgba: tuple[float, float, float, float]) -> Color:
    return Color(**dict(zip("rgba", rgba, strict=True)))


def _entity(t: float, entity_id: str, metadata: list[KeyValuePair] | None = None, **primitives: Any) -> SceneEntity:
    return SceneEntity(
        timestamp=stamp(t),
        frame_id="map",
        id=entity_id,
        lifetime=Duration(sec=0, nsec=0),
        frame_locked=False,
        metadata=metadata or [],
        **primitives,
    )


def _wall_lines(rings: list[list[tuple[float, float]]], rgba: tuple[float, float, float, float]) -> LinePrimitive:
    points = []
    for ring in rings:
        for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
            points += [Point3(x=a[0], y=a[1], z=0.0), Point3(x=b[0], y=b[1], z=0.0)]
    return LinePrimitive(
        type=LinePrimitiveLineType.LineList,
        pose=foxglove_pose(0.0, 0.0),
        thickness=0.02,
        scale_invariant=False,
        points=points,
        color=_colour(rgba),
    )


def _cube(x: float, y: float, theta: float, height: float, colour: str, alpha: float = 1.0) -> CubePrimitive:
    r, g, b = (c / 255 for c in COLOURS_RGB.get(colour, (128, 128, 128)))
    return CubePrimitive(
        pose=foxglove_pose(x, y, height / 2, theta),
        size=Vector3(x=BLOCK_SIZE_M, y=BLOCK_SIZE_M, z=height),
        color=_colour((r, g, b, alpha)),
    )


class WorldRecorder:
    """Writes the arena once and then, each `tick(t)`, the true pose and any block that moved."""

    def __init__(self, world: SimWorld, trace: Any):
        self.world = world
        self.scene = trace.foxglove_channel("/sim/scene", SceneUpdateChannel)
        self.pose = trace.foxglove_channel("/sim/pose", PoseInFrameChannel)
        self.error = trace.channel(TOPIC_LOCALIZATION_ERROR, LocalizationError)
        self._last_blocks: list[tuple] | None = None
        self._arena(0.0)

    def _arena(self, t: float) -> None:
        arena = self.world.arena
        b = arena.bounds
        border = [[(b.xmin, b.ymin), (b.xmax, b.ymin), (b.xmax, b.ymax), (b.xmin, b.ymax)]]
        prior = border + arena.walls(include_hidden=False)
        hidden = [list(map(tuple, poly)) for poly in arena.hidden_walls] if arena.hidden_walls else []
        sites = [
            CubePrimitive(
                pose=foxglove_pose(s.x, s.y),
                size=Vector3(x=0.6, y=0.6, z=0.001),
                color=_colour((0.2, 0.7, 0.3, 0.35)),
            )
            for s in arena.sites
        ]
        fiducials = [
            SpherePrimitive(
                pose=foxglove_pose(f.x, f.y, 0.3),
                size=Vector3(x=2 * f.top_radius, y=2 * f.top_radius, z=2 * f.top_radius),
                color=_colour((*(c / 255 for c in COLOURS_RGB.get(f.top_colour, (128, 128, 128))), 1.0)),
            )
            for f in arena.fiducials
        ]
        entities = [
            _entity(t, "walls/prior", lines=[_wall_lines(prior, _WALL_COLOURS["walls/prior"])]),
            _entity(t, "walls/hidden", lines=[_wall_lines(hidden, _WALL_COLOURS["walls/hidden"])] if hidden else []),
            _entity(t, "sites", cubes=sites),
            _entity(t, "fiducials", spheres=fiducials),
        ]
        self.scene.write(t, SceneUpdate(deletions=[], entities=entities))

    def _blocks_now(self) -> list[tuple]:
        out = []
        for block in self.world.blocks.values():
            x, y = block.body.position
            out.append(("block", block.colour, float(x), float(y), float(block.body.angle), block.size))
        for stack in self.world.stacks:
            x, y = stack.body.position
            kind = "stack" if stack.standing else "fallen"
            out.append((kind, ",".join(stack.colours), float(x), float(y), float(stack.body.angle), len(stack.colours)))
        return out

    def _moved(self, now: list[tuple]) -> bool:
        last = self._last_blocks
        if last is None or len(last) != len(now):
            return True
        for a, b in zip(last, now, strict=True):
            if a[0] != b[0] or a[1] != b[1] or math.hypot(a[2] - b[2], a[3] - b[3]) > _MOVED_M:
                return True
        return False

    def estimate(self, t: float, pose: tuple[float, float, float]) -> None:
        """Record how far the robot's estimated pose is from the truth (for a live plot)."""
        x, y, theta = self.world.pose
        heading = math.remainder(float(pose[2]) - theta, math.tau)
        self.error.write(t, LocalizationError(error_m=math.hypot(pose[0] - x, pose[1] - y), heading_error_rad=heading))

    def tick(self, t: float) -> None:
        x, y, theta = self.world.pose
        self.pose.write(t, pose_in_frame(t, x, y, theta))
        now = self._blocks_now()
        if not self._moved(now):
            return
        self._last_blocks = now
        cubes = []
        for kind, colours, bx, by, angle, size in now:
            if kind == "block":
                cubes.append(_cube(bx, by, angle, BLOCK_SIZE_M * size, colours))
            else:  # a stack: its colours bottom up; fallen ones drawn flat and faded
                names = colours.split(",")
                height = BLOCK_SIZE_M * (len(names) if kind == "stack" else 1)
                cubes.append(_cube(bx, by, angle, height, names[0], 1.0 if kind == "stack" else 0.4))
        metadata = [KeyValuePair(key=f"{i}", value=f"{k}:{c}") for i, (k, c, *_rest) in enumerate(now)]
        entity = _entity(t, "blocks", metadata=metadata, cubes=cubes)
        self.scene.write(t, SceneUpdate(deletions=[], entities=[entity]))
