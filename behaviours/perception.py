"""Leaves for perception and localization: thin wrappers over the vision, localization and
mapping skills. The filter and the robot's map live in the run's world model (`ctx.world`)."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from ..common.messages import pose_in_frame
from ..engine.registry import Leaf, LeafArgs, RunContext, Status, arg, register
from ..maps.grid import OccupancyGrid
from .block_memory import BlockMemory
from .localization import LocalizationParams, ParticleFilter
from .mapping import RobotMap
from .sensing import observation_beams, wheel_travel
from .vision import detect_blocks, extract_fiducials


def robot_profile(ctx: RunContext):
    """The mission's robot profile."""
    profile = ctx.profile
    if profile is None:
        raise RuntimeError("no robot profile in this run")
    return profile


def robot_map(ctx: RunContext) -> RobotMap:
    """The robot's own map: the prior map, grown by what mapping adds."""
    if ctx.world.robot_map is None:
        if ctx.prior_map is None:
            raise RuntimeError("this run has no prior map (give the HAL a map)")
        ctx.world.robot_map = RobotMap(OccupancyGrid.from_map(ctx.prior_map, include_hidden=False))
    return ctx.world.robot_map


def block_memory(ctx: RunContext) -> BlockMemory:
    """Where blocks have been seen (DetectBlocks keeps it; planning can route round it)."""
    if ctx.world.blocks is None:
        ctx.world.blocks = BlockMemory()
    return ctx.world.blocks


class DetectArgs(LeafArgs):
    min_area: int | None = arg(None, description="override the calibration's minimum blob area (pixels)", ge=1)


@register
class DetectBlocks(Leaf):
    """Look for blocks in the camera image; succeed when one is in view, fail otherwise.

    Writes the closest (largest) block's colour, bearing (rad, left positive) and distance (m)."""

    kind = "DetectBlocks"
    Args = DetectArgs
    writes = {
        "block_visible": "bool",
        "block_colour": "str",
        "block_bearing": "float",
        "block_distance": "float",
        "blocks_in_view": "int",
    }
    optional_reads = {"pose": "pose"}
    capabilities = frozenset({"camera"})
    category = "perception"

    def step(self) -> Status:
        frame = self.ctx.read("camera")
        if frame is None:  # a dropped frame: keep what was known
            return Status.SUCCESS if self.read_visible() else Status.FAILURE
        vision = robot_profile(self.ctx).vision
        if self.args.min_area is not None:
            vision = vision.model_copy(update={"min_area": self.args.min_area})
        found = detect_blocks(frame.rgb, frame.depth, frame.spec, vision)
        self._remember(found, frame.spec)
        self.write("blocks_in_view", len(found))
        self.write("block_visible", bool(found))
        if not found:
            return Status.FAILURE
        best = found[0]
        self.write("block_colour", best.colour)
        self.write("block_bearing", best.bearing)
        self.write("block_distance", best.ground_range)
        return Status.SUCCESS

    def read_visible(self) -> bool:
        return bool(self.read("block_visible"))

    def _remember(self, found, spec) -> None:
        """Put what is seen into the block memory, in the world frame (when the pose is known)."""
        pose = self.read("pose")
        if pose is None:
            return
        x, y, th = pose
        c, s = math.cos(th), math.sin(th)
        seen = []
        for b in found:
            bx, by = b.position_in_robot(spec)
            seen.append((x + c * bx - s * by, y + s * bx + c * by, b.colour))
        camera = (x + c * spec.x - s * spec.y, y + s * spec.x + c * spec.y, th)
        block_memory(self.ctx).observe(camera, seen, self.ctx.clock.now(), spec.hfov / 2)


class LocalizeArgs(LeafArgs):
    particles: int = arg(1000, description="number of particles", ge=10, le=20000)
    model: Literal["document", "likelihood"] = arg("document", description="measurement model")
    alpha: float = arg(1.5, description="the document model's exponent", gt=0)
    sigma_hit: float = arg(0.06, unit="m", description="range noise of the likelihood field", gt=0)
    estimate: Literal["best", "mean"] = arg("mean", description="best particle or weighted mean")
    inject: bool = arg(False, description="inject random particles when the fit drops (AMCL)")
    global_check: bool = arg(True, description="when the pose is in doubt, search the whole map alongside")
    start: Literal["known", "uniform"] = arg("known", description="start at the map's start pose, or anywhere")
    use_fiducials: bool = arg(True, description="use the depth fiducials as well as the sonars")


@register
class Localize(Leaf):
    """Run one particle-filter update (every tick): odometry, then sonars and depth fiducials.

    Always succeeds; writes the pose, its covariance, whether the filter is lost (and for how long),
    and whether the readings show an obstacle the map lacks."""

    kind = "Localize"
    Args = LocalizeArgs
    writes = {
        "pose": "pose",
        "pose_cov": "list",
        "lost": "bool",
        "localization_lost_s": "float",
        "unmapped_obstacle": "bool",
    }
    optional_reads = {"tick": "int"}
    capabilities = frozenset({"encoders", "sonars"})
    category = "perception"

    def setup(self, **kwargs) -> None:
        self._pose_channel = None

    def filter(self) -> ParticleFilter:
        ctx = self.ctx
        pf = ctx.world.filter
        if pf is None:
            a = self.args
            params = LocalizationParams(
                particles=a.particles,
                model=a.model,
                alpha=a.alpha,
                sigma_hit=a.sigma_hit,
                estimate=a.estimate,
                inject=a.inject,
                global_check=a.global_check,
            )
            pf = ParticleFilter(robot_map(ctx).walls_grid(), params, ctx.rng)
            start = ctx.prior_map.start
            if a.start == "known":
                pf.reset_at((start.x, start.y, start.theta))
            else:
                pf.reset_uniform()
            ctx.world.filter = pf
            ctx.world.lost_since = None
        pf.grid = robot_map(ctx).walls_grid()  # the map may have grown (but not by towers: no sensor sees one)
        return pf

    def step(self) -> Status:
        ctx = self.ctx
        profile = robot_profile(ctx)
        pf = self.filter()
        enc = ctx.read("encoders")
        last = ctx.world.odometry_from
        ctx.world.odometry_from = enc
        if last is not None:
            pf.predict(*wheel_travel(last, enc, profile), profile.drive.wheel_base)
        frame = ctx.read("camera") if self.args.use_fiducials and ctx.devices.camera is not None else None
        if frame is not None and frame.depth is not None:
            ctx.world.depth_frame = frame  # for the mapper, if these readings show a new wall
        beams = observation_beams(ctx.read("sonars"), frame, profile, self.args.use_fiducials)
        t = ctx.clock.now()
        result = pf.update(beams, t)
        pose, cov = pf.estimate()
        lost = pf.is_lost(t)
        since = ctx.world.lost_since
        since = (t if since is None else since) if lost else None
        ctx.world.lost_since = since
        self.write("pose", [float(v) for v in pose])
        self.write("pose_cov", [[round(float(v), 6) for v in row] for row in cov])
        self.write("lost", lost)
        self.write("localization_lost_s", 0.0 if since is None else t - since)
        self.write("unmapped_obstacle", result.unmapped)
        if result.unmapped:
            ctx.world.unmapped_pose = pose
        if result.relocalized and ctx.trace is not None:
            where = f"{pose[0]:.2f}, {pose[1]:.2f}"
            ctx.trace.log(t, "warning", f"relocalized: a global check found the robot at {where}", self.name)
        self._trace(t, pose, pf)
        return Status.SUCCESS

    def _trace(self, t: float, pose, pf: ParticleFilter) -> None:
        trace = self.ctx.trace
        if trace is None:
            return
        if self._pose_channel is None:
            self._pose_channel = trace.channel("/localization/pose", "foxglove.PoseInFrame")
            self._particles_channel = trace.channel("/localization/particles", "shelterbot.Particles")
        self._pose_channel.write(t, pose_in_frame(t, float(pose[0]), float(pose[1]), float(pose[2])))
        tick = self.read("tick") or 0
        if tick % 5 == 0:
            self._particles_channel.write(t, {"particles": pf.thinned(100)})


class ResetArgs(LeafArgs):
    around_estimate: bool = arg(False, description="spread around the current estimate instead of the whole map")
    spread: float = arg(0.3, unit="m", description="with around_estimate: the spread of the particles", gt=0)
    keep: float = arg(0.5, description="with around_estimate: the share of particles kept where they are", ge=0, le=1)


@register
class ResetLocalization(Leaf):
    """The collision state's reset: by default the document's, particles spread uniformly over the
    free space of the map; with around_estimate, part of them spread around the current estimate and
    the rest kept (a bump rarely means the robot is lost, and this keeps it localized). Succeeds."""

    kind = "ResetLocalization"
    Args = ResetArgs
    capabilities = frozenset({"encoders", "sonars"})
    category = "perception"

    def step(self) -> Status:
        pf = self.ctx.world.filter
        if pf is not None:
            if self.args.around_estimate:
                pf.respread(self.args.spread, self.args.spread, self.args.keep)
            else:
                pf.reset_uniform()
        return Status.SUCCESS


class MapArgs(LeafArgs):
    intervals: int = arg(64, description="points along the depth row to fit lines to", ge=4, le=160)
    tolerance: float = arg(0.04, unit="m", description="how far a point may lie off the current line", gt=0)
    min_distance: float = arg(0.15, unit="m", description="new walls must be this far from known ones", gt=0)
    max_range: float = arg(2.5, unit="m", description="depth readings farther than this are not mapped", gt=0)
    max_spread: float = arg(
        0.03, unit="m", description="map only while the filter's position spread is below this", gt=0
    )


@register
class MapUnknownObstacles(Leaf):
    """When localization flags readings no map wall explains, fit line segments to the depth row and
    add those far from known walls to the robot's map. Succeeds when it added any, fails otherwise."""

    kind = "MapUnknownObstacles"
    Args = MapArgs
    reads = {"unmapped_obstacle": "bool", "pose": "pose", "pose_cov": "list"}
    writes = {"mapped_walls": "int"}
    capabilities = frozenset({"camera", "depth"})
    category = "perception"

    def step(self) -> Status:
        if not self.read("unmapped_obstacle") or not self._settled():
            return Status.FAILURE
        frame = self.ctx.world.depth_frame or self.ctx.read("camera")
        pose = self.read("pose")
        if frame is None or frame.depth is None or pose is None:
            return Status.FAILURE
        rmap = robot_map(self.ctx)
        rmap.min_distance_m = self.args.min_distance
        fids = extract_fiducials(frame.depth, frame.spec, rows=1, intervals=self.args.intervals)
        if len(fids) < 3:
            return Status.FAILURE
        x, y, th = pose
        spec = frame.spec
        cx, cy = x + math.cos(th) * spec.x - math.sin(th) * spec.y, y + math.sin(th) * spec.x + math.cos(th) * spec.y
        pts = np.array(
            [
                [cx + f.range * math.cos(th + f.bearing), cy + f.range * math.sin(th + f.bearing)]
                for f in fids
                if f.range <= self.args.max_range
            ]
        )
        if len(pts) < 3:
            return Status.FAILURE
        added = rmap.add_points(pts, self.args.tolerance, keep_clear=(x, y, robot_profile(self.ctx).footprint_side / 2))
        self.write("mapped_walls", len(rmap.segments))
        return Status.SUCCESS if added else Status.FAILURE

    def _settled(self) -> bool:
        """A wall mapped from a wrong pose is there for good and then "explains" that pose: map only
        from a tight cloud (after a bump the filter is re-spread; over one round with the old
        re-spread, a spread of 2-4 cm had a tenth of its errors above 0.2 m)."""
        cov = self.read("pose_cov")
        return cov is None or math.sqrt(cov[0][0] + cov[1][1]) <= self.args.max_spread
