"""Block detection on a camera frame (OpenCV), after the design document's pipeline, made to hold on
real frames: grey-world white balance; Gaussian blur; HSV thresholds per colour from the robot's
calibration (colours the profile lists in `decide_together` share one mask and each blob takes the
colour most of its pixels have); every connected component, not one per colour; then shape checks
that a painted 5 cm cube passes and the background does not:

- a blob wholly above the horizon cannot stand on the floor (the camera is higher than a block);
- a blob wider than a block can look, cut by the image's side and wider than tall, or long and
  thin (a stripe or tape), is background;
- a ragged blob (area well under its convex hull: cloth, skin, reflections) is background;
- a blob much narrower than a block at the distance of its floor contact is a speck or a far thing;
- where depth measures a blob: flat on the floor (tape, a board) or wider than two blocks (a poster,
  a stain on a wall) is not a block;
- balls share the block colours (the marker balls): on an RGB-D frame, a blob whose centre stands
  higher than a block can is left out; without depth its height is unknown (a near stack looks as
  high), so a round blob is a ball, and so is a pair of round-ish blobs of two colours stacked;
- on an RGB-D frame, a blob with no depth reading whose floor contact lies well inside the depth
  camera's range is not standing there (a block there would be measured): a marker ball nearer
  than the depth camera's near limit, which the floor contact puts metres away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from ...hal.camera_model import horizon_row, pixel_rays
from ...hal.profiles import CameraSpec, VisionSpec

BLOCK_SIDE_M = 0.05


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
    box: tuple[int, int, int, int] = (0, 0, 0, 0)  # x0, y0, x1, y1 (exclusive) in the frame's pixels
    confidence: float = 1.0  # the share of the blob's pixels of its colour, times how solid its shape is

    def position_in_robot(self, camera: CameraSpec) -> tuple[float, float]:
        """Where the block stands in the robot frame (x forward, y left)."""
        return (
            camera.x + self.ground_range * math.cos(self.bearing),
            camera.y + self.ground_range * math.sin(self.bearing),
        )


def white_balanced(rgb: np.ndarray) -> np.ndarray:
    """Grey-world white balance over the near-grey pixels (floor, walls; sampled every 2nd row and
    column): each channel is scaled so that their mean is neutral, by at most a third either way;
    unchanged when too few are grey or the cast is under 2%."""
    sample = np.ascontiguousarray(rgb[::2, ::2])
    hsv = cv2.cvtColor(sample, cv2.COLOR_RGB2HSV)
    grey = ((hsv[..., 1] < 51) & (hsv[..., 2] > 40) & (hsv[..., 2] < 245)).astype(np.uint8)  # S < 20%
    if cv2.countNonZero(grey) < grey.size // 20:
        return rgb
    mean = np.array(cv2.mean(sample, grey)[:3])
    gains = np.clip(mean.mean() / np.maximum(mean, 1.0), 0.75, 1.33)
    if np.all(np.abs(gains - 1.0) < 0.02):
        return rgb
    return cv2.transform(rgb, np.diag(gains).astype(np.float32))


HUE_SLACK = 3  # OpenCV hue units (0-180): a fading region's hue drifts as its saturation falls


def hsv_image(rgb: np.ndarray, vision: VisionSpec) -> np.ndarray:
    """The frame as the thresholds see it: white-balanced, blurred (`vision.blur_kernel`), in HSV."""
    k = vision.blur_kernel | 1
    return cv2.cvtColor(cv2.GaussianBlur(white_balanced(rgb), (k, k), 0), cv2.COLOR_RGB2HSV)


def colour_masks(rgb: np.ndarray, vision: VisionSpec) -> dict[str, np.ndarray]:
    """White balance, blur, then one binary image per colour from the HSV thresholds."""
    return _masks(rgb, vision)[0]


def _masks(rgb: np.ndarray, vision: VisionSpec) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per colour, the pixels within its thresholds, and the pixels of its hues (widened by
    `HUE_SLACK`) at half its floors of saturation and value (where a region of that hue fades out)."""
    hsv = hsv_image(rgb, vision)
    strong, weak = {}, {}
    for colour, ranges in vision.colours.items():
        mask = np.zeros(hsv.shape[:2], np.uint8)
        for low, high in ranges:
            mask |= cv2.inRange(hsv, np.array(low, np.uint8), np.array(high, np.uint8))
        faint = np.zeros(hsv.shape[:2], np.uint8)
        if cv2.countNonZero(mask):  # only a colour in view has a halo to measure
            for low, high in ranges:
                near = (max(low[0] - HUE_SLACK, 0), low[1] // 2, low[2] // 2)
                wide = (min(high[0] + HUE_SLACK, 180), high[1], high[2])
                faint |= cv2.inRange(hsv, np.array(near, np.uint8), np.array(wide, np.uint8))
        strong[colour], weak[colour] = mask, faint
    return strong, weak


@dataclass
class _Blob:
    colour: str
    mask: np.ndarray  # bool, the blob's pixels (a view of the labels)
    x: int
    y: int
    w: int
    h: int
    area: int
    u: float
    v: float
    share: float  # of the blob's pixels that are of its colour
    halo: float  # of the pixels round the blob that are of its hues, fainter: a region fading out, not paint
    solidity: float = 1.0
    round_fit: float = 0.0  # overlap of the blob and its fitted ellipse


WORK_PIXELS = 240 * 180  # a larger frame is detected on a copy shrunk by a whole factor to at most this


def detect_blocks(
    rgb: np.ndarray, depth: np.ndarray | None, camera: CameraSpec, vision: VisionSpec
) -> list[BlockDetection]:
    """Every blob that passes the shape checks, as a block with its distance; sorted largest first,
    so the first is the closest block. Boxes, centroids and areas are in the frame's own pixels."""
    step = 1
    while (camera.width // step) * (camera.height // step) > WORK_PIXELS:
        step += 1
    if step == 1:
        return _detect(rgb, depth, camera, vision)
    width, height = camera.width // step, camera.height // step
    small = cv2.resize(rgb[: height * step, : width * step], (width, height), interpolation=cv2.INTER_AREA)
    small_depth = (
        None if depth is None else np.ascontiguousarray(depth[step // 2 :: step, step // 2 :: step][:height, :width])
    )
    found = _detect(small, small_depth, camera.at_resolution(width, height), vision)
    return [_in_frame_pixels(d, step) for d in found]


def _in_frame_pixels(detection: BlockDetection, step: int) -> BlockDetection:
    x0, y0, x1, y1 = detection.box
    return replace(
        detection,
        u=(detection.u + 0.5) * step - 0.5,
        v=(detection.v + 0.5) * step - 0.5,
        area=detection.area * step * step,
        box=(x0 * step, y0 * step, x1 * step, y1 * step),
    )


def _detect(rgb: np.ndarray, depth: np.ndarray | None, camera: CameraSpec, vision: VisionSpec) -> list[BlockDetection]:
    scale = (camera.width * camera.height) / (160 * 120)
    min_area = max(1, int(vision.min_area * scale))
    masks, faint = _masks(rgb, vision)
    blobs, background = [], []
    for blob in _blobs(masks, faint, vision, min_area, scale):
        (blobs if _block_shaped(blob, camera, scale) else background).append(blob)
    gap = round(5 * math.sqrt(scale))
    blobs = [b for b in _without_fragments(blobs, gap, 4 * min_area) if not _piece_of_stripe(b, background, 3 * gap)]
    blobs = [part for b in blobs for part in _side_by_side(b, camera.height)]
    if depth is None:  # no depth to measure a blob's height by: balls are told by their shape
        blobs = _without_markers(blobs)
    c = vision.c_rad_per_px * 160 / camera.width
    found = []
    for blob in blobs:
        detection = _measure(blob, depth, camera, vision, c)
        if detection is not None:
            found.append(detection)
    return sorted(found, key=lambda d: -d.area)


def _blobs(
    masks: dict[str, np.ndarray], faint: dict[str, np.ndarray], vision: VisionSpec, min_area: int, scale: float
) -> list[_Blob]:
    """Connected components of each colour group, each given the colour most of its pixels have,
    and how much of its surroundings are of its hues, fainter."""
    groups: list[list[str]] = []
    together = [[c for c in g if c in masks] for g in vision.decide_together]
    for colour in masks:
        group = next((g for g in together if colour in g), [colour])
        if group not in groups:
            groups.append(group)
    side = max(3, round(5 * math.sqrt(scale)) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (side, side))
    out = []
    for group in groups:
        union = masks[group[0]].copy()
        for colour in group[1:]:
            union |= masks[colour]
        fading = faint[group[0]].copy()
        for colour in group[1:]:
            fading |= faint[colour]
        fading &= ~union
        if not cv2.countNonZero(union):
            continue
        union = cv2.morphologyEx(union, cv2.MORPH_CLOSE, kernel)  # one blob across a cube's holes and edges
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(union, connectivity=8)
        for label in range(1, count):
            area = int(stats[label, cv2.CC_STAT_AREA])
            if area < min_area:
                continue
            x, y, w, h = (int(s) for s in stats[label, :4])
            pixels = labels[y : y + h, x : x + w] == label
            votes = [int(np.count_nonzero(masks[c][y : y + h, x : x + w][pixels])) for c in group]
            best = int(np.argmax(votes))
            u, v = (float(q) for q in centroids[label])
            halo = _halo(labels, label, fading, x, y, w, h, side)
            out.append(_Blob(group[best], pixels, x, y, w, h, area, u, v, votes[best] / area, halo))
    return out


def _halo(labels: np.ndarray, label: int, fading: np.ndarray, x: int, y: int, w: int, h: int, side: int) -> float:
    """The share of a ring `side` pixels wide round the blob that is of its hues, fainter."""
    rows, cols = labels.shape
    x0, y0, x1, y1 = max(0, x - side), max(0, y - side), min(cols, x + w + side), min(rows, y + h + side)
    inside = (labels[y0:y1, x0:x1] == label).astype(np.uint8)
    ring = cv2.dilate(inside, np.ones((2 * side + 1, 2 * side + 1), np.uint8)) > inside
    total = np.count_nonzero(ring)
    return np.count_nonzero(ring & (fading[y0:y1, x0:x1] > 0)) / total if total else 0.0


def _block_shaped(blob: _Blob, camera: CameraSpec, scale: float) -> bool:
    """The shape checks a block passes: not a stripe, not ragged (fills in `solidity` and `round_fit`)."""
    if blob.y + blob.h <= horizon_row(camera):
        return False  # wholly above the horizon: nothing standing on the floor is (the camera is higher)
    at_side = blob.x == 0 or blob.x + blob.w >= camera.width
    if at_side and blob.w > blob.h and blob.y + blob.h < camera.height:
        return False  # cut by the side, wider than tall, above the bottom: a stripe going on out of view
        # (in a bottom corner it is near the robot, as a block is when the robot turns to it)
    if blob.w > 0.6 * camera.width:
        return False  # wider than a block is even at the gripper: a wall stripe, the floor, a platform
    small = max(blob.w, blob.h) < SMALL_PX * math.sqrt(scale)
    if blob.halo > (HALO_MAX_SMALL if small else HALO_MAX):
        return False  # its hue goes on round it, fainter: skin, wood, cloth, not paint
    if blob.w > 2.6 * blob.h:
        return False  # wider than two blocks side by side are: a stripe or tape
    if blob.area < 12:  # too small to judge its shape
        return True
    contours, _ = cv2.findContours(blob.mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=cv2.contourArea)
    (_, _), (a, b), _ = cv2.minAreaRect(contour)
    if max(a, b) > 4.5 * max(min(a, b), 1.0):
        return False  # long and thin at any angle: a stripe, tape or an edge
    hull = cv2.contourArea(cv2.convexHull(contour))
    blob.solidity = min(1.0, blob.area / max(hull, 1.0))
    if blob.solidity < 0.7:
        return False
    if len(contour) >= 5 and min(blob.w, blob.h) >= ROUND_MIN_PX * math.sqrt(scale):
        blob.round_fit = _ellipse_overlap(blob, contour)
    return True


def _ellipse_overlap(blob: _Blob, contour: np.ndarray) -> float:
    """Intersection over union of the blob and the ellipse fitted to its outline (1 for a disc)."""
    ellipse = cv2.fitEllipse(contour)
    if not all(math.isfinite(q) for q in (*ellipse[0], *ellipse[1])):
        return 0.0
    drawn = np.zeros(blob.mask.shape, np.uint8)
    cv2.ellipse(drawn, ellipse, 1, -1)
    inside = drawn > 0
    union = np.count_nonzero(inside | blob.mask)
    return np.count_nonzero(inside & blob.mask) / max(union, 1)


def _near(a: _Blob, b: _Blob, gap: int) -> bool:
    return a.x - gap < b.x + b.w and b.x - gap < a.x + a.w and a.y - gap < b.y + b.h and b.y - gap < a.y + a.h


def _inside(small: _Blob, big: _Blob) -> float:
    w = min(small.x + small.w, big.x + big.w) - max(small.x, big.x)
    h = min(small.y + small.h, big.y + big.h) - max(small.y, big.y)
    return max(w, 0) * max(h, 0) / (small.w * small.h)


SIDE_BY_SIDE = 1.5  # a cube's face seen at 45 degrees is 1.41 times as wide as tall; two side by side, 2
NECK = 0.9  # where two cubes touch, the blob is at most this share of their height, and 2 px less (tape has no neck)


def _side_by_side(blob: _Blob, rows: int) -> list[_Blob]:
    """A blob SIDE_BY_SIDE or more times as wide as tall, its whole height in view, with a neck in its
    middle half (a column lower than NECK of the height on both sides) is two blocks of one colour side
    by side: split it at the neck (a stack of one colour stays one blob, as does a stripe)."""
    if blob.y == 0 or blob.y + blob.h >= rows or blob.w < SIDE_BY_SIDE * blob.h:
        return [blob]
    heights = np.count_nonzero(blob.mask, axis=0)
    lo, hi = blob.w // 4, blob.w - blob.w // 4
    neck = lo + int(np.argmin(heights[lo:hi]))
    sides = min(heights[:neck].max(), heights[neck + 1 :].max())
    if heights[neck] > min(NECK * sides, sides - 2):
        return [blob]
    return [part for part in (_columns(blob, 0, neck), _columns(blob, neck + 1, blob.w)) if part is not None]


def _columns(blob: _Blob, x0: int, x1: int) -> _Blob | None:
    """The part of the blob in its columns x0 to x1, as a blob of its own."""
    mask = blob.mask[:, x0:x1]
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        return None
    y0, y1 = int(rows.min()), int(rows.max()) + 1
    u, v = blob.x + x0 + float(cols.mean()), blob.y + float(rows.mean())
    part = _Blob(
        blob.colour,
        mask[y0:y1],
        blob.x + x0,
        blob.y + y0,
        x1 - x0,
        y1 - y0,
        int(rows.size),
        u,
        v,
        blob.share,
        blob.halo,
    )
    part.solidity = blob.solidity
    return part


def _piece_of_stripe(blob: _Blob, background: list[_Blob], gap: int) -> bool:
    """Whether the blob is a piece of a stripe cut by something in front: beside a blob of its colour
    left out as background, wider than tall and three times as wide, within `gap` columns of it, its
    centre within the rows the stripe spans."""
    for stripe in background:
        if stripe.colour != blob.colour or stripe.w <= stripe.h or stripe.w < 3 * blob.w:
            continue
        apart = max(stripe.x - (blob.x + blob.w), blob.x - (stripe.x + stripe.w))
        if apart <= gap and stripe.y <= blob.v <= stripe.y + stripe.h:
            return True
    return False


def _without_fragments(blobs: list[_Blob], gap: int, small: int) -> list[_Blob]:
    """Leave out a blob mostly inside a bigger one of its colour (a piece of the same block), one
    under `small` pixels touching a far bigger blob of another colour (a colour fringe on its edge),
    and one within the outline of a far bigger blob of another colour (seen through its hole)."""
    kept = []
    for blob in blobs:
        part = any(o.colour == blob.colour and o.area > blob.area and _inside(blob, o) >= 0.5 for o in blobs)
        bigger = [o for o in blobs if o.colour != blob.colour and o.area >= 4 * blob.area]
        fringe = blob.area < small and any(_near(blob, o, gap) for o in bigger)
        through = any(_inside(blob, o) >= 0.8 for o in bigger)
        if not (part or fringe or through):
            kept.append(blob)
    return kept


HALO_MAX = 0.45  # painted blocks measured up to 0.38 on real frames; skin, wood and cloth 0.5-0.85
SMALL_PX = 12  # at 160x120: a blob this small shows little of its shape, so its colour must stand out more
HALO_MAX_SMALL = 0.2  # far blocks in renders stay under 0.12
ROUND_MIN_PX = 16  # at 160x120: smaller blobs are rounded by the blur whatever their shape, so not judged
ROUND_BALL = 0.94  # a blob this close to its ellipse is a ball: on real frames cubes reached 0.93, balls 0.95-0.98
ROUND_PAIR = 0.92  # two blobs of two colours, one on the other, this round: a marker's balls


def _disc_fill(blob: _Blob) -> bool:
    """Whether the blob fills its box as a disc does (pi/4); a blurred square, as round to the
    ellipse fit, fills more."""
    return abs(blob.area / (blob.w * blob.h) - math.pi / 4) <= 0.06


def _without_markers(blobs: list[_Blob]) -> list[_Blob]:
    """Leave out balls: round blobs, and stacked pairs of round-ish blobs of two colours."""
    dropped = {id(b) for b in blobs if b.round_fit >= ROUND_BALL and _disc_fill(b)}
    for low in blobs:
        for high in blobs:
            if low is high or low.colour == high.colour or min(low.round_fit, high.round_fit) < ROUND_PAIR:
                continue
            above = 0 <= low.y - (high.y + high.h) <= 0.3 * low.h
            aligned = abs(low.u - high.u) < 0.35 * max(low.w, high.w)
            if above and aligned and 0.6 < high.w / low.w < 1.7:
                dropped |= {id(low), id(high)}
    return [b for b in blobs if id(b) not in dropped]


FLAT_M = 0.02  # a blob whose pixels all stand lower than this (by depth) lies on the floor
MAX_WIDTH_M = 0.13  # two blocks side by side, and a margin
_DZ: dict[tuple, np.ndarray] = {}


def _ray_dz(camera: CameraSpec) -> np.ndarray:
    """Each pixel's ray's vertical component (per unit of the depth image's distance), cached."""
    key = (camera.width, camera.height, camera.hfov, camera.vfov, camera.pitch)
    if key not in _DZ:
        _DZ[key] = pixel_rays(camera).dz
    return _DZ[key]


DEPTH_RANGE_MARGIN = (1.15, 0.9)  # well inside the depth camera's range: a reading is to be expected


def _in_depth_range(z: float, camera: CameraSpec) -> bool:
    """Whether a surface at optical depth `z` lies well inside the depth camera's working range."""
    return camera.depth_min * DEPTH_RANGE_MARGIN[0] <= z <= camera.depth_max * DEPTH_RANGE_MARGIN[1]


def _measure(blob: _Blob, depth, camera: CameraSpec, vision: VisionSpec, c: float) -> BlockDetection | None:
    """Bearing and distances of one blob; None when it cannot be a block: narrower than a block at
    its floor contact's distance, unmeasured by depth where a block would be measured, or, where
    depth measures it, flat on the floor, wider than two blocks, or centred higher than a block can be."""
    rays = pixel_rays(camera, np.array([blob.u]), np.array([blob.v]))
    length = float(rays.length[0])
    horizontal = float(rays.horizontal[0])
    pixel_radius = math.sqrt(blob.area / math.pi)
    analytic = vision.block_radius / math.sin(min(c * pixel_radius, math.pi / 2))
    measured = None
    if depth is not None:
        window = (slice(blob.y, blob.y + blob.h), slice(blob.x, blob.x + blob.w))
        values = depth[window][blob.mask]
        valid = np.isfinite(values)
        if np.count_nonzero(valid) >= max(3, blob.area // 4):
            measured = float(np.median(values[valid])) * length
            heights = camera.z + values[valid] * _ray_dz(camera)[window][blob.mask][valid]
            if float(np.percentile(heights, 95)) < FLAT_M:
                return None  # flat on the floor: tape, paint, a board
            if blob.w * measured / camera.fx > MAX_WIDTH_M:
                return None  # wider than two blocks side by side: a poster, a bag, a stain
    ground = None
    bottom = blob.y + blob.h
    if bottom < camera.height - 1:  # the blob's lowest row is in the image: its floor contact
        low = pixel_rays(camera, np.array([blob.u]), np.array([bottom - 0.5]))
        if float(low.dz[0]) < -1e-6:
            ground_range = camera.z / -float(low.dz[0]) * float(low.horizontal[0]) + vision.block_radius
            ground = ground_range / horizontal * length  # as a line-of-sight distance to the centre
            expected_px = camera.fx * BLOCK_SIDE_M / max(ground, 1e-3)
            if blob.w < 0.4 * expected_px and blob.h < 0.4 * expected_px:
                return None  # far smaller than a block standing there
            if depth is not None and blob.w > 2.6 * expected_px:
                return None  # on the robot's own RGB-D camera: wider than two blocks standing there
            if depth is not None and measured is None and _in_depth_range(ground / length, camera):
                return None  # a block standing there would have a depth reading: this is nearer and higher
    fused = measured if measured is not None else ground if ground is not None else analytic
    if depth is not None and camera.z + fused / length * float(rays.dz[0]) > vision.max_block_height:
        return None  # centred higher than a block can be: a marker ball
    return BlockDetection(
        blob.colour,
        blob.u,
        blob.v,
        blob.area,
        float(rays.bearing[0]),
        analytic,
        measured,
        ground,
        fused,
        fused / length * horizontal,
        (blob.x, blob.y, blob.x + blob.w, blob.y + blob.h),
        round(blob.share * blob.solidity, 3),
    )
