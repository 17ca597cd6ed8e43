"""The pinhole model of a pitched camera, shared by the renderer and by vision.

A pixel's ray is expressed in the robot frame (x forward, y left, z up) and scaled so that its
component along the optical axis is 1: a point at parameter s on the ray is at depth s, which is
what a depth camera reports.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .profiles import CameraSpec


@dataclass(frozen=True)
class PixelRays:
    dx: np.ndarray  # H x W
    dy: np.ndarray
    dz: np.ndarray

    @functools.cached_property
    def horizontal(self) -> np.ndarray:
        """Horizontal length of each ray per unit depth: ground range = depth * horizontal (read-only,
        computed once)."""
        return _read_only(np.hypot(self.dx, self.dy))

    @functools.cached_property
    def bearing(self) -> np.ndarray:
        """Each pixel's bearing in the robot frame (radians, left positive; read-only, computed once)."""
        return _read_only(np.arctan2(self.dy, self.dx))

    @property
    def length(self) -> np.ndarray:
        """Line-of-sight distance per unit depth."""
        return np.sqrt(self.dx**2 + self.dy**2 + self.dz**2)


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


def pixel_rays(spec: CameraSpec, u: np.ndarray | None = None, v: np.ndarray | None = None) -> PixelRays:
    """Rays through pixel centres (all of them, or the given pixel coordinates)."""
    if u is None or v is None:
        return _all_rays(spec)
    return _rays(spec, u, v)


@functools.lru_cache(maxsize=8)
def _all_rays(spec: CameraSpec) -> PixelRays:
    """Every pixel's ray: the same for every frame of a camera, so computed once."""
    cols = np.arange(spec.width, dtype=np.float32) + 0.5
    rows = np.arange(spec.height, dtype=np.float32) + 0.5
    u, v = np.meshgrid(cols, rows)
    rays = _rays(spec, u, v)
    for array in (rays.dx, rays.dy, rays.dz):
        _read_only(array)
    return rays


def _rays(spec: CameraSpec, u: np.ndarray, v: np.ndarray) -> PixelRays:
    xn = (np.asarray(u, np.float32) - spec.width / 2) / np.float32(spec.fx)
    yn = (np.asarray(v, np.float32) - spec.height / 2) / np.float32(spec.fy)
    cp, sp = math.cos(spec.pitch), math.sin(spec.pitch)
    return PixelRays((cp - yn * sp).astype(np.float32), (-xn).astype(np.float32), (-sp - yn * cp).astype(np.float32))


def horizon_row(spec: CameraSpec) -> float:
    """The image row of the horizon (rays level with the floor); rows above it see walls."""
    return spec.height / 2 - spec.fy * math.tan(spec.pitch)
