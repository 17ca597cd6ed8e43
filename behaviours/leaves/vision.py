"""The block detection leaf: blocks in the camera image, the nearest one's colour, bearing and distance."""

from __future__ import annotations

import math

from ...engine.registry import Leaf, LeafArgs, Status, arg, register
from .access import block_memory, robot_profile


class DetectArgs(LeafArgs):
    min_area: int | None = arg(None, description="override the calibration's minimum blob area (pixels)", ge=1)


@register
class DetectBlocks(Leaf):
    """Look for blocks in the camera image; succeed when one is in view, fail otherwise.

    Writes the closest (largest) block's colour, bearing (rad, left positive) and distance (m)."""

    kind = "DetectBlocks"
    Args = DetectArgs
    writes = {
        "block_visible": "bool",
        "block_colour": "str",
        "block_bearing": "float",
        "block_distance": "float",
        "blocks_in_view": "int",
    }
    optional_reads = {"pose": "pose"}
    capabilities = frozenset({"camera"})
    category = "perception"

    def step(self) -> Status:
        frame = self.ctx.read("camera")
        if frame is None:  # a dropped frame: keep what was known
            return Status.SUCCESS if self.read_visible() else Status.FAILURE
        vision = robot_profile(self.ctx).vision
        if self.args.min_area is not None:
            vision = vision.model_copy(update={"min_area": self.args.min_area})
        from ..skills.block_detection import detect_blocks  # OpenCV on first use, not on import

        found = detect_blocks(frame.rgb, frame.depth, frame.spec, vision)
        self._remember(found, frame.spec)
        self.write("blocks_in_view", len(found))
        self.write("block_visible", bool(found))
        if not found:
            return Status.FAILURE
        best = found[0]
        self.write("block_colour", best.colour)
        self.write("block_bearing", best.bearing)
        self.write("block_distance", best.ground_range)
        return Status.SUCCESS

    def read_visible(self) -> bool:
        return bool(self.read("block_visible"))

    def _remember(self, found, spec) -> None:
        """Put what is seen into the block memory, in the world frame (when the pose is known)."""
        pose = self.read("pose")
        if pose is None:
            return
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        seen = []
        for b in found:
            bx, by = b.position_in_robot(spec)
            seen.append((x + c * bx - s * by, y + s * bx + c * by, b.colour))
        camera = (x + c * spec.x - s * spec.y, y + s * spec.x + c * spec.y, th)
        now = self.ctx.clock.now()
        block_memory(self.ctx).observe(camera, seen, now, spec.hfov / 2)
        if seen:
            self.ctx.world.block_seen = (seen[0][0], seen[0][1], now)
