"""Record what a HAL's devices read and were told, into the run's trace, whatever the backend.

The viewer draws sonar rays and camera frames from these channels, and a replay backend plays them
back: every reading is recorded when a skill reads it (readings carry the HAL clock's time), every
actuator command when it is sent. Camera frames go in as JPEG (`foxglove.CompressedImage`), at most
one per `camera_period_s` so a ten-minute round stays small; a depth frame beside it is not kept.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import cv2
import numpy as np
from foxglove.channels import CompressedImageChannel
from foxglove.messages import CompressedImage

from ..common.messages import stamp
from ..common.trace_messages import CameraFrame as CameraFrameMessage
from ..common.trace_messages import CameraRead, Command, Value
from .base import Hal

# device name -> the methods whose calls are commands (recorded with their arguments)
_COMMANDS = {
    "drive": ("set_pwm", "set_velocity", "stop"),
    "arm": ("command", "stop"),
    "hopper": ("set_flipper", "set_door"),
    "channel": ("set_rear_wall",),
}


def jpeg_image(t: float, rgb: np.ndarray, quality: int = 70, frame_id: str = "camera") -> CompressedImage:
    """A `foxglove.CompressedImage` message of an RGB frame, as JPEG."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("the frame could not be encoded as JPEG")
    return CompressedImage(timestamp=stamp(t), frame_id=frame_id, format="jpeg", data=buf.tobytes())


def decode_jpeg_image(message: dict[str, Any]) -> np.ndarray:
    """The RGB frame of a `foxglove.CompressedImage` message read back from a trace (data base64)."""
    import base64

    bgr = cv2.imdecode(np.frombuffer(base64.b64decode(message["data"]), np.uint8), cv2.IMREAD_COLOR)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def lossless_frame(frame: Any) -> CameraFrameMessage:
    """A camera frame exactly: RGB as PNG, depth as its float32 metres (little-endian), base64."""
    import base64

    ok, rgb = cv2.imencode(".png", cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError("the frame could not be encoded as PNG")
    out = CameraFrameMessage(t=frame.t, seq=frame.seq, rgb_png=base64.b64encode(rgb).decode(), depth_f32=None)
    if frame.depth is not None:
        depth = np.ascontiguousarray(frame.depth, dtype="<f4")
        out = CameraFrameMessage(
            t=frame.t,
            seq=frame.seq,
            rgb_png=out.rgb_png,
            depth_f32=base64.b64encode(depth.tobytes()).decode(),
            shape=list(depth.shape),
        )
    return out


def decode_lossless_frame(message: dict[str, Any]) -> tuple[np.ndarray, np.ndarray | None]:
    import base64

    bgr = cv2.imdecode(np.frombuffer(base64.b64decode(message["rgb_png"]), np.uint8), cv2.IMREAD_COLOR)
    depth = None
    if message.get("depth_f32"):
        raw = np.frombuffer(base64.b64decode(message["depth_f32"]), dtype="<f4")
        depth = raw.reshape(message["shape"]).astype(np.float32)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), depth


class HalRecorder:
    """Wraps a HAL's devices so that their readings and commands are written to `trace`."""

    def __init__(
        self, hal: Hal, trace: Any, profile: Any = None, camera_period_s: float = 1.0, every_frame: bool = False
    ):
        self.hal = hal
        self.trace = trace
        self.camera_period_s = camera_period_s
        self.every_frame = every_frame  # lossless, with depth, on /camera/frames: what replay needs
        self._last_frame_t = -math.inf
        self._channels: dict[str, Any] = {}
        if profile is not None:  # the figures a viewer needs to draw the robot and its sonar rays
            self._channel("/robot/profile", type(profile)).write(hal.clock.now(), profile.model_dump(mode="json"))
        for name, device in hal.devices.items():
            self._wrap(name, device)

    def _channel(self, topic: str, model: type) -> Any:
        ch = self._channels.get(topic)
        if ch is None:
            ch = self._channels[topic] = self.trace.channel(topic, model)
        return ch

    def _wrap(self, name: str, device: Any) -> None:
        read = getattr(device, "read", None)
        if callable(read):
            recorder = self._record_frame if name == "camera" else functools.partial(self._record_reading, name)

            @functools.wraps(read)
            def recorded_read(*args: Any, _read=read, _record=recorder, **kwargs: Any) -> Any:
                value = _read(*args, **kwargs)
                _record(value)
                return value

            device.read = recorded_read
        for method in _COMMANDS.get(name, ()):
            original = getattr(device, method, None)
            if not callable(original):
                continue

            @functools.wraps(original)
            def recorded_command(*args: Any, _orig=original, _method=method, _name=name, **kwargs: Any) -> Any:
                self._channel(f"/hal/{_name}/command", Command).write(
                    self.hal.clock.now(), Command(command=_method, args=list(args), **kwargs)
                )
                return _orig(*args, **kwargs)

            setattr(device, method, recorded_command)

    def _record_reading(self, name: str, reading: Any) -> None:
        if dataclasses.is_dataclass(reading):  # written as it is: to_json turns NaN into null
            message, model = reading, type(reading)
            t = getattr(reading, "t", self.hal.clock.now())
        else:
            t, message, model = self.hal.clock.now(), Value(value=reading), Value
        self._channel(f"/hal/{name}", model).write(t, message)

    def _record_frame(self, frame: Any) -> None:
        t = self.hal.clock.now() if frame is None else frame.t
        self._channel("/hal/camera", CameraRead).write(
            t, CameraRead(t=t, dropped=frame is None, seq=None if frame is None else frame.seq)
        )
        if frame is not None and self.every_frame:
            self._channel("/camera/frames", CameraFrameMessage).write(t, lossless_frame(frame))
        if frame is None or t - self._last_frame_t < self.camera_period_s:
            return
        self._last_frame_t = t
        if "/camera/image" not in self._channels:
            self._channels["/camera/image"] = self.trace.foxglove_channel("/camera/image", CompressedImageChannel)
        self._channels["/camera/image"].write(t, jpeg_image(t, frame.rgb))
