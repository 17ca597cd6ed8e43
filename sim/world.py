"""The pymunk world of the challenge: walls (hidden ones too), pushable blocks, and a
differential-drive robot with the profile's geometry, motors, arm, hopper or drive-over channel.

Top-down physics: floor friction on blocks and the robot's wheel traction are pivot and gear
joints with bounded force (pymunk's standard top-down idiom), so a robot driven into a wall stalls
and a block pushed by the robot slides and stops. The world steps at a fixed rate; the same seed
gives the same run, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk

from ..hal.profiles import RobotProfile
from ..maps.grid import OccupancyGrid
from ..maps.model import BLOCK_SIZE_M, ArenaMap
from ..maps.segments import SegmentSet
from .arm import SimArm
from .containment import clear_blocks_from_robot, free_start, keep_inside
from .faults import Faults

PHYSICS_HZ = 50  # 8 mm per step at the top speed: fine against 5 cm blocks, and half the cost of 100 Hz
BLOCK_MASS = 0.06
FLOOR_MU = 0.5
G = 9.81
WALL = 1
ROBOT = 2
BLOCK = 3
STACK = 4


@dataclass
class SimBlock:
    """A block loose in the world."""

    id: int
    colour: str
    size: int
    body: pymunk.Body
    shape: pymunk.Shape


@dataclass
class Stack:
    """A column of blocks standing on the floor after a release (or knocked over: `standing` False)."""

    colours: list[str]
    body: pymunk.Body
    shape: pymunk.Shape
    origin: tuple[float, float]
    standing: bool = True
    origin_angle: float = 0.0
    created_s: float = 0.0


@dataclass
class HopperState:
    columns: list[list[str]]
    flipper: str = "A"  # A: the right column (index 0), B: the left (index 1)
    door_open: bool = False


@dataclass
class Motors:
    pwm: list[float] = field(default_factory=lambda: [0.0, 0.0])
    speed: list[float] = field(default_factory=lambda: [0.0, 0.0])  # wheel rad/s after the motor lag


class SimWorld:
    """Everything physical. Devices (`hal.sim`) read and command it; `step_until` advances it."""

    def __init__(self, arena: ArenaMap, profile: RobotProfile, seed: int = 0, faults: Faults | None = None):
        if profile.drive is None:
            raise ValueError(f"robot profile {profile.name} has no drive figures")
        self.profile = profile
        self.faults = faults or Faults()
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        if self.faults.extra_wall:
            from .faults import corridor_wall

            arena = corridor_wall(arena, np.random.default_rng(seed + 7919))
        self.arena = arena
        self.dt = 1.0 / PHYSICS_HZ
        self.steps = 0
        self.time = 0.0
        self.grid = OccupancyGrid.from_map(arena, include_hidden=True)
        self.segments = SegmentSet.from_map(arena, include_hidden=True)
        self.space = pymunk.Space()
        self.space.iterations = 15
        self._walls()
        self.blocks: dict[int, SimBlock] = {}
        self._next_id = 0
        for b in arena.blocks:
            self.add_block(b.x, b.y, b.colour, b.size, b.theta)
        self.motors = Motors()
        self.encoder_ticks = [0.0, 0.0]
        self._slip: list[float] = []
        self.arm = SimArm(profile.arm) if profile.arm is not None else None
        self.held: tuple[str, int] | None = None  # (colour, size) in the gripper
        self.hopper = HopperState([[] for _ in range(profile.hopper.columns)]) if profile.hopper else None
        self.stacks: list[Stack] = []
        self.channel: list[str] = []
        self.channel_open = False
        self.events: list[tuple[float, str]] = []
        self.kidnapped = False
        self._pushed = False
        x, y = free_start(self.grid, arena.start.x, arena.start.y, profile.footprint_side)
        if (x, y) != (arena.start.x, arena.start.y):
            self.events.append(
                (0.0, f"start moved from ({arena.start.x:.2f}, {arena.start.y:.2f}) to ({x:.2f}, {y:.2f})")
            )
        self._robot(x, y, arena.start.theta)
        clear_blocks_from_robot(self)
        self.contact_points: list[tuple[float, float]] = []
        self.gripper_switch = False
        self._was_closed = False

    # ---- building ----------------------------------------------------------------------------

    def _walls(self) -> None:
        static = self.space.static_body
        b = self.arena.bounds
        rings = [[(b.xmin, b.ymin), (b.xmax, b.ymin), (b.xmax, b.ymax), (b.xmin, b.ymax)]]
        rings += self.arena.walls(include_hidden=True)
        for ring in rings:
            for a, c in zip(ring, ring[1:] + ring[:1], strict=True):
                seg = pymunk.Segment(static, a, c, 0.004)
                seg.friction = 0.6
                seg.collision_type = WALL
                self.space.add(seg)

    def _floor_friction(self, body: pymunk.Body, mass: float, size: float) -> None:
        pivot = pymunk.PivotJoint(self.space.static_body, body, (0, 0), (0, 0))
        pivot.max_bias = 0
        pivot.max_force = FLOOR_MU * mass * G
        gear = pymunk.GearJoint(self.space.static_body, body, 0.0, 1.0)
        gear.max_bias = 0
        gear.max_force = FLOOR_MU * mass * G * size / 3
        self.space.add(pivot, gear)

    def add_block(self, x: float, y: float, colour: str, size: int = 1, theta: float = 0.0) -> SimBlock:
        length = BLOCK_SIZE_M * size
        mass = BLOCK_MASS * size
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (length, BLOCK_SIZE_M)))
        body.position = (x, y)
        body.angle = theta
        shape = pymunk.Poly.create_box(body, (length, BLOCK_SIZE_M), 0.001)
        shape.friction = 0.5
        shape.collision_type = BLOCK
        self.space.add(body, shape)
        self._floor_friction(body, mass, length)
        block = SimBlock(self._next_id, colour, size, body, shape)
        self.blocks[block.id] = block
        self._next_id += 1
        return block

    def remove_block(self, block: SimBlock) -> None:
        for c in list(block.body.constraints):
            self.space.remove(c)
        self.space.remove(block.body, block.shape)
        del self.blocks[block.id]

    def _robot(self, x: float, y: float, theta: float) -> None:
        p = self.profile
        side = p.footprint_side
        h = side / 2
        self.body = pymunk.Body(p.mass_kg, pymunk.moment_for_box(p.mass_kg, (side, side)))
        self.body.position = (x, y)
        self.body.angle = theta
        shapes: list[pymunk.Shape] = []
        if p.channel is not None:  # two skirts with the channel between them
            gap = p.channel.width / 2
            for sign in (1, -1):
                ys = sorted((sign * gap, sign * h))
                shapes.append(pymunk.Poly(self.body, [(-h, ys[0]), (h, ys[0]), (h, ys[1]), (-h, ys[1])]))
            self.rear_wall = pymunk.Segment(self.body, (-h, -gap), (-h, gap), 0.004)
            shapes.append(self.rear_wall)
        else:
            shapes.append(pymunk.Poly.create_box(self.body, (side, side)))
        if p.hopper is not None:  # side walls and divider; the door is added and removed
            rear, wall_y = p.hopper.rear_x, p.hopper.half_width
            for y_ in (wall_y, -wall_y, 0.0):
                shapes.append(pymunk.Segment(self.body, (-h, y_), (rear, y_), 0.002))
            self.door = pymunk.Segment(self.body, (rear, -wall_y), (rear, wall_y), 0.003)
            shapes.append(self.door)
        for s in shapes:
            s.friction = 0.4
            s.collision_type = ROBOT
        self.robot_shapes = shapes
        self.space.add(self.body, *shapes)
        # wheel traction: a kinematic control body dragged at the wheels' speed, joined by bounded force
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = self.body.position
        pivot = pymunk.PivotJoint(self.control, self.body, (0, 0), (0, 0))
        pivot.max_bias = 0
        pivot.max_force = p.drive.traction_force_n
        gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        gear.max_bias = 0
        gear.max_force = p.drive.traction_force_n * p.drive.wheel_base / 2
        self.space.add(self.control, pivot, gear)

    # ---- state -------------------------------------------------------------------------------

    @property
    def pose(self) -> tuple[float, float, float]:
        """The true pose (x, y, theta), theta wrapped to (-pi, pi]."""
        x, y = self.body.position
        return float(x), float(y), float(math.atan2(math.sin(self.body.angle), math.cos(self.body.angle)))

    def to_world(self, x: float, y: float) -> tuple[float, float]:
        px, py, th = self.pose
        c, s = math.cos(th), math.sin(th)
        return px + c * x - s * y, py + s * x + c * y

    def to_robot(self, x: float, y: float) -> tuple[float, float]:
        px, py, th = self.pose
        c, s = math.cos(th), math.sin(th)
        dx, dy = x - px, y - py
        return c * dx + s * dy, -s * dx + c * dy

    def set_pose(self, x: float, y: float, theta: float) -> None:
        """Teleport the robot (a kidnap, or a test's set-up)."""
        self.body.position = (x, y)
        self.body.angle = theta
        self.body.velocity = (0, 0)
        self.body.angular_velocity = 0
        self.control.position = (x, y)
        self.space.reindex_shapes_for_body(self.body)

    # ---- stepping ----------------------------------------------------------------------------

    def step_until(self, t: float) -> None:
        while self.time < t - 1e-9:
            self.step()

    def step(self) -> None:
        dt = self.dt
        d = self.profile.drive
        for k in (0, 1):
            pwm = self.motors.pwm[k]
            mag = abs(pwm)
            target = (
                0.0
                if mag < d.deadband_pwm
                else math.copysign((mag - d.deadband_pwm) / (d.pwm_max - d.deadband_pwm) * d.max_wheel_speed, pwm)
            )
            self.motors.speed[k] += (target - self.motors.speed[k]) * min(1.0, dt / d.motor_time_constant_s)
        wl, wr = self.motors.speed
        v = d.wheel_radius * (wl + wr) / 2
        w = d.wheel_radius * (wr - wl) / d.wheel_base
        th = self.body.angle
        self.control.velocity = (v * math.cos(th), v * math.sin(th))
        self.control.angular_velocity = w
        self.space.step(dt)
        keep_inside(self)
        self.steps += 1
        self.time = self.steps * dt
        self._encoders(dt)
        if self.arm is not None:
            self.arm.step(dt)
            # the gripper only matters while the arm moves or its tip is down among the blocks
            if self.arm.moving or (self.held is None and self.arm.tip()[1] <= BLOCK_SIZE_M + 0.015):
                self._gripper()
            elif self.held is None:
                self.gripper_switch = False
        if self.profile.channel is not None:
            self._channel_capture()
        if self.stacks:
            self._check_stacks()
        if self.faults.kidnap_at_s is not None and not self.kidnapped and self.time >= self.faults.kidnap_at_s:
            self.kidnapped = True
            self._kidnap()
        push = self.faults.push_blocks_at_s
        if push is not None and not self._pushed and self.time >= push:
            self._pushed = True
            self._push_blocks()

    def _encoders(self, dt: float) -> None:
        d = self.profile.drive
        th = self.body.angle
        vx, vy = self.body.velocity
        forward = vx * math.cos(th) + vy * math.sin(th)
        spin = self.body.angular_velocity * d.wheel_base / 2
        if abs(forward) + abs(spin) < 1e-9:
            return
        per_metre = d.ticks_per_rev / (2 * math.pi * d.wheel_radius)
        if not self._slip:  # wheel slip, drawn a few hundred steps at a time
            self._slip = list(1.0 + self.rng.normal(0.0, 0.003 + self.faults.encoder_slip, 512))
        self.encoder_ticks[0] += (forward - spin) * dt * self._slip.pop() * per_metre
        self.encoder_ticks[1] += (forward + spin) * dt * self._slip.pop() * per_metre

    def _kidnap(self) -> None:
        free = np.argwhere(self.grid.distance > 0.35)
        i, j = free[self.rng.integers(0, len(free))]
        x, y = self.grid.cell_centre(i, j)
        self.set_pose(float(x), float(y), float(self.rng.uniform(-math.pi, math.pi)))
        self.events.append((self.time, "kidnap"))

    def _push_blocks(self) -> None:
        """Every loose block (not held, not in a stack) slides 0.25-0.5 m to a free spot nearby."""
        moved = 0
        for block in self.blocks.values():
            x, y = block.body.position
            for _ in range(30):
                a, r = self.rng.uniform(-math.pi, math.pi), self.rng.uniform(0.25, 0.5)
                nx, ny = x + r * math.cos(a), y + r * math.sin(a)
                i, j = self.grid.to_cell(nx, ny)
                rx, ry = self.pose[:2]
                inside = 0 <= i < self.grid.shape[0] and 0 <= j < self.grid.shape[1]
                if inside and self.grid.distance[i, j] > 0.08 and math.hypot(nx - rx, ny - ry) > 0.4:
                    block.body.position = (nx, ny)
                    block.body.velocity = (0.0, 0.0)
                    self.space.reindex_shapes_for_body(block.body)
                    moved += 1
                    break
        self.events.append((self.time, f"pushed {moved} blocks"))

    # ---- arm, gripper, hopper ----------------------------------------------------------------

    def tip_world(self) -> tuple[float, float, float]:
        """The gripper tip in the world: x, y and height z."""
        tx, tz = self.arm.tip()
        wx, wy = self.to_world(tx, 0.0)
        return wx, wy, tz

    def block_in_gripper(self) -> SimBlock | None:
        """A loose block physically inside the gripper's jaws, if any."""
        if self.arm is None:
            return None
        tx, tz = self.arm.tip()
        if tz > BLOCK_SIZE_M + 0.015:
            return None
        wx, wy = self.to_world(tx, 0.0)
        best, best_d = None, self.arm.spec.grip_zone
        for blk in self.blocks.values():
            bx, by = blk.body.position
            dist = math.hypot(bx - wx, by - wy)
            if dist < best_d:
                best, best_d = blk, dist
        return best

    def _gripper(self) -> None:
        closed = self.arm.closed
        inside = self.block_in_gripper() if self.held is None else None
        self.gripper_switch = self.held is not None or inside is not None
        if closed and not self._was_closed and self.held is None and inside is not None:
            if self.rng.random() >= self.faults.grasp_failure:
                self.held = (inside.colour, inside.size)
                self.remove_block(inside)
                self.events.append((self.time, f"grasp {self.held[0]}"))
            else:
                self.events.append((self.time, "grasp failed"))
        if not closed and self._was_closed and self.held is not None:
            self._release_held()
        self._was_closed = closed

    def _release_held(self) -> None:
        colour, size = self.held
        self.held = None
        tx, tz = self.arm.tip()
        spec = self.arm.spec
        over_funnel = math.hypot(tx - spec.funnel_x, tz - spec.funnel_z) <= spec.funnel_radius
        if over_funnel and self.hopper is not None:
            column = 0 if self.hopper.flipper == "A" else 1
            if len(self.hopper.columns[column]) < self.profile.hopper.column_height:
                self.hopper.columns[column].append(colour)
                self.events.append((self.time, f"deposit {colour} in column {column}"))
                return
            wx, wy = self.to_world(self.profile.hopper.x - 0.08, 0.0)
            self.events.append((self.time, f"column {column} full: {colour} fell out"))
        else:
            wx, wy, _ = self.tip_world()
            self.events.append((self.time, f"dropped {colour}"))
        self.add_block(wx, wy, colour, size, self.body.angle)

    def set_door(self, open_: bool) -> None:
        if self.hopper is None or open_ == self.hopper.door_open:
            return
        self.hopper.door_open = open_
        if open_:
            self.space.remove(self.door)
            spec = self.profile.hopper
            for k, column in enumerate(self.hopper.columns):
                if column:
                    y = -spec.column_spacing / 2 if k == 0 else spec.column_spacing / 2
                    self._add_stack(list(column), *self.to_world(spec.x, y))
                    column.clear()
            self.events.append((self.time, "door opened"))
        else:
            self.space.add(self.door)
            for stack in self.stacks:  # closing the door on a tower still in the hopper knocks it over
                rx, ry = self.to_robot(*stack.body.position)
                if stack.standing and self._in_hopper(rx, ry):
                    self._knock_over(stack, "the door closed on it")
            self.events.append((self.time, "door closed"))

    def _in_hopper(self, rx: float, ry: float) -> bool:
        spec = self.profile.hopper
        h = self.profile.footprint_side / 2
        return spec.x - BLOCK_SIZE_M / 2 - 0.012 <= rx <= -h + BLOCK_SIZE_M / 2 and abs(ry) < spec.column_spacing

    def _add_stack(self, colours: list[str], x: float, y: float) -> None:
        mass = BLOCK_MASS * len(colours)
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (BLOCK_SIZE_M, BLOCK_SIZE_M)))
        body.position = (x, y)
        body.angle = self.body.angle
        shape = pymunk.Poly.create_box(body, (BLOCK_SIZE_M, BLOCK_SIZE_M), 0.001)
        shape.friction = 0.5
        shape.collision_type = STACK
        self.space.add(body, shape)
        self._floor_friction(body, mass, BLOCK_SIZE_M)
        self.stacks.append(Stack(colours, body, shape, (x, y), origin_angle=body.angle, created_s=self.time))

    def _check_stacks(self) -> None:
        for stack in self.stacks:
            if not stack.standing:
                continue
            x, y = stack.body.position
            moved = math.hypot(x - stack.origin[0], y - stack.origin[1])
            # pushed along, or twisted by a glancing touch: a column of loose blocks does not survive either
            if moved > 0.02 or (abs(stack.body.angle - stack.origin_angle) > 0.5 and moved > 0.005):
                self._knock_over(stack, "it was pushed")

    def _knock_over(self, stack: Stack, why: str) -> None:
        stack.standing = False
        x, y = stack.body.position
        for c in list(stack.body.constraints):
            self.space.remove(c)
        self.space.remove(stack.body, stack.shape)
        for colour in stack.colours:
            ang = self.rng.uniform(-math.pi, math.pi)
            r = self.rng.uniform(0.03, 0.12)
            self.add_block(x + r * math.cos(ang), y + r * math.sin(ang), colour, 1, ang)
        self.events.append((self.time, f"a stack of {len(stack.colours)} fell: {why}"))

    # ---- the drive-over channel --------------------------------------------------------------

    def _channel_capture(self) -> None:
        spec = self.profile.channel
        if self.channel_open or len(self.channel) >= spec.capacity:  # open: the blocks are being laid down
            return
        for blk in list(self.blocks.values()):
            rx, ry = self.to_robot(*blk.body.position)
            if abs(ry) < spec.width / 2 and -0.1 < rx < 0.05:
                self.channel.append(blk.colour)
                self.remove_block(blk)
                self.events.append((self.time, f"channel took {blk.colour}"))
                if len(self.channel) >= spec.capacity:
                    return

    def set_rear_wall(self, open_: bool) -> None:
        if self.profile.channel is None or open_ == self.channel_open:
            return
        self.channel_open = open_
        if open_:
            self.space.remove(self.rear_wall)
            h = self.profile.footprint_side / 2
            for k, colour in enumerate(self.channel):
                x = -h + BLOCK_SIZE_M / 2 + 0.005 + k * (BLOCK_SIZE_M + 0.002)
                self.add_block(*self.to_world(x, 0.0), colour, 1, self.body.angle)
            self.events.append((self.time, f"channel released {len(self.channel)}"))
            self.channel.clear()
        else:
            self.space.add(self.rear_wall)
