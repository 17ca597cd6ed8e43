"""`shelterbot trace export`: the viewer's map view as a GIF or MP4, for reports.

Frames are drawn with OpenCV from the same streams the HTML page reads (`viewer.view_data`); GIFs
are written by Pillow, MP4s by OpenCV's video writer."""

from __future__ import annotations

import bisect
import math
from pathlib import Path

import cv2
import numpy as np

from ..engine.trace import TraceData
from .viewer import view_data


def _bgr(hex_colour: str) -> tuple[int, int, int]:
    h = hex_colour.lstrip("#")
    r, g, b = (int(h[i : i + 2], 16) for i in (0, 2, 4))
    return b, g, r


LABEL_BAND_PX = 20


class _Streams:
    def __init__(self, view: dict):
        self.view = view
        self._times = {k: [r[0] for r in view[k]] for k in ("truth", "estimate", "particles", "paths", "blocks")}

    def at(self, name: str, t: float) -> list | None:
        i = bisect.bisect_right(self._times[name], t + 1e-9) - 1
        return self.view[name][i] if i >= 0 else None


def draw_frame(view: dict, streams: _Streams, t: float, width: int) -> np.ndarray:
    """One frame at time t (BGR): the time in a band on top, the map under it."""
    x0, y0, x1, y1 = view["bounds"]
    margin = 0.15
    k = width / (x1 - x0 + 2 * margin)
    height = round((y1 - y0 + 2 * margin) * k)
    img = np.full((height, width, 3), 250, np.uint8)

    def p(x: float, y: float) -> tuple[int, int]:
        return round((x - x0 + margin) * k), round(height - (y - y0 + margin) * k)

    for sx, sy in view["arena"]["sites"]:
        cv2.circle(img, p(sx, sy), int(0.3 * k), (200, 235, 200), -1, cv2.LINE_AA)
    for segs, colour in ((view["arena"]["prior"], (56, 50, 38)), (view["arena"]["hidden"], (26, 90, 217))):
        for ax, ay, bx, by in segs:
            cv2.line(img, p(ax, ay), p(bx, by), colour, 2, cv2.LINE_AA)
    blocks = streams.at("blocks", t)
    for kind, colour, bx, by, _th, height_blocks in blocks[1] if blocks else []:
        h = max(2, int(0.025 * k))
        cx, cy = p(bx, by)
        cv2.rectangle(img, (cx - h, cy - h), (cx + h, cy + h), _bgr(colour), -1)
        if kind == "stack":
            cv2.rectangle(img, (cx - h, cy - h), (cx + h, cy + h), (0, 0, 0), 1)
            cv2.putText(img, str(height_blocks), (cx + h + 2, cy - h), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    parts = streams.at("particles", t)
    if parts:
        flat = parts[1]
        for i in range(0, len(flat) - 1, 2):
            cv2.circle(img, p(flat[i], flat[i + 1]), 1, (245, 165, 66), -1)
    path = streams.at("paths", t)
    if path and len(path[3]) > 1:
        pts = np.array([p(x, y) for x, y in path[3]], np.int32)
        cv2.polylines(img, [pts], False, (170, 36, 142) if path[1] else (62, 54, 217), 2, cv2.LINE_AA)
    side = view["robot"]["footprint_side"] / 2
    for name, colour in (("truth", (17, 17, 17)), ("estimate", (229, 136, 30))):
        pose = streams.at(name, t)
        if not pose or pose[1] is None:
            continue
        _, x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        square = ((side, side), (-side, side), (-side, -side), (side, -side))
        corners = [(x + c * a - s * b, y + s * a + c * b) for a, b in square]
        cv2.polylines(img, [np.array([p(*q) for q in corners], np.int32)], True, colour, 2, cv2.LINE_AA)
        cv2.line(img, p(x, y), p(x + 1.3 * side * c, y + 1.3 * side * s), colour, 2, cv2.LINE_AA)
    band = np.full((LABEL_BAND_PX, width, 3), 250, np.uint8)  # the time goes above the map, clear of its walls
    cv2.putText(band, f"{t:6.1f} s", (6, LABEL_BAND_PX - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([band, img])


def export_animation(data: TraceData, out: Path, fps: int = 10, speed: float = 10.0, width: int = 480) -> int:
    """Write the animation; return the number of frames."""
    view = view_data(data)
    streams = _Streams(view)
    end = view["meta"]["duration_s"] or 0.0
    step = speed / fps
    times = [i * step for i in range(int(end / step) + 1)] or [0.0]
    frames = [draw_frame(view, streams, t, width) for t in times]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".part" + out.suffix)
    if out.suffix.lower() == ".gif":
        from PIL import Image

        images = [Image.fromarray(cv2.cvtColor(f, cv2.COLOR_BGR2RGB)).quantize(colors=64) for f in frames]
        images[0].save(tmp, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    else:
        h, w = frames[0].shape[:2]
        writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), fps, (w, h))
        if not writer.isOpened():
            raise RuntimeError("OpenCV cannot write MP4 here; export a .gif instead")
        try:
            for f in frames:
                writer.write(f)
        finally:
            writer.release()
    tmp.replace(out)
    return len(frames)
