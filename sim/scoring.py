"""Scoring a round: the towers standing and where, the blocks placed, the time used."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .world import SimWorld

ADJACENT_M = 0.08  # stacks closer than this stand together as one tower
SUCCESS_BLOCKS = 6


@dataclass(frozen=True)
class Tower:
    x: float
    y: float
    blocks: int
    columns: int
    distance_to_site_m: float
    built_s: float = 0.0  # when its last column was released


@dataclass(frozen=True)
class Score:
    towers: list[Tower]
    blocks_placed: int
    blocks_held: int
    time_s: float
    success: bool = False  # the challenge met: a standing tower of six within 0.3 m of the site
    success_s: float | None = None  # when the winning tower (or the drive-over design's wall) was released

    def best_tower(self) -> Tower | None:
        return max(self.towers, key=lambda t: (t.blocks, -t.distance_to_site_m), default=None)

    def to_dict(self) -> dict:
        return {**asdict(self), "towers": [asdict(t) for t in self.towers]}


def score(world: SimWorld, site_radius_m: float = 0.3) -> Score:
    """Towers are groups of standing stacks; a block counts as placed when it stands in a tower, or
    (for the drive-over design) lies within `site_radius_m` of a site."""
    standing = [s for s in world.stacks if s.standing]
    groups: list[list] = []
    for stack in standing:
        x, y = stack.body.position
        for group in groups:
            if any(math.hypot(x - o.body.position[0], y - o.body.position[1]) < ADJACENT_M for o in group):
                group.append(stack)
                break
        else:
            groups.append([stack])
    sites = [(s.x, s.y) for s in world.arena.sites]
    towers = []
    for group in groups:
        n = sum(len(s.colours) for s in group)
        gx = sum(s.body.position[0] * len(s.colours) for s in group) / n
        gy = sum(s.body.position[1] * len(s.colours) for s in group) / n
        dist = min((math.hypot(gx - sx, gy - sy) for sx, sy in sites), default=math.inf)
        built = max(s.created_s for s in group)
        towers.append(Tower(round(gx, 4), round(gy, 4), n, len(group), round(dist, 4), round(built, 3)))
    placed = sum(t.blocks for t in towers)
    if world.profile.channel is not None and sites:
        placed += sum(
            1
            for b in world.blocks.values()
            if min(math.hypot(b.body.position[0] - sx, b.body.position[1] - sy) for sx, sy in sites) < site_radius_m
        )
    held = (1 if world.held else 0) + (sum(len(c) for c in world.hopper.columns) if world.hopper else 0)
    held += len(world.channel)
    winners = [t for t in towers if t.blocks >= SUCCESS_BLOCKS and t.distance_to_site_m <= site_radius_m]
    success, success_s = bool(winners), min((t.built_s for t in winners), default=None)
    if world.profile.channel is not None:  # the drive-over design: six blocks laid at the site as a wall
        releases = [t for t, what in world.events if what.startswith("channel released")]
        success = placed >= SUCCESS_BLOCKS
        success_s = releases[-1] if success and releases else None
    return Score(towers, placed, held, round(world.time, 3), success, success_s)
