"""Camera backends for the real robot (`shelterbot run --hal serial:... --camera SPEC`).

- `opencv:0` (a device index), `opencv:clip.mp4` (a video file) or `opencv:http://host/stream`
  (an MJPEG stream, such as the board emulator's `--camera-port`): OpenCV's `VideoCapture`. RGB only,
  so vision falls back on the analytic distance from the block's size in the image.
- `openni2`: the Xtion's RGB-D through the `primesense` package, when it is installed (optional:
  `pip install primesense`, and the OpenNI2 runtime).
- `trace:run.mcap`: the frames of a recorded run (`/camera/image`), played by the HAL clock.

A live camera is read by a grabber thread that keeps only the newest frame, so a slow tick never
gets a stale frame from the capture buffer; `read()` returns None when no new frame came since the
last read (a dropped frame, as the interface says).
"""

from __future__ import annotations

import bisect
import threading
import time
from typing import Any

import cv2
import numpy as np

from ..common.errors import UserError
from .interfaces import CameraFrame
from .profiles import CameraSpec, RobotProfile
from .recording import decode_jpeg_image


class _Clocked:
    clock: Any = None

    def now(self) -> float:
        return self.clock.now() if self.clock is not None else time.monotonic()


class OpenCVCamera(_Clocked):
    def __init__(self, source: str, spec: CameraSpec, live: bool | None = None):
        self.spec = spec
        self.source = source
        target: int | str = int(source) if source.isdigit() else source
        self.capture = cv2.VideoCapture(target)
        if not self.capture.isOpened():
            raise UserError.single(
                source, "no-camera", f"OpenCV cannot open the camera '{source}'", "give a device index, file or URL"
            )
        # a file is read frame by frame, one per read; a device or stream live, newest frame only
        self.live = live if live is not None else (isinstance(target, int) or "://" in source)
        self.seq = 0
        self._latest: np.ndarray | None = None
        self._fresh = False
        self._lock = threading.Lock()
        self._closing = False
        self._thread = None
        if self.live:
            self._thread = threading.Thread(target=self._grab, name="camera-grabber", daemon=True)
            self._thread.start()

    def _grab(self) -> None:
        while not self._closing:
            ok, bgr = self.capture.read()
            if not ok:
                time.sleep(0.02)
                continue
            with self._lock:
                self._latest, self._fresh = bgr, True

    def _frame(self, bgr: np.ndarray) -> CameraFrame:
        if bgr.shape[1] != self.spec.width or bgr.shape[0] != self.spec.height:
            bgr = cv2.resize(bgr, (self.spec.width, self.spec.height), interpolation=cv2.INTER_AREA)
        self.seq += 1
        return CameraFrame(self.now(), self.seq, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), None, self.spec)

    def read(self) -> CameraFrame | None:
        if not self.live:
            ok, bgr = self.capture.read()
            return self._frame(bgr) if ok else None
        with self._lock:
            bgr, fresh = self._latest, self._fresh
            self._fresh = False
        return self._frame(bgr) if fresh and bgr is not None else None

    def close(self) -> None:
        self._closing = True
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self.capture.release()


class OpenNI2Camera(_Clocked):
    """The Xtion through OpenNI2 (`primesense`): RGB and registered depth in metres."""

    def __init__(self, spec: CameraSpec):
        try:
            from primesense import openni2
        except ImportError:
            raise UserError.single(
                "--camera",
                "no-openni2",
                "the openni2 camera needs the primesense package",
                "pip install primesense, and install the OpenNI2 runtime for the Xtion",
            ) from None
        openni2.initialize()
        self._openni2 = openni2
        self.device = openni2.Device.open_any()
        self.device.set_image_registration_mode(openni2.IMAGE_REGISTRATION_DEPTH_TO_COLOR)
        self.color = self.device.create_color_stream()
        self.depth = self.device.create_depth_stream()
        self.color.start()
        self.depth.start()
        self.spec = spec
        self.seq = 0

    def read(self) -> CameraFrame | None:
        c = self.color.read_frame()
        d = self.depth.read_frame()
        rgb = np.frombuffer(c.get_buffer_as_uint8(), np.uint8).reshape(c.height, c.width, 3)
        depth = np.frombuffer(d.get_buffer_as_uint16(), np.uint16).reshape(d.height, d.width).astype(np.float32) / 1000
        depth[depth == 0] = np.nan
        size = (self.spec.width, self.spec.height)
        rgb = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
        depth = cv2.resize(depth, size, interpolation=cv2.INTER_NEAREST)
        self.seq += 1
        return CameraFrame(self.now(), self.seq, rgb, depth, self.spec)

    def close(self) -> None:
        self.color.stop()
        self.depth.stop()
        self._openni2.unload()


class TraceCamera(_Clocked):
    """The frames of a recorded run, each returned once when the HAL clock passes its time."""

    def __init__(self, path: str, spec: CameraSpec):
        from ..engine.trace import read_trace

        data = read_trace(path)
        self.frames = [(t, m) for t, m in data.topic("/camera/image") if m.get("format") == "jpeg"]
        if not self.frames:
            raise UserError.single(path, "no-frames", "this trace holds no camera frames (/camera/image)")
        self.times = [t for t, _ in self.frames]
        self.spec = spec
        self.seq = 0
        self._last = -1

    def read(self) -> CameraFrame | None:
        i = bisect.bisect_right(self.times, self.now() + 1e-9) - 1
        if i < 0 or i == self._last:
            return None
        self._last = i
        self.seq += 1
        return CameraFrame(self.now(), self.seq, decode_jpeg_image(self.frames[i][1]), None, self.spec)


def open_camera(spec_text: str, profile: RobotProfile) -> Any:
    """The camera named by `--camera`."""
    if profile.camera is None:
        raise UserError.single("--camera", "no-camera", f"robot profile {profile.name} has no camera")
    kind, _, rest = spec_text.partition(":")
    if kind == "opencv" and rest:
        return OpenCVCamera(rest, profile.camera)
    if kind == "openni2":
        return OpenNI2Camera(profile.camera)
    if kind == "trace" and rest:
        return TraceCamera(rest, profile.camera)
    raise UserError.single(
        "--camera",
        "bad-camera",
        f"unknown camera '{spec_text}'",
        "write opencv:0, opencv:FILE, opencv:http://HOST:PORT/, openni2 or trace:RUN.mcap",
    )
