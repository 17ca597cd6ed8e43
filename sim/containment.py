"""The simulated world keeps its bodies in it: the robot starts where its base is clear of walls
(a map may put the start in one, or on the world's corner) and of blocks, and no body pushed
through the world's edge stays outside it."""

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


def clear_blocks_from_robot(world: Any, reach_m: float = 0.8, step_m: float = 0.01) -> None:
    """Move every block that overlaps the robot's body at the start (a map may put one where the
    robot stands) to the nearest spot where it overlaps nothing, and log it: two solids cannot share
    a place, and a block left inside the base is dragged along by the physics."""
    robot = set(world.robot_shapes)
    for block in world.blocks.values():
        if not any(hit.shape in robot for hit in world.space.shape_query(block.shape)):
            continue
        x0, y0 = block.body.position
        spot = _nearest_free_spot(world, block, x0, y0, reach_m, step_m)
        if spot is None:
            continue
        world.events.append(
            (0.0, f"a block under the robot's start moved from ({x0:.2f}, {y0:.2f}) to ({spot[0]:.2f}, {spot[1]:.2f})")
        )


def _nearest_free_spot(world: Any, block: Any, x0: float, y0: float, reach_m: float, step_m: float):
    """Place `block` at the nearest point (rings of `step_m`, 36 bearings from behind the robot) where
    it touches no other shape and no wall cell; that point, or None (the block put back) when none is."""
    heading = float(world.body.angle)
    for ring in range(1, int(reach_m / step_m) + 1):
        r = ring * step_m
        for k in range(36):
            a = heading + math.pi + 2 * math.pi * k / 36  # a tie goes behind the robot first
            x, y = x0 + r * math.cos(a), y0 + r * math.sin(a)
            block.body.position = (x, y)
            world.space.reindex_shapes_for_body(block.body)
            if float(world.grid.clearance(x, y)) > 0.05 and not world.space.shape_query(block.shape):
                return x, y
    block.body.position = (x0, y0)
    world.space.reindex_shapes_for_body(block.body)
    return None
