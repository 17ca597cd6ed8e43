"""Real camera frames with boxes noted by eye (`truth.json`, see the real-frames README), and how
well a block detector does on them: precision, recall, colour confusion and empty frames."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ..common.errors import UserError
from ..common.yamlsrc import read_text

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels


@dataclass(frozen=True)
class TruthObject:
    colours: frozenset[str]  # "red|orange" in the file: either answer is right
    kind: str  # block or ball
    box: Box  # fractions of the width and height


@dataclass(frozen=True)
class LabelledFrame:
    path: Path
    objects: tuple[TruthObject, ...]


@dataclass(frozen=True)
class Found:
    """One detection as the scorer sees it: its colour and box in the scored image's pixels."""

    colour: str
    box: Box


@dataclass
class Score:
    """Counts over a set of frames; a ratio with nothing to count is 1."""

    tp: int = 0
    fp: int = 0
    fn: int = 0
    empty: int = 0
    empty_clean: int = 0
    red_orange_swaps: int = 0
    red_orange_total: int = 0
    by_colour: dict[str, list[int]] = field(default_factory=dict)  # colour -> [tp, fp, fn]

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else 1.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 1.0

    def add(self, other: Score) -> None:
        for name in ("tp", "fp", "fn", "empty", "empty_clean", "red_orange_swaps", "red_orange_total"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        for colour, counts in other.by_colour.items():
            mine = self.by_colour.setdefault(colour, [0, 0, 0])
            for i in range(3):
                mine[i] += counts[i]

    def summary(self) -> dict:
        return {
            "precision": round(self.precision, 3),
            "recall": round(self.recall, 3),
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "empty_frames_clean": f"{self.empty_clean}/{self.empty}",
            "red_orange_confusion": round(self.red_orange_swaps / max(self.red_orange_total, 1), 3),
            "by_colour": {c: dict(zip(("tp", "fp", "fn"), v, strict=True)) for c, v in sorted(self.by_colour.items())},
        }


def load_truth(path: Path) -> list[LabelledFrame]:
    """The frames of a `truth.json` (paths beside it), in file order; a clear error on a bad file."""
    try:
        data = json.loads(read_text(path, str(path)))
        frames = []
        for name, entry in data.items():
            objects = tuple(
                TruthObject(frozenset(str(o["colour"]).split("|")), str(o.get("kind", "block")), tuple(o["box"]))
                for o in entry.get("objects", [])
            )
            frames.append(LabelledFrame(path.parent / name, objects))
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise UserError.single(str(path), "bad-truth", f"cannot read the frames' truth: {exc}") from None
    return frames


def _overlap(a: Box, b: Box) -> float:
    """Intersection over the smaller box's area."""
    w = min(a[2], b[2]) - max(a[0], b[0])
    h = min(a[3], b[3]) - max(a[1], b[1])
    if w <= 0 or h <= 0:
        return 0.0
    smaller = min((a[2] - a[0]) * (a[3] - a[1]), (b[2] - b[0]) * (b[3] - b[1]))
    return w * h / max(smaller, 1e-9)


def score_frame(
    objects: Sequence[TruthObject], found: Sequence[Found], width: int, height: int, min_px: float
) -> Score:
    """Match detections to the truth: a detection is right when its box and a block's overlap by half
    of the smaller one and the colours agree. A second detection on the same block, one on a ball or
    on nothing is false; a block narrower than `min_px` need not be found (and finding it is no error)."""
    score = Score()
    boxes = [(o, (o.box[0] * width, o.box[1] * height, o.box[2] * width, o.box[3] * height)) for o in objects]
    matched: set[int] = set()
    for det in found:
        best, best_k = 0.0, None
        for k, (obj, box) in enumerate(boxes):
            overlap = _overlap(det.box, box)
            if overlap >= 0.5 and obj.kind == "block" and det.colour in obj.colours and overlap > best:
                best, best_k = overlap, k
        tally = score.by_colour.setdefault(det.colour, [0, 0, 0])
        if best_k is not None and best_k not in matched:
            matched.add(best_k)
            score.tp += 1
            tally[0] += 1
        elif best_k is not None and boxes[best_k][1][2] - boxes[best_k][1][0] < min_px:
            pass  # a second look at a block too small to count
        else:
            score.fp += 1
            tally[1] += 1
    for k, (obj, box) in enumerate(boxes):
        if obj.kind != "block":
            continue
        if obj.colours & {"red", "orange"}:
            score.red_orange_total += 1
            wrong = {"red", "orange"} - obj.colours
            if k not in matched and any(d.colour in wrong and _overlap(d.box, box) >= 0.5 for d in found):
                score.red_orange_swaps += 1
        if k in matched:
            continue
        if box[2] - box[0] >= min_px:
            score.fn += 1
            score.by_colour.setdefault(sorted(obj.colours)[0], [0, 0, 0])[2] += 1
    if not objects:
        score.empty = 1
        score.empty_clean = int(not found)
    return score


def read_frame(path: Path, width: int, height: int) -> np.ndarray:
    """An image file as the camera path gives it: RGB, resized to the camera's size (INTER_AREA)."""
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
    if bgr is None:
        raise UserError.single(str(path), "bad-image", "not an image OpenCV can read (PNG, JPEG, BMP, ...)")
    return camera_frame(bgr, width, height)


def camera_frame(bgr: np.ndarray, width: int, height: int) -> np.ndarray:
    """A BGR image as the camera path gives it: RGB at the camera's size (INTER_AREA)."""
    if bgr.shape[1] != width or bgr.shape[0] != height:
        bgr = cv2.resize(bgr, (width, height), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def score_frames(
    frames: Sequence[LabelledFrame],
    detect: Callable[[np.ndarray], Sequence[Found]],
    width: int,
    height: int,
    min_px: float = 8.0,
) -> Score:
    """The detector's score over `frames`, each read as the camera path would (see `read_frame`)."""
    total = Score()
    for frame in frames:
        rgb = read_frame(frame.path, width, height)
        total.add(score_frame(frame.objects, detect(rgb), width, height, min_px))
    return total
