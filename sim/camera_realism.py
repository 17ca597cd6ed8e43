"""A simulated camera as hard as a real one (`--faults camera_realism=R`, R from 0, plain renders, to
1, as hard as the real frames): a foam-mat floor with tiles and seams, walls with a coloured band
and stains; coloured clutter fixed in the world (tape on the floor, wood and cardboard, skin and
clothing hues on the walls); light that falls off across the frame, white-balance casts, exposure
changes; motion blur when the robot turns, and grain. Each is scaled by R."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..common.lazy_jit import lazy_njit

TAPE_RGB = [(40, 80, 200), (215, 190, 40), (140, 70, 160), (200, 60, 50)]  # blue, yellow, purple, red tape
WOOD_RGB = [(170, 140, 110), (150, 125, 100), (185, 160, 125)]  # wood, cardboard: S 80-90, as measured
WALL_PATCH_RGB = [(220, 170, 145), (110, 35, 45), (35, 45, 95), (105, 75, 55), (60, 120, 70)]  # skin, maroon,
# a dark blue jacket, brown trousers, a green bag
STRIPE_RGB = (40, 90, 205)  # the band along the top of the walls
EXPOSURE_S = 0.03  # the shutter's time, for motion blur


@dataclass
class Clutter:
    """World-fixed decals: floor segments (x0, y0, x1, y1, half width, r, g, b), floor rectangles
    (x0, y0, x1, y1, r, g, b, 0), wall discs (x, y, radius, z0, z1, r, g, b)."""

    tapes: np.ndarray
    patches: np.ndarray
    wall: np.ndarray
    cast: np.ndarray  # the run's white-balance cast: a gain per channel

    @functools.cached_property
    def _circles(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
        """Every decal's bounding circle, grown by `VIEW_MARGIN_M` (centres x, y, radii: the tapes,
        the patches, then the wall discs) and how many tapes and patches there are."""
        t, p, w = (a.astype(np.float64) for a in (self.tapes, self.patches, self.wall))
        x = np.concatenate([(t[:, 0] + t[:, 2]) / 2, (p[:, 0] + p[:, 2]) / 2, w[:, 0]])
        y = np.concatenate([(t[:, 1] + t[:, 3]) / 2, (p[:, 1] + p[:, 3]) / 2, w[:, 1]])
        tape_r = np.hypot(t[:, 2] - t[:, 0], t[:, 3] - t[:, 1]) / 2 + t[:, 4] + 1e-3
        patch_r = np.hypot(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]) / 2
        r = np.concatenate([tape_r, patch_r, w[:, 2]]) + VIEW_MARGIN_M
        return x, y, r, len(t), len(p)

    def in_view(self, cx: float, cy: float, th: float, lo: float, hi: float) -> Clutter:
        """The decals a frame from (cx, cy) facing `th` can show, in their order: those whose bounding
        circle reaches the rays' bearings `lo`..`hi` off the heading (the others no pixel meets)."""
        x, y, r, tapes, patches = self._circles
        dx, dy = x - cx, y - cy
        d = np.hypot(dx, dy)
        off = np.remainder(np.arctan2(dy, dx) - (th - math.pi), 2 * math.pi) - math.pi
        widen = np.arcsin(np.minimum(1.0, r / np.maximum(d, 1e-9))) + 1e-3
        keep = (d <= r) | ((off >= lo - widen) & (off <= hi + widen))
        return Clutter(
            self.tapes[keep[:tapes]],
            self.patches[keep[tapes : tapes + patches]],
            self.wall[keep[tapes + patches :]],
            self.cast,
        )


VIEW_MARGIN_M = 0.01  # room for float rounding in `Clutter.in_view`'s cut


def make_clutter(arena, rng: np.random.Generator, realism: float) -> Clutter:
    """Clutter for an arena: about one tape and one wooden patch per 2 m^2, a wall stain per metre of wall."""
    b = arena.bounds
    area = (b.xmax - b.xmin) * (b.ymax - b.ymin)
    n_tape = round(realism * area / 2)
    tapes = np.zeros((n_tape, 8), np.float32)
    for k in range(n_tape):
        x, y = rng.uniform(b.xmin, b.xmax), rng.uniform(b.ymin, b.ymax)
        a, length = rng.uniform(0, math.pi), rng.uniform(0.3, 1.2)
        colour = TAPE_RGB[int(rng.integers(0, len(TAPE_RGB)))]
        dx, dy = math.cos(a) * length / 2, math.sin(a) * length / 2
        tapes[k] = (x - dx, y - dy, x + dx, y + dy, rng.uniform(0.01, 0.025), *colour)
    n_patch = round(realism * area / 2)
    patches = np.zeros((n_patch, 8), np.float32)
    for k in range(n_patch):
        x, y = rng.uniform(b.xmin, b.xmax), rng.uniform(b.ymin, b.ymax)
        w, h = rng.uniform(0.1, 0.4), rng.uniform(0.1, 0.4)
        colour = WOOD_RGB[int(rng.integers(0, len(WOOD_RGB)))]
        patches[k] = (x - w / 2, y - h / 2, x + w / 2, y + h / 2, *colour, 0)
    points = [p for wall in arena.walls(include_hidden=True) for p in wall]
    n_wall = round(realism * 2 * (b.xmax - b.xmin + b.ymax - b.ymin))
    wall = np.zeros((n_wall if points else 0, 8), np.float32)
    for k in range(len(wall)):
        x, y = points[int(rng.integers(0, len(points)))]
        x, y = x + rng.normal(0, 0.3), y + rng.normal(0, 0.3)
        z0 = rng.uniform(0.02, 0.2)
        colour = WALL_PATCH_RGB[int(rng.integers(0, len(WALL_PATCH_RGB)))]
        wall[k] = (x, y, rng.uniform(0.05, 0.2), z0, z0 + rng.uniform(0.05, 0.2), *colour)
    cast = (1.0 + rng.normal(0.0, 0.07 * realism, 3)).astype(np.float32)
    return Clutter(tapes, patches, wall, cast)


@lazy_njit(cache=True, nogil=True)
def _hash(i, j):  # pragma: no cover - compiled
    h = (i * 73856093) ^ (j * 19349663)
    h = (h ^ (h >> 13)) * 1274126177
    return ((h ^ (h >> 16)) & 0xFFFF) / 65535.0


@lazy_njit(cache=True, nogil=True)
def texture_pass(
    rgb, depth, wx, wy, dz, cx, cy, cz, wall_h, realism, tapes, patches, wall, stripe
):  # pragma: no cover - compiled
    """Texture and clutter on the floor and the walls, where `depth` says the ray met them."""
    rows, cols = depth.shape
    reach = np.empty((tapes.shape[0], 4))  # each tape's box, grown by its half-width and 1 mm: outside it, no paint
    for k in range(tapes.shape[0]):
        t = tapes[k]
        grow = t[4] + 1e-3
        reach[k, 0], reach[k, 1] = min(t[0], t[2]) - grow, max(t[0], t[2]) + grow
        reach[k, 2], reach[k, 3] = min(t[1], t[3]) - grow, max(t[1], t[3]) + grow
    for i in range(rows):
        for j in range(cols):
            s = depth[i, j]
            if not s < np.inf:
                continue
            x, y, z = cx + s * wx[i, j], cy + s * wy[i, j], cz + s * dz[i, j]
            if z < 0.005:  # the floor: foam tiles 0.6 m, darker seams, grain
                ti, tj = math.floor(x / 0.6), math.floor(y / 0.6)
                shade = 1.0 + realism * (0.25 * (_hash(ti, tj) - 0.5))
                fx, fy = x / 0.6 - ti, y / 0.6 - tj
                if fx < 0.02 or fy < 0.02:
                    shade *= 1.0 - 0.5 * realism
                dots = _hash(int(x * 60.0), int(y * 60.0))
                shade *= 1.0 + realism * 0.2 * (dots - 0.5)
                for c in range(3):
                    rgb[i, j, c] *= shade
                for k in range(patches.shape[0]):
                    p = patches[k]
                    if p[0] <= x <= p[2] and p[1] <= y <= p[3]:
                        grain = 0.85 + 0.3 * _hash(int(x * 80.0), int(y * 20.0))
                        for c in range(3):
                            rgb[i, j, c] = p[4 + c] * grain
                for k in range(tapes.shape[0]):
                    if not (reach[k, 0] <= x <= reach[k, 1] and reach[k, 2] <= y <= reach[k, 3]):
                        continue
                    t = tapes[k]
                    vx, vy = t[2] - t[0], t[3] - t[1]
                    u = ((x - t[0]) * vx + (y - t[1]) * vy) / (vx * vx + vy * vy)
                    if 0.0 <= u <= 1.0:
                        px, py = t[0] + u * vx - x, t[1] + u * vy - y
                        if px * px + py * py <= t[4] * t[4]:
                            for c in range(3):
                                rgb[i, j, c] = t[5 + c]
            else:  # a wall: a band along its top, stains, a mottled paint
                shade = 1.0 + realism * 0.12 * (_hash(int(x * 25.0 + y * 25.0), int(z * 25.0)) - 0.5)
                for c in range(3):
                    rgb[i, j, c] *= shade
                if realism > 0.3 and wall_h - 0.07 <= z <= wall_h - 0.02:
                    for c in range(3):
                        rgb[i, j, c] = stripe[c]
                for k in range(wall.shape[0]):
                    w = wall[k]
                    if w[3] <= z <= w[4] and (x - w[0]) ** 2 + (y - w[1]) ** 2 <= w[2] * w[2]:
                        for c in range(3):
                            rgb[i, j, c] = w[5 + c]


@lazy_njit(cache=True, nogil=True)
def light_pass(rgb, gains, gradient_u, gradient_v, vignette, blur_px):  # pragma: no cover - compiled
    """Per-channel gains (cast and exposure), a light gradient across the frame, vignetting, and a
    horizontal motion blur `blur_px` wide, in place on the float image before noise."""
    rows, cols = rgb.shape[0], rgb.shape[1]
    for i in range(rows):
        fv = (i + 0.5) / rows - 0.5
        for j in range(cols):
            fu = (j + 0.5) / cols - 0.5
            light = (1.0 + gradient_u * fu + gradient_v * fv) * (1.0 - vignette * (fu * fu + fv * fv) * 2.0)
            for c in range(3):
                rgb[i, j, c] *= gains[c] * light
    width = int(blur_px)
    if width >= 2:
        row = np.empty((cols, 3), np.float32)
        for i in range(rows):
            for j in range(cols):
                for c in range(3):
                    row[j, c] = rgb[i, j, c]
            for j in range(cols):
                a = max(0, j - width // 2)
                b = min(cols, a + width)
                for c in range(3):
                    acc = 0.0
                    for q in range(a, b):
                        acc += row[q, c]
                    rgb[i, j, c] = acc / (b - a)


def frame_light(rng: np.random.Generator, clutter: Clutter, realism: float) -> tuple[np.ndarray, float, float, float]:
    """This frame's channel gains (the run's cast, a little jitter, an exposure that now and then
    washes out) and its light gradient and vignetting."""
    exposure = 1.0 + realism * (0.35 if rng.random() < 0.1 else 0.0) + rng.normal(0.0, 0.05 * realism)
    gains = (clutter.cast * (1.0 + rng.normal(0.0, 0.02 * realism, 3)) * exposure).astype(np.float32)
    angle = rng.uniform(-math.pi, math.pi)
    strength = realism * rng.uniform(0.1, 0.5)
    return gains, strength * math.cos(angle), strength * math.sin(angle), 0.3 * realism
