"""The HAL backend for any ROS 2 robot (`--hal ros2[:NAMESPACE]`), through rclpy from PyPI.

Drive commands go out as `geometry_msgs/Twist`; odometry, sonar ranges, bumpers, the camera and the
arm's and hopper's states come in on the topics the profile's `ros2` section names. Odometry is
turned into the wheel ticks the skills expect. Every subscribed topic is watched for freshness;
the HAL clock follows the ROS clock, which follows `/clock` when the robot publishes one.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..common.errors import UserError
from .base import Hal
from .freshness import FreshnessWatch, HalFault, guard_reads
from .interfaces import ArmState, BumperReading, CameraFrame, EncoderReading, HopperState, SonarReading
from .kinematics import body_speeds, metres_per_tick
from .profiles import RobotProfile

EXTRA_HINT = "install the ROS 2 extra: pip install 'shelterbot[ros2]' (the ros-rclpy wheels from PyPI)"


def import_rclpy() -> Any:
    """rclpy, or one clear error naming the extra to install."""
    try:
        import rclpy
    except ImportError:
        raise UserError.single("--hal ros2", "no-ros2", "the ROS 2 backend needs rclpy", EXTRA_HINT) from None
    return rclpy


def parse_namespace(text: str) -> str:
    """`ros2` or `ros2:NAMESPACE` -> the node's namespace ('' for none)."""
    if text == "ros2":
        return ""
    if not text.startswith("ros2:"):
        raise UserError.single("--hal", "bad-hal", f"'{text}' is not a ROS 2 address", "write ros2 or ros2:/robot1")
    ns = text[len("ros2:") :].strip("/")
    if not all(part.replace("_", "").isalnum() and not part[0].isdigit() for part in ns.split("/") if part):
        raise UserError.single("--hal", "bad-hal", f"'{ns}' is not a ROS 2 namespace", "letters, digits and _")
    return "/" + ns if ns else ""


def stamp_s(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


class RosClock:
    """The node's ROS clock in seconds since the HAL started (sim time when `/clock` drives it)."""

    def __init__(self, node: Any, watch_s: float = 1.0):
        self.node = node
        self.watch_s = watch_s
        self._start = self._ros()

    def rebase(self) -> None:
        """Read 0 from now on (after the node switched to another time source)."""
        self._start = self._ros()

    @property
    def origin(self) -> float:
        """The ROS time (s) at which this clock reads 0."""
        return self._start

    def _ros(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def now(self) -> float:
        return self._ros() - self._start

    def sleep_until(self, t: float) -> None:
        """Waits for the ROS clock; a clock that stands still for `watch_s` of wall time is a fault."""
        last, since = self.now(), time.monotonic()
        while (now := self.now()) < t:
            if now != last:
                last, since = now, time.monotonic()
            elif time.monotonic() - since > self.watch_s:
                raise HalFault(f"the ROS clock (/clock) has not advanced for {self.watch_s:g} s of wall time")
            time.sleep(min(0.002, max(t - now, 0.0)))


STAMP_TRUST_S = 1.0  # a header stamp this close to the arrival time is taken as the reading's time
SPIN_STEP_S = 0.05  # how long the spin thread waits for a message before it checks for close
CLOSE_JOIN_S = 5.0  # how long close waits for the spin thread to finish its callback


@dataclass
class _Latest:
    msg: Any = None
    t: float = -math.inf  # HAL clock: when the reading was taken (its header stamp), else when it arrived
    seq: int = 0
    arrived: float = -math.inf  # HAL clock: when it arrived


class RosLink:
    """One rclpy node in its own context, spun by a thread; the newest message of every topic."""

    def __init__(self, profile: RobotProfile, namespace: str = ""):
        rclpy = import_rclpy()
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, qos_profile_sensor_data

        self.profile = profile
        self.spec = profile.ros2
        self.namespace = namespace
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("shelterbot", namespace=namespace or None, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stopping = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="ros2-spin", daemon=True)
        self._thread.start()
        self.sim_time = False
        self.clock = RosClock(self.node)
        where = f"the ROS 2 robot{' ' + namespace if namespace else ''}"
        self.freshness = FreshnessWatch(profile.freshness.max_age_s, where)
        self.latest: dict[str, _Latest] = {}
        self.sensor_qos = qos_profile_sensor_data if self.spec.sensor_qos == "sensor_data" else QoSProfile(depth=10)
        self.command_qos = QoSProfile(depth=10)
        self._closed = False

    def _spin(self) -> None:
        """Take messages until `close` asks to stop; nothing is destroyed while this runs."""
        while not self._stopping.is_set():
            try:
                self.executor.spin_once(timeout_sec=SPIN_STEP_S)
            except Exception:  # a broken context or callback: the topics go stale and the run faults
                return

    def _wait(self, ready, seconds: float) -> bool:
        deadline = time.monotonic() + seconds
        while not ready() and time.monotonic() < deadline:
            time.sleep(0.01)
        return ready()

    def topic(self, name: str) -> str:
        """The resolved name of a topic, for messages a user reads."""
        return self.node.resolve_topic_name(name)

    def subscribe(self, msg_type: Any, name: str, max_age_s: float | None = None) -> None:
        """Keep the newest message of topic `name`, watched for freshness (the profile's bound, or `max_age_s`)."""
        self.latest[name] = _Latest()
        resolved = self.topic(name)
        self.freshness.expect(resolved, self.clock.now(), max_age_s)

        def arrived(msg: Any) -> None:
            now = self.clock.now()
            header = getattr(msg, "header", None)
            stamp = stamp_s(header) if header is not None else None
            taken = now
            if stamp:  # the publisher's clock, when it agrees with ours (one machine, or synced clocks)
                taken_at = stamp - self.clock.origin
                taken = taken_at if 0 <= now - taken_at <= STAMP_TRUST_S else now
            entry = self.latest[name]
            entry.msg, entry.t, entry.seq, entry.arrived = msg, taken, entry.seq + 1, now
            self.freshness.seen(resolved, now, stamp)

        self.node.create_subscription(msg_type, name, arrived, self.sensor_qos)

    def publisher(self, msg_type: Any, name: str) -> Any:
        return self.node.create_publisher(msg_type, name, self.command_qos)

    def wait_for_all(self) -> None:
        """Wait up to the profile's `connect_s` for the first message on every subscribed topic."""
        if self._wait(lambda: all(e.seq for e in self.latest.values()), self.spec.connect_s):
            if self.node.count_publishers("/clock") > 0:  # discovery is done by now: the robot runs on sim time
                self._follow_sim_time()
            return
        missing = sorted(self.topic(name) for name, e in self.latest.items() if not e.seq)
        self.close()
        raise HalFault(
            f"no message on {', '.join(missing)} within {self.spec.connect_s:g} s (is the robot up, on this "
            "ROS_DOMAIN_ID? `ros2 topic list` shows what is published)"
        )

    def _follow_sim_time(self) -> None:
        """Switch the node to `/clock`, re-base the HAL clock on it and wait for readings stamped in it."""
        from rclpy.parameter import Parameter

        self.node.set_parameters([Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        self._wait(lambda: self.node.get_clock().now().nanoseconds > 0, self.spec.connect_s)
        self.sim_time = True
        self.clock.rebase()
        seen = {name: e.seq for name, e in self.latest.items()}
        self.freshness.restart(self.clock.now())
        self._wait(lambda: all(e.seq > seen[n] for n, e in self.latest.items()), self.spec.connect_s)

    def message(self, name: str) -> _Latest:
        """The newest message of a subscribed topic, with its arrival time."""
        entry = self.latest[name]
        if entry.msg is None:
            raise HalFault(f"no message on {self.topic(name)} yet")
        return entry

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        import rclpy

        self._stopping.set()
        self._thread.join(timeout=CLOSE_JOIN_S)
        if self._thread.is_alive():  # stuck in a callback: freeing what it uses would crash the process
            return
        try:
            self.executor.shutdown(timeout_sec=1.0)
            self.node.destroy_node()
        finally:
            if self.context.ok():
                rclpy.shutdown(context=self.context)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _yaw(q: Any) -> float:
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


class RosDrive:
    """Wheel speeds (rad/s) as a Twist on `cmd_vel`: v = r (wl + wr) / 2, w = r (wr - wl) / b."""

    def __init__(self, link: RosLink):
        from geometry_msgs.msg import Twist

        self.twist, self.drive = Twist, link.profile.drive
        self.pub = link.publisher(Twist, link.spec.topics.cmd_vel)

    def set_velocity(self, left: float, right: float) -> None:
        msg = self.twist()
        forward, turn = body_speeds(left, right, self.drive.wheel_base, self.drive.wheel_radius)
        msg.linear.x, msg.angular.z = float(forward), float(turn)
        self.pub.publish(msg)

    def set_pwm(self, left: int, right: int) -> None:
        d = self.drive
        self.set_velocity(left / d.pwm_max * d.max_wheel_speed, right / d.pwm_max * d.max_wheel_speed)

    def stop(self) -> None:
        self.pub.publish(self.twist())


class RosEncoders:
    """Wheel ticks from odometry: each pose step is split into the wheel travel that makes it."""

    def __init__(self, link: RosLink):
        from nav_msgs.msg import Odometry

        self.link, self.topic = link, link.spec.topics.odom
        link.subscribe(Odometry, self.topic)
        self._seq, self._pose, self._ticks = 0, None, [0.0, 0.0]

    def read(self) -> EncoderReading:
        entry = self.link.message(self.topic)
        if entry.seq != self._seq:
            self._seq = entry.seq
            p = entry.msg.pose.pose
            pose = (p.position.x, p.position.y, _yaw(p.orientation))
            if self._pose is not None:
                self._advance(self._pose, pose)
            self._pose = pose
        return EncoderReading(entry.t, math.floor(self._ticks[0]), math.floor(self._ticks[1]))

    def _advance(self, a: tuple[float, float, float], b: tuple[float, float, float]) -> None:
        d = self.link.profile.drive
        turn = _wrap(b[2] - a[2])
        mid = a[2] + turn / 2
        ds = (b[0] - a[0]) * math.cos(mid) + (b[1] - a[1]) * math.sin(mid)
        per_tick = metres_per_tick(d)
        self._ticks[0] += (ds - turn * d.wheel_base / 2) / per_tick
        self._ticks[1] += (ds + turn * d.wheel_base / 2) / per_tick


class RosSonars:
    """One `sensor_msgs/Range` per sonar; a range outside the message's limits is NaN. The reading's
    time is its oldest sonar's, so that freshness judges the stalest."""

    def __init__(self, link: RosLink):
        from sensor_msgs.msg import Range

        self.link = link
        self.mounts = tuple(link.profile.sonars)
        self.names = tuple(m.name for m in self.mounts)
        self.topics = tuple(link.spec.topics.sonar_prefix + n for n in self.names)
        for topic in self.topics:
            link.subscribe(Range, topic)

    def read(self) -> SonarReading:
        entries = [self.link.message(t) for t in self.topics]
        ranges = []
        for e in entries:
            r, m = e.msg.range, e.msg
            ranges.append(float(r) if math.isfinite(r) and m.min_range <= r <= m.max_range else math.nan)
        return SonarReading(min(e.t for e in entries), self.names, tuple(ranges))


class RosBumpers:
    def __init__(self, link: RosLink):
        from std_msgs.msg import Bool

        self.link = link
        t = link.spec.topics
        self.topics = (t.bumper_prefix + "front_left", t.bumper_prefix + "front_right", t.gripper_switch)
        for topic in self.topics:
            link.subscribe(Bool, topic)

    def read(self) -> BumperReading:
        left, right, grip = (self.link.message(t) for t in self.topics)
        return BumperReading(min(left.t, right.t, grip.t), left.msg.data, right.msg.data, grip.msg.data)


class RosCamera:
    """`sensor_msgs/Image` (rgb8 or bgr8; or CompressedImage) and a depth image (32FC1 m, 16UC1 mm);
    None when no new colour frame came since the last read."""

    def __init__(self, link: RosLink, max_age_s: float):
        from sensor_msgs.msg import CompressedImage, Image

        self.link, self.spec = link, link.profile.camera
        t = link.spec.topics
        self.compressed = link.spec.compressed_image
        self.image_topic = t.image + "/compressed" if self.compressed else t.image
        link.subscribe(CompressedImage if self.compressed else Image, self.image_topic, max_age_s)
        self.depth_topic = t.depth if link.profile.has("depth") else None
        if self.depth_topic:
            link.subscribe(Image, self.depth_topic, max_age_s)
        self._seq = 0

    def read(self) -> CameraFrame | None:
        entry = self.link.message(self.image_topic)
        if entry.seq == self._seq:
            return None
        self._seq = entry.seq
        rgb = self._colour(entry.msg)
        depth = self._depth(self.link.message(self.depth_topic).msg) if self.depth_topic else None
        spec = (
            self.spec
            if rgb.shape[:2] == (self.spec.height, self.spec.width)
            else self.spec.at_resolution(rgb.shape[1], rgb.shape[0])
        )
        return CameraFrame(entry.t, entry.seq, rgb, depth, spec)

    def _colour(self, msg: Any) -> np.ndarray:
        import cv2

        if self.compressed:
            bgr = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
            return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        data = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)[:, : msg.width * 3]
        image = data.reshape(msg.height, msg.width, 3)
        if msg.encoding == "bgr8":
            return np.ascontiguousarray(image[:, :, ::-1])
        if msg.encoding != "rgb8":
            raise HalFault(f"camera image encoding '{msg.encoding}' on {self.image_topic}: send rgb8 or bgr8")
        return image.copy()

    def _depth(self, msg: Any) -> np.ndarray:
        if msg.encoding == "32FC1":
            depth = np.frombuffer(bytes(msg.data), "<f4").reshape(msg.height, msg.width).astype(np.float32)
        elif msg.encoding == "16UC1":
            mm = np.frombuffer(bytes(msg.data), "<u2").reshape(msg.height, msg.width)
            depth = np.where(mm > 0, mm / 1000.0, np.nan).astype(np.float32)
        else:
            raise HalFault(f"depth encoding '{msg.encoding}' on {self.depth_topic}: send 32FC1 or 16UC1")
        return np.where(np.isfinite(depth) & (depth > 0), depth, np.nan)


class RosArm:
    def __init__(self, link: RosLink):
        from std_msgs.msg import Float64MultiArray

        self.link, self.array = link, Float64MultiArray
        self.pub = link.publisher(Float64MultiArray, link.spec.topics.arm_command)
        self.state_topic = link.spec.topics.arm_state
        link.subscribe(Float64MultiArray, self.state_topic)

    def command(self, shoulder_us: float, elbow_us: float, gripper_us: float) -> None:
        self.pub.publish(self.array(data=[float(shoulder_us), float(elbow_us), float(gripper_us)]))

    def read(self) -> ArmState:
        entry = self.link.message(self.state_topic)
        s, e, g, holding = (*entry.msg.data, 0.0, 0.0, 0.0, 0.0)[:4]
        return ArmState(entry.t, float(s), float(e), float(g), bool(holding))

    def stop(self) -> None:
        """Hold where the arm was last reported."""
        entry = self.link.latest[self.state_topic]
        if entry.msg is not None and len(entry.msg.data) >= 3:
            self.command(*entry.msg.data[:3])


class RosHopper:
    def __init__(self, link: RosLink):
        from std_msgs.msg import Float64MultiArray

        self.link, self.array, self.hopper = link, Float64MultiArray, link.profile.hopper
        self.pub = link.publisher(Float64MultiArray, link.spec.topics.hopper_command)
        self.state_topic = link.spec.topics.hopper_state
        link.subscribe(Float64MultiArray, self.state_topic)
        self._flipper_us, self._door_us = self.hopper.flipper_a_us, self.hopper.door_closed_us

    def set_flipper(self, position: Literal["A", "B"]) -> None:
        self._flipper_us = self.hopper.flipper_us(position)
        self._send()

    def set_door(self, open_: bool) -> None:
        self._door_us = self.hopper.door_us(open_)
        self._send()

    def _send(self) -> None:
        self.pub.publish(self.array(data=[float(self._flipper_us), float(self._door_us)]))

    def read(self) -> HopperState:
        entry = self.link.message(self.state_topic)
        flipper_us, door_us, *columns = (*entry.msg.data, 0.0, 0.0)[: max(2, len(entry.msg.data))]
        h = self.hopper
        return HopperState(entry.t, h.flipper_at(flipper_us), h.door_open_at(door_us), tuple(int(c) for c in columns))


@dataclass
class Ros2Hal(Hal):
    """A HAL over a ROS 2 robot: `health` is the topics' freshness, `close` shuts the node down."""

    link: RosLink | None = None

    def health(self) -> str | None:
        return self.link.freshness.check(self.link.clock.now()) if self.link is not None else None

    def stats(self) -> dict[str, Any]:
        if self.link is None:
            return {}
        return {"namespace": self.link.namespace or "/", "sim_time": self.link.sim_time,
                "freshness": self.link.freshness.stats()}  # fmt: skip

    def disconnect(self) -> None:
        if self.link is not None:
            self.link.close()


def make_ros2_hal(address: str, profile: RobotProfile) -> Ros2Hal:
    """Connect to the ROS 2 robot at `address` (ros2 or ros2:NAMESPACE) as the profile describes it."""
    if profile.drive is None:
        raise UserError.single("--hal", "bad-hal", f"robot profile {profile.name} has no drive figures")
    link = RosLink(profile, parse_namespace(address))
    try:
        devices: dict[str, Any] = {
            "drive": RosDrive(link),
            "encoders": RosEncoders(link),
            "sonars": RosSonars(link),
            "bumpers": RosBumpers(link),
        }
        if profile.camera is not None:
            devices["camera"] = RosCamera(link, profile.freshness.camera_max_age_s)
        if profile.arm is not None:
            devices["arm"] = RosArm(link)
        if profile.hopper is not None:
            devices["hopper"] = RosHopper(link)
        link.wait_for_all()
    except BaseException:
        link.close()
        raise
    guard_reads(devices, link.clock, profile.freshness)
    return Ros2Hal(link.clock, devices, name="ros2", link=link)
