"""`shelterbot ros2-sim`: the simulated robot served as a ROS 2 robot, in real time.

It publishes what `--hal ros2` subscribes to (odometry from the wheel encoders, one Range per sonar,
bumpers, the camera's colour and depth images, the arm's and hopper's states) and obeys `cmd_vel`
and the arm and hopper commands, on the topics of the robot profile's `ros2` section. A `cmd_vel`
older than 0.5 s stops the wheels, as a real base's command timeout does. With `sim_time` it also
publishes `/clock` from the simulated world.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from typing import Any

from ..common.messages import stamp
from ..maps.model import ArenaMap
from ..sim.faults import Faults
from .kinematics import dead_reckon, metres_per_tick, wheel_speeds
from .profiles import RobotProfile
from .ros2_backend import import_rclpy
from .sim import make_sim_hal, warm_up_sim

CMD_TIMEOUT_S = 0.5
SENSOR_HZ = 20.0
CAMERA_HZ = 10.0


def _set_time(msg: Any, t: float) -> None:
    """A `builtin_interfaces/Time` set to `t` seconds."""
    when = stamp(t)
    msg.sec, msg.nanosec = when.sec, when.nsec


class Ros2SimRobot:
    """The sim HAL's devices behind ROS 2 topics; `serve()` steps the world with the wall clock."""

    def __init__(
        self,
        arena: ArenaMap,
        profile: RobotProfile,
        seed: int = 0,
        faults: Faults | None = None,
        namespace: str = "",
        sim_time: bool = False,
        log: Callable[[str], None] = print,
    ):
        rclpy = import_rclpy()
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, qos_profile_sensor_data

        self.hal = make_sim_hal(arena, profile, seed, faults)
        warm_up_sim(self.hal)  # before serving: no compile holds a reading later
        self.world, self.profile, self.log = self.hal.world, profile, log
        self.devices = self.hal.devices
        self.sim_time = sim_time
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("shelterbot_sim", namespace=namespace or None, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._running = True
        self._last_cmd = -math.inf
        self._odom = (0.0, 0.0, 0.0)
        self._last_ticks = None
        self.driven_m = 0.0  # the true distance the robot's centre travelled, for the closing line
        self._last_xy = self.world.pose[:2]
        self._publishers(qos_profile_sensor_data, QoSProfile(depth=10))

    def _publishers(self, sensor_qos: Any, command_qos: Any) -> None:
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import Image, Range
        from std_msgs.msg import Bool, Float64MultiArray

        t, n, p = self.profile.ros2.topics, self.node, self.profile
        self.msgs = {"Odometry": Odometry, "Range": Range, "Bool": Bool, "Image": Image, "Array": Float64MultiArray}
        self.pub_odom = n.create_publisher(Odometry, t.odom, sensor_qos)
        self.pub_sonars = {m.name: n.create_publisher(Range, t.sonar_prefix + m.name, sensor_qos) for m in p.sonars}
        self.pub_bumpers = [
            n.create_publisher(Bool, t.bumper_prefix + s, sensor_qos) for s in ("front_left", "front_right")
        ]
        self.pub_gripper = n.create_publisher(Bool, t.gripper_switch, sensor_qos)
        self.pub_image = n.create_publisher(Image, t.image, sensor_qos) if p.camera else None
        self.pub_depth = n.create_publisher(Image, t.depth, sensor_qos) if p.camera and p.has("depth") else None
        self.pub_arm = n.create_publisher(Float64MultiArray, t.arm_state, sensor_qos) if p.arm else None
        self.pub_hopper = n.create_publisher(Float64MultiArray, t.hopper_state, sensor_qos) if p.hopper else None
        self.pub_clock = n.create_publisher(Clock, "/clock", command_qos) if self.sim_time else None
        self.clock_msg = Clock
        n.create_subscription(Twist, t.cmd_vel, self._on_cmd_vel, command_qos)
        if p.arm:
            n.create_subscription(Float64MultiArray, t.arm_command, self._on_arm, command_qos)
        if p.hopper:
            n.create_subscription(Float64MultiArray, t.hopper_command, self._on_hopper, command_qos)

    # ---- commands ----------------------------------------------------------------------------

    def _on_cmd_vel(self, msg: Any) -> None:
        d = self.profile.drive
        self.devices["drive"].set_velocity(*wheel_speeds(msg.linear.x, msg.angular.z, d.wheel_base, d.wheel_radius))
        self._last_cmd = self.world.time

    def _on_arm(self, msg: Any) -> None:
        if len(msg.data) >= 3:
            self.devices["arm"].command(*msg.data[:3])

    def _on_hopper(self, msg: Any) -> None:
        if len(msg.data) >= 2:
            h = self.profile.hopper
            self.devices["hopper"].set_flipper(h.flipper_at(msg.data[0]))
            self.devices["hopper"].set_door(h.door_open_at(msg.data[1]))

    # ---- readings ----------------------------------------------------------------------------

    def _header(self, msg: Any, frame: str) -> None:
        _set_time(msg.header.stamp, self.world.time if self.sim_time else time.time())
        msg.header.frame_id = frame

    def _publish_sensors(self) -> None:
        x, y, _ = self.world.pose
        self.driven_m += math.hypot(x - self._last_xy[0], y - self._last_xy[1])
        self._last_xy = (x, y)
        enc = self.devices["encoders"].read()
        self._integrate(enc.left_ticks, enc.right_ticks)
        odom = self.msgs["Odometry"]()
        self._header(odom, "odom")
        odom.child_frame_id = "base_link"
        x, y, th = self._odom
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(th / 2), math.cos(th / 2)
        self.pub_odom.publish(odom)
        sonar = self.devices["sonars"].read()
        model = self.profile.sonar
        for name, r in zip(sonar.names, sonar.ranges, strict=True):
            msg = self.msgs["Range"]()
            self._header(msg, f"sonar_{name}")
            msg.radiation_type, msg.field_of_view = 0, float(model.beam_width)
            msg.min_range, msg.max_range = float(model.min_range), float(model.max_range)
            msg.range = float(r) if math.isfinite(r) else math.inf
            self.pub_sonars[name].publish(msg)
        bump = self.devices["bumpers"].read()
        for pub, pressed in zip(self.pub_bumpers, (bump.front_left, bump.front_right), strict=True):
            pub.publish(self.msgs["Bool"](data=bool(pressed)))
        self.pub_gripper.publish(self.msgs["Bool"](data=bool(bump.gripper)))
        if self.pub_arm is not None:
            a = self.devices["arm"].read()
            self.pub_arm.publish(self.msgs["Array"](data=[a.shoulder_us, a.elbow_us, a.gripper_us, float(a.holding)]))
        if self.pub_hopper is not None:
            h, spec = self.devices["hopper"].read(), self.profile.hopper
            state = [spec.flipper_us(h.flipper), spec.door_us(h.door_open), *map(float, h.columns)]
            self.pub_hopper.publish(self.msgs["Array"](data=state))

    def _integrate(self, left: int, right: int) -> None:
        """Odometry as a wheel-encoder base computes it (it drifts from the truth as wheels slip)."""
        if self._last_ticks is not None:
            d = self.profile.drive
            per_tick = metres_per_tick(d)
            dl, dr = (left - self._last_ticks[0]) * per_tick, (right - self._last_ticks[1]) * per_tick
            self._odom = dead_reckon(self._odom, dl, dr, d.wheel_base)
        self._last_ticks = (left, right)

    def _publish_camera(self) -> None:
        frame = self.devices["camera"].read()
        if frame is None:  # a dropped frame (fault injection): nothing goes out
            return
        image = self.msgs["Image"]()
        self._header(image, "camera")
        h, w = frame.rgb.shape[:2]
        image.height, image.width, image.encoding, image.step = h, w, "rgb8", w * 3
        image.data = frame.rgb.tobytes()
        self.pub_image.publish(image)
        if self.pub_depth is not None and frame.depth is not None:
            depth = self.msgs["Image"]()
            depth.header = image.header
            depth.height, depth.width, depth.encoding, depth.step = h, w, "32FC1", w * 4
            depth.data = frame.depth.astype("<f4").tobytes()
            self.pub_depth.publish(depth)

    # ---- the loop ----------------------------------------------------------------------------

    def stop(self) -> None:
        self._running = False

    def serve(self, duration_s: float | None = None, step_s: float = 0.01) -> None:
        """Step the world in real time, publish at the sensor and camera rates, until stopped."""
        start = time.monotonic()
        next_sensors = next_camera = 0.0
        domain = os.environ.get("ROS_DOMAIN_ID", "0")
        self.log(
            f"ros2-sim: serving {self.profile.name} on ROS_DOMAIN_ID {domain}, namespace {self.node.get_namespace()}"
        )
        try:
            while self._running:
                now = time.monotonic() - start
                if duration_s is not None and now >= duration_s:
                    break
                self.hal.clock.sleep_until(now)
                if self.world.time - self._last_cmd > CMD_TIMEOUT_S:
                    self.devices["drive"].stop()
                if self.pub_clock is not None:
                    msg = self.clock_msg()
                    _set_time(msg.clock, self.world.time)
                    self.pub_clock.publish(msg)
                if now >= next_sensors:
                    next_sensors = now + 1 / SENSOR_HZ
                    self._publish_sensors()
                if self.pub_image is not None and now >= next_camera:
                    next_camera = now + 1 / CAMERA_HZ
                    self._publish_camera()
                self.executor.spin_once(timeout_sec=step_s)
        finally:
            self.close()

    def close(self) -> None:
        import rclpy

        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            rclpy.shutdown(context=self.context)
        self.log(self.summary())

    def summary(self) -> str:
        """The closing line: the world's time, the true distance driven and pose, the blocks stored."""
        x, y, th = self.world.pose
        hopper = self.world.hopper
        stored = sum(len(c) for c in hopper.columns) if hopper is not None else 0
        return (
            f"ros2-sim: stopped at {self.world.time:.1f} s; the robot drove {self.driven_m:.2f} m, "
            f"stands at x {x:.3f} y {y:.3f} heading {th:.3f} rad, {stored} block(s) in the hopper"
        )
