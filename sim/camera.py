"""An RGB + depth renderer of the 2.5-D world seen from the camera's mounting pose.

Walls are prisms of the arena's wall height on a flat floor; blocks are 5 cm boxes (stacks are
taller boxes); fiducials are two stacked balls. Every pixel's ray is fixed in the robot frame, so
per frame the work is: one batched wall cast over a fan of bearings (interpolated per pixel), a
floor-plane hit, and exact ray-box and ray-sphere tests for the few objects in view. Brightness
varies frame to frame, pixels get noise, and depth is valid only in the depth camera's range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..hal.camera_model import pixel_rays
from ..hal.profiles import CameraSpec
from ..maps.model import BLOCK_SIZE_M
from .camera_realism import EXPOSURE_S, STRIPE_RGB, frame_light, light_pass, make_clutter, texture_pass
from .render_kernels import ball_pass, base_pass, box_pass, finish_pass
from .world import SimWorld

COLOURS_RGB = {
    "red": (200, 30, 35),
    "blue": (30, 60, 190),
    "yellow": (225, 205, 40),
    "orange": (235, 120, 20),
    "green": (40, 160, 60),
}
_COLOURS = {name: np.array(rgb, np.float32) for name, rgb in COLOURS_RGB.items()}
WALL_RGB = np.array((208, 206, 200), np.float32)
FLOOR_RGB = np.array((96, 90, 84), np.float32)
BACKGROUND_RGB = np.array((45, 45, 50), np.float32)
_PALETTE = np.stack([BACKGROUND_RGB, FLOOR_RGB, WALL_RGB]).astype(np.float32)
FIDUCIAL_BOTTOM_Z = 0.24  # centre height of the lower ball
MAX_OBJECT_RANGE = 5.0


@dataclass(frozen=True)
class Scene:
    """One frame's camera pose, objects (as `CameraRenderer._objects` gives them), light
    (gains, gradient u and v, vignetting, motion blur; None on the plain camera), gain and noise offset."""

    cx: float
    cy: float
    cz: float
    th: float
    objects: list[tuple]
    light: tuple | None
    gain: np.float32
    offset: int


class CameraRenderer:
    def __init__(self, world: SimWorld, spec: CameraSpec):
        self.world = world
        self.spec = spec
        rays = pixel_rays(spec)
        self.dx, self.dy, self.dz = rays.dx, rays.dy, rays.dz
        self.hnorm = np.hypot(self.dx, self.dy)
        self.bearing = np.arctan2(self.dy, self.dx).astype(np.float32)
        lo, hi = float(self.bearing.min()), float(self.bearing.max())
        self._bearings = (lo, hi)  # of the pixels' rays, off the heading
        self.fan = np.linspace(lo, hi, max(48, spec.width // 2 + 1)).astype(np.float32)  # one ray per 2 columns
        # the fan is fixed in the robot frame, so each pixel's place between two fan rays is too
        pos = (self.bearing - lo) / (hi - lo) * (len(self.fan) - 1)
        self._fan_map = np.ascontiguousarray(pos, np.float32)  # where each pixel reads the fan
        with np.errstate(divide="ignore"):
            self.s_floor = np.where(self.dz < -1e-6, spec.z / np.maximum(-self.dz, 1e-9), np.inf).astype(np.float32)
        self.hnorm = np.ascontiguousarray(self.hnorm, np.float32)
        # Noise is drawn once into banks four frames long; each frame reads them at a random offset,
        # which costs a slice instead of tens of thousands of fresh normal samples per frame.
        n = spec.width * spec.height
        self._rgb_noise = world.rng.normal(0.0, spec.pixel_noise, 4 * n * 3).astype(np.float32)
        self._depth_noise = world.rng.normal(0.0, 1.0, 4 * n).astype(np.float32)
        gx, gy = np.gradient(world.grid.distance)
        self._normals = (gy, gx)  # d(distance)/dx is along columns, /dy along rows
        self.realism = float(world.faults.camera_realism)
        if self.realism > 0:  # its own generator: the world's draws stay as they are without it
            self._realism_rng = np.random.default_rng((world.seed, 0x5EE))
            self.clutter = make_clutter(world.arena, self._realism_rng, self.realism)
            self._stripe = np.asarray(STRIPE_RGB, np.float32)
            self._rgb_noise *= np.float32(1.0 + self.realism)  # grain: a real sensor is noisier

    def camera_origin(self) -> tuple[float, float, float, float]:
        px, py, th = self.world.pose
        c, s = math.cos(th), math.sin(th)
        return px + c * self.spec.x - s * self.spec.y, py + s * self.spec.x + c * self.spec.y, self.spec.z, th

    def scene(self) -> Scene:
        """What a frame taken now shows: the camera's pose, the objects where they stand, and this
        frame's random draws (made now, in the order a frame has always drawn them)."""
        w = self.world
        cx, cy, cz, th = self.camera_origin()
        objects = list(self._objects())
        light = None
        if self.realism > 0:
            blur = self.realism * abs(float(w.body.angular_velocity)) * EXPOSURE_S * self.spec.fx
            light = (*frame_light(self._realism_rng, self.clutter, self.realism), blur)
        gain = np.float32(1.0 + w.rng.uniform(-w.faults.lighting, w.faults.lighting))
        offset = int(w.rng.integers(0, 3 * self.dx.size))
        return Scene(cx, cy, cz, th, objects, light, gain, offset)

    def warm_up(self) -> None:
        """Draw a box and a ball ahead of the camera (in the realistic camera's light), so that every
        drawing kernel is compiled before a run against the clock; no random number is drawn."""
        cx, cy, cz, th = self.camera_origin()
        c, s = math.cos(th), math.sin(th)
        box = (cx + 0.5 * c, cy + 0.5 * s, 0.0, BLOCK_SIZE_M / 2, 0.0, BLOCK_SIZE_M, "box", "red")
        ball = (cx + 0.8 * c, cy + 0.8 * s, 0.0, 0.04, cz - 0.04, cz + 0.04, "ball", "blue")
        light = None if self.realism == 0 else (np.ones(3, np.float32), 0.1, 0.0, 0.1, 1.0)
        self.draw(Scene(cx, cy, cz, th, [box, ball], light, np.float32(1.0), 0))

    def draw(self, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
        """The frame of a `scene`: (rgb uint8 H x W x 3, depth float32 H x W, NaN where invalid), a
        function of the scene alone, whenever it is called."""
        w = self.world
        spec = self.spec
        cx, cy, cz, th = scene.cx, scene.cy, scene.cz, scene.th
        fan_angles = self.fan + np.float32(th)
        fan_d = w.segments.cast(cx, cy, fan_angles, 8.0)
        fan_shade = self._wall_shade(cx, cy, fan_angles, fan_d)
        rgb = np.empty((*self.dx.shape, 3), np.float32)
        depth = np.empty(self.dx.shape, np.float32)
        base_pass(
            fan_d.astype(np.float32),
            fan_shade,
            self._fan_map,
            self.hnorm,
            self.dz,
            self.s_floor,
            np.float32(cz),
            np.float32(w.arena.wall_height),
            _PALETTE,
            rgb,
            depth,
        )
        # world-frame horizontal ray directions
        c, s = np.float32(math.cos(th)), np.float32(math.sin(th))
        wx = c * self.dx - s * self.dy
        wy = s * self.dx + c * self.dy
        if scene.light is not None:
            k = self.clutter.in_view(cx, cy, th, *self._bearings)
            height = np.float32(w.arena.wall_height)
            texture_pass(
                rgb, depth, wx, wy, self.dz, cx, cy, cz, height, self.realism, k.tapes, k.patches, k.wall, self._stripe
            )
        self._draw_objects(rgb, depth, scene.objects, cx, cy, cz, th, wx, wy)
        if scene.light is not None:
            gains, gu, gv, vignette, blur = scene.light
            light_pass(rgb, gains, np.float32(gu), np.float32(gv), np.float32(vignette), np.float32(blur))
        image = np.empty(rgb.shape, np.uint8)
        out_depth = np.empty(depth.shape, np.float32)
        finish_pass(
            rgb,
            depth,
            scene.gain,
            self._rgb_noise,
            self._depth_noise,
            scene.offset,
            np.float32(spec.depth_noise),
            np.float32(spec.depth_min),
            np.float32(spec.depth_max),
            image,
            out_depth,
        )
        return image, out_depth

    def _wall_shade(self, cx: float, cy: float, angles: np.ndarray, dist: np.ndarray) -> np.ndarray:
        """Lambert-like shading of the wall each fan ray meets, from the distance field's gradient
        just in front of the wall, so that faces at different angles read as different greys."""
        grid = self.world.grid
        back = np.maximum(dist - 1.5 * grid.resolution, 0.0)
        i, j = grid.to_cell(cx + back * np.cos(angles), cy + back * np.sin(angles))
        nx, ny = self._normals[0][i, j], self._normals[1][i, j]
        norm = np.hypot(nx, ny) + 1e-9
        light = (nx * 0.6 + ny * 0.8) / norm
        return (0.82 + 0.18 * light).astype(np.float32)

    def _objects(self):
        """(x, y, angle, half length, bottom, top, kind, colour) of every box and ball that could be seen."""
        w = self.world
        for blk in w.blocks.values():
            x, y = blk.body.position
            yield x, y, blk.body.angle, BLOCK_SIZE_M * blk.size / 2, 0.0, BLOCK_SIZE_M, "box", blk.colour
        for stack in w.stacks:
            x, y = stack.body.position
            yield (
                x,
                y,
                stack.body.angle,
                BLOCK_SIZE_M / 2,
                0.0,
                BLOCK_SIZE_M * len(stack.colours),
                "box",
                stack.colours[0],
            )
        for f in w.arena.fiducials:
            z0 = FIDUCIAL_BOTTOM_Z
            z1 = z0 + f.bottom_radius + f.top_radius
            yield f.x, f.y, 0.0, f.bottom_radius, z0 - f.bottom_radius, z0 + f.bottom_radius, "ball", f.bottom_colour
            yield f.x, f.y, 0.0, f.top_radius, z1 - f.top_radius, z1 + f.top_radius, "ball", f.top_colour

    def _draw_objects(self, rgb, depth, everything, cx, cy, cz, th, wx, wy) -> None:
        half_fov = self.spec.hfov / 2 + 0.35
        objects = []
        for obj in everything:  # a cheap cut first: in range, and roughly within the field of view
            dx, dy = obj[0] - cx, obj[1] - cy
            bearing = math.atan2(dy, dx) - th
            if (
                dx * dx + dy * dy < MAX_OBJECT_RANGE**2
                and abs(math.atan2(math.sin(bearing), math.cos(bearing))) < half_fov
            ):
                objects.append(obj)
        if not objects:
            return
        arr = np.array([o[:6] for o in objects], np.float64)
        windows = self._windows(arr, cx, cy, cz, th)
        order = np.argsort(np.hypot(arr[:, 0] - cx, arr[:, 1] - cy))
        for k in order:
            if windows[k] is None:
                continue
            x, y, ang, half, bottom, top, kind, colour = objects[k]
            if kind == "box":
                self._box(rgb, depth, windows[k], x - cx, y - cy, ang, half, top, cz, colour, wx, wy)
            else:
                self._ball(rgb, depth, windows[k], x - cx, y - cy, (bottom + top) / 2 - cz, half, colour, wx, wy)

    def _pixels(self, window, wx, wy) -> tuple:
        """The passes' first arguments after the images: the window's rows and columns, the rays."""
        rs, cs = window
        return rs.start, rs.stop, cs.start, cs.stop, wx, wy, self.dz

    def _box(self, rgb, depth, window, rel_x, rel_y, ang, half_len, height, cz, colour, wx, wy) -> None:
        ca, sa = math.cos(ang), math.sin(ang)
        ox, oy = ca * -rel_x + sa * -rel_y, -sa * -rel_x + ca * -rel_y  # ray origin in the box's frame
        f = np.float32
        half_w = BLOCK_SIZE_M / 2
        slabs = (f(-half_len - ox), f(half_len - ox), f(-half_w - oy), f(half_w - oy), f(0.0 - cz), f(height - cz))
        box_pass(rgb, depth, *self._pixels(window, wx, wy), f(ca), f(sa), *slabs, _COLOURS[colour])

    def _ball(self, rgb, depth, window, ox_, oy_, oz_, r, colour, wx, wy) -> None:
        ox, oy, oz = -ox_, -oy_, -oz_  # the camera relative to the ball's centre
        f = np.float32
        c = ox * ox + oy * oy + oz * oz - r * r
        ball_pass(rgb, depth, *self._pixels(window, wx, wy), f(ox), f(oy), f(oz), f(c), _COLOURS[colour])

    def _windows(self, arr: np.ndarray, cx: float, cy: float, cz: float, th: float) -> list:
        """For every object, the image rows and columns it can cover (None when out of view)."""
        spec = self.spec
        n = len(arr)
        corners = np.array([(sx, sy, sz) for sx in (-1, 1) for sy in (-1, 1) for sz in (0, 1)], np.float64)
        radius = arr[:, 3:4] * 1.5
        px = arr[:, 0:1] + corners[None, :, 0] * radius - cx
        py = arr[:, 1:2] + corners[None, :, 1] * radius - cy
        pz = np.where(corners[None, :, 2] > 0, arr[:, 5:6], arr[:, 4:5]) - cz
        c, s = math.cos(th), math.sin(th)
        rx, ry = c * px + s * py, -s * px + c * py
        cp, sp = math.cos(spec.pitch), math.sin(spec.pitch)
        zc = cp * rx - sp * pz
        visible = (zc > 0.01).any(axis=1) & (np.hypot(arr[:, 0] - cx, arr[:, 1] - cy) < MAX_OBJECT_RANGE)
        zc = np.maximum(zc, 0.01)
        u = -ry / zc * spec.fx + spec.width / 2
        v = (-sp * rx - cp * pz) / zc * spec.fy + spec.height / 2
        u0 = np.maximum(0, np.floor(u.min(axis=1)) - 1).astype(int)
        u1 = np.minimum(spec.width, np.ceil(u.max(axis=1)) + 1).astype(int)
        v0 = np.maximum(0, np.floor(v.min(axis=1)) - 1).astype(int)
        v1 = np.minimum(spec.height, np.ceil(v.max(axis=1)) + 1).astype(int)
        out: list = [None] * n
        for k in np.nonzero(visible & (u0 < u1) & (v0 < v1))[0]:
            out[k] = (slice(v0[k], v1[k]), slice(u0[k], u1[k]))
        return out
