"""Where the robot has seen blocks: a short memory in the world frame.

A loose block is an obstacle the prior map does not have. The camera sees blocks long before the
bumper touches them, so the planner can route round the ones the robot is not collecting (with a
full hopper on the way to the site, or ones that defeated a pick-up) instead of bumping into them
in a narrow passage. Blocks come and go (collected, pushed), so an entry the camera should see
again but does not is forgotten after a few misses.

What a front bumper met is remembered too, as a contact: a block too near the camera to see, or
the end of a wall the map lacks. A contact is forgotten only after CONTACT_MEMORY_S (the camera
cannot tell that it is gone) and is soft: the planner routes round it when it can and through it
when it cannot. A new contact near an old one replaces it, as a pushed block moves along."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

SAME_BLOCK_M = 0.1  # detections this close are one block
MISSES_TO_FORGET = 3
BLOCK_HALF_M = 0.03  # a 5 cm block, as an obstacle, and a little
CONTACT = "contact"  # the colour of what a bumper met
CONTACT_MEMORY_S = 60.0
CONTACT_HALF_M = 0.06  # where along the pressed half of the bumper it was is unknown
SAME_CONTACT_M = 0.25  # a new contact this near an old one is the same thing, since moved


@dataclass
class SeenBlock:
    x: float
    y: float
    colour: str
    last_seen: float
    misses: int = 0


@dataclass
class BlockMemory:
    blocks: list[SeenBlock] = field(default_factory=list)

    def observe(
        self,
        camera_pose: tuple[float, float, float],
        seen: list[tuple[float, float, str]],
        now: float,
        half_fov: float,
        near: float = 0.35,
        far: float = 1.3,
    ) -> None:
        """Merge the blocks seen now (world x, y, colour) from a camera at `camera_pose`; count a miss
        for every remembered block that lies well inside the view between `near` and `far` but was
        not seen, and forget it after MISSES_TO_FORGET of them."""
        contacts = [(x, y) for x, y, colour in seen if colour == CONTACT]
        if contacts:  # a bump, not a camera frame: the old contact it replaces goes
            self.blocks = [
                b
                for b in self.blocks
                if b.colour != CONTACT or all(math.hypot(b.x - x, b.y - y) >= SAME_CONTACT_M for x, y in contacts)
            ]
        matched = set()
        for x, y, colour in seen:
            best = min(
                range(len(self.blocks)),
                key=lambda k: math.hypot(self.blocks[k].x - x, self.blocks[k].y - y),
                default=None,
            )
            if best is not None and math.hypot(self.blocks[best].x - x, self.blocks[best].y - y) < SAME_BLOCK_M:
                b = self.blocks[best]
                b.x, b.y = 0.7 * b.x + 0.3 * x, 0.7 * b.y + 0.3 * y
                b.colour, b.last_seen, b.misses = colour, now, 0
                matched.add(best)
            else:
                self.blocks.append(SeenBlock(x, y, colour, now))
                matched.add(len(self.blocks) - 1)
        cx, cy, ct = camera_pose
        keep = []
        for k, b in enumerate(self.blocks):
            if b.colour == CONTACT:
                if now - b.last_seen <= CONTACT_MEMORY_S:
                    keep.append(b)
                continue
            if k not in matched:
                dist = math.hypot(b.x - cx, b.y - cy)
                bearing = math.remainder(math.atan2(b.y - cy, b.x - cx) - ct, 2 * math.pi)
                if near <= dist <= far and abs(bearing) < half_fov * 0.8:
                    b.misses += 1
            if b.misses < MISSES_TO_FORGET:
                keep.append(b)
        self.blocks = keep

    def forget_near(self, x: float, y: float, radius: float = 0.15) -> None:
        """A block was just picked up (or released) around here."""
        self.blocks = [b for b in self.blocks if math.hypot(b.x - x, b.y - y) > radius]

    def obstacles(self, *keep_out: tuple[float, float, float]) -> list[list[tuple[float, float]]]:
        """The remembered blocks as small square obstacles, for planning (but not those within
        `clear` of any (x, y, clear) in `keep_out`)."""
        squares = []
        for b in self.blocks:
            if all(math.hypot(b.x - x, b.y - y) > clear for x, y, clear in keep_out):
                r = CONTACT_HALF_M if b.colour == CONTACT else BLOCK_HALF_M
                squares.append([(b.x - r, b.y - r), (b.x + r, b.y - r), (b.x + r, b.y + r), (b.x - r, b.y + r)])
        return squares
