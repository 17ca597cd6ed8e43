"""Vision calibration: HSV thresholds per colour (`vision.colours`) from labelled frames, checked on
frames it was not fitted on (k-fold), and refused when they would take in the background.

Labels are either masks (`NAME.png` with `NAME.COLOUR.png`, white on the block, COLOUR one of the
profile's colours; any other dotted name is a frame) or boxes (a `truth.json` in the folder, the
real-frames format: see docs/perception.md). Frames are used at the camera's size, as the robot sees
them. The live tuner sets one colour's thresholds with OpenCV trackbars where a display exists.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..behaviours.skills.block_detection import hsv_image
from ..common.errors import UserError
from ..hal.profiles import RobotProfile, VisionSpec
from .vision_truth import Found, Score, TruthObject, load_truth, read_frame, score_frame

Say = Callable[[str], None]
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp")
MIN_VALUE = 30  # darker pixels have no hue to speak of
MAX_BACKGROUND = 0.005  # the share of background pixels a colour's thresholds may take in
MIN_KEPT = 0.85  # the share of a colour's block pixels its thresholds must keep while tightened


@dataclass
class Sample:
    """One labelled frame at the camera's size: its blocks as masks or as boxes (both in pixels)."""

    name: str
    rgb: np.ndarray
    masks: dict[str, np.ndarray] = field(default_factory=dict)  # colour -> bool image
    objects: tuple[TruthObject, ...] = ()  # boxes as fractions, from truth.json or from the masks


def hsv_ranges(hsv_pixels: np.ndarray, margin: tuple[int, int, int] = (3, 25, 25)) -> list[list[list[int]]]:
    """Threshold ranges that hold the given HSV pixels: hue from the 2nd to the 98th percentile and
    saturation and value from the 2nd up, widened by `margin` (value at least `MIN_VALUE`, where hue
    is still measured); red's hues wrap round 180, so a hue set that straddles it gives two ranges."""
    h, s, v = (hsv_pixels[:, i].astype(float) for i in range(3))
    low_s = int(np.clip(np.percentile(s, 2) - margin[1], 0, 255))
    low_v = int(np.clip(np.percentile(v, 2) - margin[2], MIN_VALUE, 255))
    high_s = high_v = 255  # more saturated or brighter is never less of the colour
    wrapped = np.mean((h < 30) | (h > 150)) > 0.9 and np.mean(h > 150) > 0.02 and np.mean(h < 30) > 0.02
    if wrapped:
        lows, highs = h[h < 90], h[h >= 90]
        top = int(min(np.percentile(lows, 98) + margin[0], 179))
        bottom = int(max(np.percentile(highs, 2) - margin[0], 0))
        return [[[0, low_s, low_v], [top, high_s, high_v]], [[bottom, low_s, low_v], [180, high_s, high_v]]]
    low_h = int(np.percentile(h, 2) - margin[0])
    high_h = int(np.ceil(np.percentile(h, 98) + margin[0]))
    if high_h > 180:  # the margin goes past 180: hue wraps round to 0
        return [[[0, low_s, low_v], [high_h - 180, high_s, high_v]], [[low_h, low_s, low_v], [180, high_s, high_v]]]
    if low_h < 0:
        return [[[0, low_s, low_v], [high_h, high_s, high_v]], [[180 + low_h, low_s, low_v], [180, high_s, high_v]]]
    return [[[low_h, low_s, low_v], [high_h, high_s, high_v]]]


def load_samples(folder: Path, profile: RobotProfile) -> list[Sample]:
    """The labelled frames of `folder`: boxes from its truth.json, else frames with masks."""
    camera = profile.camera
    if not folder.is_dir():
        raise UserError.single(str(folder), "no-samples", "--images needs a folder of frames")
    truth = folder / "truth.json"
    if truth.is_file():
        frames = load_truth(truth)
        return [Sample(f.path.name, read_frame(f.path, camera.width, camera.height), {}, f.objects) for f in frames]
    colours = set(profile.vision.colours)
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    stems = {p.stem: p for p in files}
    samples = []
    for image in files:
        base, _, colour = image.stem.rpartition(".")
        if colour in colours and base in stems:
            continue  # a mask of the frame `base`
        masks = {}
        for mask_file in files:
            mbase, _, mcolour = mask_file.stem.rpartition(".")
            if mbase == image.stem and mcolour in colours:
                mask = cv2.imread(str(mask_file), cv2.IMREAD_GRAYSCALE)
                if mask is None:
                    raise UserError.single(str(mask_file), "bad-image", "not an image OpenCV can read")
                mask = cv2.resize(mask, (camera.width, camera.height), interpolation=cv2.INTER_NEAREST)
                masks[mcolour] = mask > 127
        if masks:
            rgb = read_frame(image, camera.width, camera.height)
            samples.append(Sample(image.name, rgb, masks, _mask_objects(masks, camera.width, camera.height)))
    if not samples:
        raise UserError.single(
            str(folder),
            "no-samples",
            "no frame with masks here",
            "put NAME.png and NAME.COLOUR.png (white on the block), or a truth.json with boxes",
        )
    return samples


def _mask_objects(masks: dict[str, np.ndarray], width: int, height: int) -> tuple[TruthObject, ...]:
    """A box per connected region of each mask (regions under 20 pixels are left out)."""
    objects = []
    for colour, mask in masks.items():
        count, _, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
        for k in range(1, count):
            x, y, w, h, area = (int(q) for q in stats[k])
            if area >= 20:
                box = (x / width, y / height, (x + w) / width, (y + h) / height)
                objects.append(TruthObject(frozenset({colour}), "block", box))
    return tuple(objects)


def _labelled_pixels(sample: Sample, hsv: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Per colour, the HSV pixels of its blocks; and the background's (away from every block)."""
    height, width = hsv.shape[:2]
    blocks: dict[str, list[np.ndarray]] = {}
    anywhere = np.zeros((height, width), bool)
    for colour, mask in sample.masks.items():
        inner = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # edges blur into the floor
        blocks.setdefault(colour, []).append(hsv[inner if inner.any() else mask])
        anywhere |= mask
    if not sample.masks:
        for obj in sample.objects:
            x0, y0, x1, y1 = obj.box[0] * width, obj.box[1] * height, obj.box[2] * width, obj.box[3] * height
            anywhere[int(y0) : int(np.ceil(y1)), int(x0) : int(np.ceil(x1))] = True
            if obj.kind != "block" or len(obj.colours) != 1:
                continue
            pixels = _box_paint(hsv, x0, y0, x1, y1)
            if len(pixels):
                blocks.setdefault(next(iter(obj.colours)), []).append(pixels)
    away = cv2.dilate(anywhere.astype(np.uint8), np.ones((7, 7), np.uint8)) == 0
    return {c: np.concatenate(p) for c, p in blocks.items()}, hsv[away]


def _box_paint(hsv: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """The block's own pixels in a box noted by eye: the inner 70%, colourful, near its main hue."""
    dx, dy = 0.15 * (x1 - x0), 0.15 * (y1 - y0)
    inner = hsv[int(y0 + dy) : int(np.ceil(y1 - dy)), int(x0 + dx) : int(np.ceil(x1 - dx))].reshape(-1, 3)
    colourful = inner[(inner[:, 1] >= 50) & (inner[:, 2] >= 30)]
    if len(colourful) < 5:
        return colourful[:0]
    hues = colourful[:, 0].astype(int)
    counts = np.bincount(hues, minlength=181)[:180]
    smooth = np.convolve(np.concatenate([counts[-6:], counts, counts[:6]]), np.ones(13), "valid")
    main = int(np.argmax(smooth))
    near = np.minimum(np.abs(hues - main), 180 - np.abs(hues - main)) <= 12
    return colourful[near]


def _inside(pixels: np.ndarray, ranges: list) -> np.ndarray:
    hit = np.zeros(len(pixels), bool)
    for low, high in ranges:
        hit |= np.all((pixels >= np.array(low)) & (pixels <= np.array(high)), axis=1)
    return hit


def fit_vision(
    samples: list[Sample], vision: VisionSpec, say: Say | None = None, profile: RobotProfile | None = None
) -> VisionSpec:
    """Thresholds for every colour the samples label, tightened (saturation floor up) until they take
    in at most `MAX_BACKGROUND` of the background (a colour that cannot be is refused); then, given
    the `profile`, each floor raised to where detection on the samples is best."""
    block_px: dict[str, list[np.ndarray]] = {}
    background = []
    for sample in samples:
        blocks, away = _labelled_pixels(sample, hsv_image(sample.rgb, vision))
        for colour, pixels in blocks.items():
            block_px.setdefault(colour, []).append(pixels)
        background.append(away)
    floor = np.concatenate(background) if background else np.zeros((0, 3), np.uint8)
    colours = {c: [list(map(list, r)) for r in ranges] for c, ranges in vision.colours.items()}
    for colour, chunks in sorted(block_px.items()):
        pixels = np.concatenate(chunks)
        if len(pixels) < 20:
            continue
        ranges = hsv_ranges(pixels)
        while True:
            taken = float(np.mean(_inside(floor, ranges))) if len(floor) else 0.0
            kept = float(np.mean(_inside(pixels, ranges)))
            if taken <= MAX_BACKGROUND:
                break
            tighter = [[[lo[0], min(lo[1] + 5, 255), lo[2]], hi] for lo, hi in ranges]
            if float(np.mean(_inside(pixels, tighter))) < MIN_KEPT:
                raise UserError.single(
                    "calibrate vision",
                    "takes-background",
                    f"the thresholds for {colour} take in {taken:.1%} of the background (the floor, the walls)"
                    f" while keeping {kept:.0%} of the blocks' pixels",
                    "label more frames of that colour, or masks that hold only the block",
                )
            ranges = tighter
        colours[colour] = ranges
        if say is not None:
            say(f"  {colour}: {ranges}  keeps {kept:.0%} of its blocks' pixels, {taken:.2%} of the background")
    fitted = VisionSpec.model_validate({**vision.model_dump(), "colours": colours})
    if profile is not None and any(s.objects for s in samples):
        for colour in sorted(c for c in block_px if c in colours):
            fitted = _best_floor(samples, profile, fitted, colour, say)
    return fitted


def _with_floor(vision: VisionSpec, colour: str, floor: int) -> VisionSpec:
    ranges = [[[lo[0], floor, lo[2]], hi] for lo, hi in vision.colours[colour]]
    return VisionSpec.model_validate({**vision.model_dump(), "colours": {**vision.colours, colour: ranges}})


def _best_floor(samples: list[Sample], profile: RobotProfile, vision: VisionSpec, colour: str, say: Say | None):
    """The saturation floor for `colour`, from the fitted one up, that detects the samples' blocks
    best (F1 of precision and recall; the lowest of equals)."""
    start = int(vision.colours[colour][0][0][1])
    best, best_f1 = vision, -1.0
    for floor in range(start, min(start + 61, 255), 10):
        candidate = _with_floor(vision, colour, floor)
        score = score_samples(samples, profile, candidate)
        f1 = 2 * score.precision * score.recall / max(score.precision + score.recall, 1e-9)
        if f1 > best_f1 + 1e-9:
            best, best_f1 = candidate, f1
    if say is not None and best is not vision:
        say(f"  {colour}: saturation from {best.colours[colour][0][0][1]}, where detection on these frames is best")
    return best


def score_samples(samples: list[Sample], profile: RobotProfile, vision: VisionSpec, min_px: float = 8.0) -> Score:
    """The detector's precision and recall with `vision` on the samples' boxes."""
    from ..behaviours.skills.block_detection import detect_blocks

    camera = profile.camera
    total = Score()
    for sample in samples:
        found = [Found(d.colour, d.box) for d in detect_blocks(sample.rgb, None, camera, vision)]
        total.add(score_frame(sample.objects, found, camera.width, camera.height, min_px))
    return total


def held_out(samples: list[Sample], profile: RobotProfile, folds: int) -> Score:
    """k-fold: each sample scored by thresholds fitted on the others' folds."""
    total = Score()
    for k in range(folds):
        train = [s for i, s in enumerate(samples) if i % folds != k]
        test = [s for i, s in enumerate(samples) if i % folds == k]
        try:
            vision = fit_vision(train, profile.vision, profile=profile)
        except UserError:
            vision = profile.vision  # this fold's frames cannot be fitted: score what the robot has
        total.add(score_samples(test, profile, vision))
    return total


def calibrate_vision_from_samples(
    profile: RobotProfile, samples: list[Sample], say: Say, folds: int = 5
) -> RobotProfile:
    """Fit the thresholds on every sample, report held-out precision and recall against the
    profile's own, and return the profile with them."""
    before = score_samples(samples, profile, profile.vision)
    vision = fit_vision(samples, profile.vision, say, profile)
    say(f"before: precision {before.precision:.2f}, recall {before.recall:.2f} on {len(samples)} frames")
    k = min(folds, len(samples))
    if k >= 2:
        after = held_out(samples, profile, k)
        say(
            f"after, {k}-fold held out: precision {after.precision:.2f}, recall {after.recall:.2f}"
            f" (each frame scored by thresholds fitted without it)"
        )
    else:
        say("one frame only: no held-out figures (label more frames to check the fit)")
    return profile.model_copy(update={"vision": vision})


def live_vision_tuner(profile: RobotProfile, camera: Any, colour: str, say: Say) -> RobotProfile:
    """Trackbars over the live camera (needs a display): the mask updates as the thresholds move;
    Enter keeps them, Esc leaves the profile as it was."""
    window = f"shelterbot vision: {colour}"
    try:
        cv2.namedWindow(window)
    except cv2.error:
        raise UserError.single(
            "calibrate", "no-display", "the live tuner needs a display", "use --images FOLDER instead"
        ) from None
    (low, high), *_ = profile.vision.colours.get(colour, [[[0, 100, 50], [180, 255, 255]]])
    for i, name in enumerate("HSV"):
        top = 180 if name == "H" else 255
        cv2.createTrackbar(f"{name} low", window, low[i], top, lambda _v: None)
        cv2.createTrackbar(f"{name} high", window, high[i], top, lambda _v: None)
    result = None
    while result is None:
        frame = camera.read()
        if frame is not None:
            lo = [cv2.getTrackbarPos(f"{n} low", window) for n in "HSV"]
            hi = [cv2.getTrackbarPos(f"{n} high", window) for n in "HSV"]
            hsv = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2HSV)
            mask = cv2.inRange(hsv, np.array(lo, np.uint8), np.array(hi, np.uint8))
            view = np.hstack([cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR), cv2.cvtColor(mask, cv2.COLOR_GRAY2BGR)])
            cv2.imshow(window, view)
        key = cv2.waitKey(30) & 0xFF
        if key in (13, 10):
            result = [[lo, hi]]
        elif key == 27:
            cv2.destroyWindow(window)
            return profile
    cv2.destroyWindow(window)
    colours = {**profile.vision.colours, colour: result}
    say(f"  {colour}: {result}")
    vision = VisionSpec.model_validate({**profile.vision.model_dump(), "colours": colours})
    return profile.model_copy(update={"vision": vision})
