"""The simulated world keeps its bodies in it: the robot starts where its base is clear of walls
(a map may put the start in one, or on the world's corner), and no body pushed through the
world's edge stays outside it."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

KEEP_BLOCKS_EVERY = 25  # physics steps between checks that every block is still inside the world


def free_start(grid: Any, x: float, y: float, footprint_side: float) -> tuple[float, float]:
    """(x, y), or the nearest point where the whole base, at any heading, is clear of walls."""
    need = footprint_side / math.sqrt(2) + 0.01
    if float(grid.clearance(x, y)) >= need:
        return x, y
    free = np.argwhere(grid.distance >= need)
    if free.size == 0:
        return x, y
    centres = np.array([grid.cell_centre(i, j) for i, j in free[:: max(1, len(free) // 20000)]])
    k = int(np.argmin(np.hypot(centres[:, 0] - x, centres[:, 1] - y)))
    return float(centres[k, 0]), float(centres[k, 1])


def keep_inside(world: Any) -> None:
    """Put the robot (every step) and the blocks (every few) back inside the world rectangle."""
    b = world.arena.bounds
    x, y = world.body.position
    m = world.profile.footprint_side / 2
    cx, cy = min(max(x, b.xmin + m), b.xmax - m), min(max(y, b.ymin + m), b.ymax - m)
    if (cx, cy) != (x, y):
        world.set_pose(cx, cy, world.body.angle)
    if world.steps % KEEP_BLOCKS_EVERY:
        return
    for block in world.blocks.values():
        bx, by = block.body.position
        inside = (min(max(bx, b.xmin + 0.03), b.xmax - 0.03), min(max(by, b.ymin + 0.03), b.ymax - 0.03))
        if inside != (bx, by):
            block.body.position = inside
            block.body.velocity = (0, 0)
