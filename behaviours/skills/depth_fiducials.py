"""Vision skills (OpenCV) on depth: fiducials and wall distances (block detection is in
`block_detection`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...common.lazy_jit import lazy_njit
from ...hal.camera_model import horizon_row, pixel_rays
from ...hal.profiles import CameraSpec


@dataclass(frozen=True)
class DepthFiducial:
    """An averaged wall distance: a ground range along a bearing, from one interval of one row."""

    bearing: float
    range: float
    row: int


def extract_fiducials(
    depth: np.ndarray, camera: CameraSpec, rows: int = 4, intervals: int = 4, spacing: int = 3
) -> list[DepthFiducial]:
    """The document's first implementation: N rows above the horizon, each averaged over a few
    intervals, give distances and bearings to walls (walls are the only things that tall)."""
    horizon = horizon_row(camera)
    out = []
    rays = pixel_rays(camera)
    horizontal, bearing = rays.horizontal, rays.bearing
    edges = np.linspace(0, camera.width, intervals + 1).astype(np.int64)
    for k in range(rows):
        row = round(horizon - spacing * (k + 1) * camera.height / 120)
        if not 0 <= row < camera.height:
            continue
        # the median, not the mean: an interval across a wall's edge would otherwise average a near
        # and a far wall into a distance to neither (measured: it misleads the filter)
        bearings, ranges, ok = _interval_medians(depth[row], horizontal[row], bearing[row], edges)
        out.extend(DepthFiducial(float(bearings[k]), float(ranges[k]), row) for k in np.flatnonzero(ok))
    return out


@lazy_njit(cache=True, nogil=True)
def _interval_medians(depth, horizontal, bearing, edges):  # pragma: no cover - compiled
    """Per interval of one image row: the median bearing and ground range of the valid depth pixels
    (an interval with fewer than a third of its pixels valid, or fewer than two, has none)."""
    n = len(edges) - 1
    bearings, ranges, ok = np.zeros(n), np.zeros(n), np.zeros(n, np.bool_)
    for k in range(n):
        a, b = edges[k], edges[k + 1]
        vals = np.empty(b - a)
        bears = np.empty(b - a)
        m = 0
        for j in range(a, b):
            v = depth[j] * horizontal[j]
            if np.isfinite(v):
                vals[m] = v
                bears[m] = bearing[j]
                m += 1
        if m < max(2, (b - a) // 3):
            continue
        ranges[k] = np.median(vals[:m])
        bearings[k] = np.median(bears[:m])
        ok[k] = True
    return bearings, ranges, ok


@dataclass(frozen=True)
class WallDistances:
    left: float | None
    ahead: float | None
    right: float | None


def wall_distances(depth: np.ndarray, camera: CameraSpec, intervals: int = 4) -> WallDistances:
    """The document's second implementation: one row above the horizon, a few intervals: the wall
    ahead, on the left and on the right (ground ranges; None where the depth camera has nothing)."""
    fids = extract_fiducials(depth, camera, rows=1, intervals=intervals)
    by_bearing = sorted(fids, key=lambda f: -f.bearing)  # left first
    if not by_bearing:
        return WallDistances(None, None, None)
    left = by_bearing[0].range if by_bearing[0].bearing > 0.1 else None
    right = by_bearing[-1].range if by_bearing[-1].bearing < -0.1 else None
    middle = [f.range for f in by_bearing if abs(f.bearing) <= 0.25]
    return WallDistances(left, min(middle) if middle else None, right)
