"""The mapping leaf: walls the prior map lacks, fitted to the depth row and added to the robot's map."""

from __future__ import annotations

import math

from ...engine.registry import Leaf, LeafArgs, Status, arg, register
from .access import robot_map, robot_profile


class MapArgs(LeafArgs):
    intervals: int = arg(64, description="points along the depth row to fit lines to", ge=4, le=160)
    tolerance: float = arg(0.04, unit="m", description="how far a point may lie off the current line", gt=0)
    min_distance: float = arg(0.15, unit="m", description="new walls must be this far from known ones", gt=0)
    max_range: float = arg(2.5, unit="m", description="depth readings farther than this are not mapped", gt=0)
    max_spread: float = arg(
        0.03, unit="m", description="map only while the filter's position spread is below this", gt=0
    )


@register
class MapUnknownObstacles(Leaf):
    """When localization flags readings no map wall explains, fit line segments to the depth row and
    add those far from known walls to the robot's map. Succeeds when it added any, fails otherwise."""

    kind = "MapUnknownObstacles"
    Args = MapArgs
    reads = {"unmapped_obstacle": "bool", "pose": "pose", "pose_cov": "list"}
    writes = {"mapped_walls": "int"}
    capabilities = frozenset({"camera", "depth"})
    category = "perception"

    def step(self) -> Status:
        if not self.read("unmapped_obstacle") or not self._settled():
            return Status.FAILURE
        import numpy as np

        from ..skills.depth_fiducials import extract_fiducials

        frame = self.ctx.world.depth_frame or self.ctx.read("camera")
        pose = self.read("pose")
        if frame is None or frame.depth is None or pose is None:
            return Status.FAILURE
        rmap = robot_map(self.ctx)
        rmap.min_distance_m = self.args.min_distance
        fids = extract_fiducials(frame.depth, frame.spec, rows=1, intervals=self.args.intervals)
        if len(fids) < 3:
            return Status.FAILURE
        x, y, th = pose
        spec = frame.spec
        cx, cy = x + math.cos(th) * spec.x - math.sin(th) * spec.y, y + math.sin(th) * spec.x + math.cos(th) * spec.y
        pts = np.array(
            [
                [cx + f.range * math.cos(th + f.bearing), cy + f.range * math.sin(th + f.bearing)]
                for f in fids
                if f.range <= self.args.max_range
            ]
        )
        if len(pts) < 3:
            return Status.FAILURE
        added = rmap.add_points(pts, self.args.tolerance, keep_clear=(x, y, robot_profile(self.ctx).footprint_side / 2))
        self.write("mapped_walls", len(rmap.segments))
        return Status.SUCCESS if added else Status.FAILURE

    def _settled(self) -> bool:
        """A wall mapped from a wrong pose is there for good and then "explains" that pose: map only
        from a tight cloud (after a bump the filter is re-spread; over one round with the old
        re-spread, a spread of 2-4 cm had a tenth of its errors above 0.2 m)."""
        cov = self.read("pose_cov")
        return cov is None or math.sqrt(cov[0][0] + cov[1][1]) <= self.args.max_spread
