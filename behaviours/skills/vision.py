"""Vision skills (OpenCV): block detection, depth fiducials and wall distances.

Block detection follows the design document: Gaussian blur; HSV thresholds per colour from the
robot's calibration; connected components per colour; the largest component above a minimum area
per colour; the closest block is the largest of those. Distance is measured two ways and fused:
the analytic D = R / sin(c P) (R the block's radius, P its radius in pixels, c calibrated) and the
depth camera at the blob, used where it is valid (the depth camera has a minimum range).

Measured on renders (bench/vision.py), the analytic figure errs several times more than the other
two (the camera looks down, so a blob holds the block's top as well as its face, and its size
depends on more than the distance), and the depth camera has no reading closer than 0.8 m. So a
third figure is added and preferred where depth is invalid: the floor contact, the ground range of
the ray through the blob's lowest row (blocks stand on the floor). All three are reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numba
import numpy as np

from ...hal.camera_model import horizon_row, pixel_rays
from ...hal.profiles import CameraSpec, VisionSpec


@dataclass(frozen=True)
class BlockDetection:
    colour: str
    u: float  # centroid column
    v: float  # centroid row
    area: int  # pixels
    bearing: float  # radians in the robot frame, left positive
    distance_analytic: float  # camera to block, line of sight: R / sin(c P)
    distance_depth: float | None  # the same from the depth camera (None where it has no valid reading)
    distance_ground: float | None  # the same from where the blob's bottom meets the floor (None if cut off)
    distance: float  # the fused figure: depth where valid, else the floor contact, else the analytic one
    ground_range: float  # horizontal distance from the camera

    def position_in_robot(self, camera: CameraSpec) -> tuple[float, float]:
        """Where the block stands in the robot frame (x forward, y left)."""
        return (
            camera.x + self.ground_range * math.cos(self.bearing),
            camera.y + self.ground_range * math.sin(self.bearing),
        )


def colour_masks(rgb: np.ndarray, vision: VisionSpec) -> dict[str, np.ndarray]:
    """Steps 1-2: blur, then one binary image per colour from the HSV thresholds."""
    k = vision.blur_kernel | 1
    smooth = cv2.GaussianBlur(rgb, (k, k), 0)
    hsv = cv2.cvtColor(smooth, cv2.COLOR_RGB2HSV)
    masks = {}
    for colour, ranges in vision.colours.items():
        mask = np.zeros(hsv.shape[:2], np.uint8)
        for low, high in ranges:
            mask |= cv2.inRange(hsv, np.array(low, np.uint8), np.array(high, np.uint8))
        masks[colour] = mask
    return masks


def detect_blocks(
    rgb: np.ndarray, depth: np.ndarray | None, camera: CameraSpec, vision: VisionSpec
) -> list[BlockDetection]:
    """Steps 3-5: per colour, the largest connected component above the minimum area, with its
    distance; sorted largest first, so the first is the closest block. Blobs whose centre stands
    higher than a block can (the fiducial balls share the block colours) are left out."""
    scale = (camera.width * camera.height) / (160 * 120)
    min_area = max(1, int(vision.min_area * scale))
    c = vision.c_rad_per_px * 160 / camera.width
    found = []
    for colour, mask in colour_masks(rgb, vision).items():
        _count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        for label in 1 + np.argsort(-stats[1:, cv2.CC_STAT_AREA]):  # largest first
            if stats[label, cv2.CC_STAT_AREA] < min_area:
                break
            detection = _measure(colour, int(label), labels, stats, centroids, depth, camera, vision, c)
            if detection is not None:  # the largest blob that can be a block (not a marker ball)
                found.append(detection)
                break
    return sorted(found, key=lambda d: -d.area)


def _measure(colour, label, labels, stats, centroids, depth, camera, vision, c) -> BlockDetection | None:
    """Bearing and distances of one blob; None when its centre stands higher than a block can."""
    area = int(stats[label, cv2.CC_STAT_AREA])
    u, v = (float(x) for x in centroids[label])
    rays = pixel_rays(camera, np.array([u]), np.array([v]))
    length = float(rays.length[0])
    horizontal = float(rays.horizontal[0])
    pixel_radius = math.sqrt(area / math.pi)
    analytic = vision.block_radius / math.sin(min(c * pixel_radius, math.pi / 2))
    measured = None
    if depth is not None:
        values = depth[labels == label]
        values = values[np.isfinite(values)]
        if values.size >= max(3, area // 4):
            measured = float(np.median(values)) * length
    ground = None
    bottom = int(stats[label, cv2.CC_STAT_TOP] + stats[label, cv2.CC_STAT_HEIGHT])
    if bottom < camera.height - 1:  # the blob's lowest row is in the image: its floor contact
        low = pixel_rays(camera, np.array([u]), np.array([bottom - 0.5]))
        if float(low.dz[0]) < -1e-6:
            ground_range = camera.z / -float(low.dz[0]) * float(low.horizontal[0]) + vision.block_radius
            ground = ground_range / horizontal * length  # as a line-of-sight distance to the centre
    fused = measured if measured is not None else ground if ground is not None else analytic
    height = camera.z + fused / length * float(rays.dz[0])
    if height > vision.max_block_height:
        return None
    return BlockDetection(
        colour, u, v, area, float(rays.bearing[0]), analytic, measured, ground, fused, fused / length * horizontal
    )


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
    for k in range(rows):
        row = round(horizon - spacing * (k + 1) * camera.height / 120)
        if not 0 <= row < camera.height:
            continue
        edges = np.linspace(0, camera.width, intervals + 1).astype(np.int64)
        # the median, not the mean: an interval across a wall's edge would otherwise average a near
        # and a far wall into a distance to neither (measured: it misleads the filter)
        bearings, ranges, ok = _interval_medians(depth[row], horizontal[row], bearing[row], edges)
        out.extend(DepthFiducial(float(bearings[k]), float(ranges[k]), row) for k in np.flatnonzero(ok))
    return out


@numba.njit(cache=True, nogil=True)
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
