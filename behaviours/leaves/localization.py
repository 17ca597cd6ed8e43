"""Localization leaves: one particle-filter update a tick, and the collision state's reset."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from ...engine.registry import Leaf, LeafArgs, Status, arg, register, skill_args
from ..skills.settings import LocalizationParams
from .access import robot_map, robot_profile

if TYPE_CHECKING:
    from ..skills.localization import ParticleFilter

LocalizeArgs = skill_args(
    "LocalizeArgs",
    LocalizationParams,
    {f: f for f in ("particles", "model", "alpha", "sigma_hit", "estimate", "inject", "global_check")},
    start=(Literal["known", "uniform"], arg("known", description="start at the map's start pose, or anywhere")),
    use_fiducials=(bool, arg(True, description="use the depth fiducials as well as the sonars")),
)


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
        self._skill_params = self.args.skill_params()

    def filter(self) -> ParticleFilter:
        ctx = self.ctx
        pf = ctx.world.filter
        if pf is None:
            from ..skills.localization import ParticleFilter

            a = self.args
            pf = ParticleFilter(robot_map(ctx).walls_grid(), self._skill_params, ctx.rng)
            start = ctx.prior_map.start
            if a.start == "known":
                pf.reset_at((start.x, start.y, start.theta))
            else:
                pf.reset_uniform()
            ctx.world.filter = pf
            ctx.world.lost_since = None
        else:  # made by another leaf (the mission before a switch): it goes on with this leaf's settings
            pf.params = self._skill_params
        pf.grid = robot_map(ctx).walls_grid()  # the map may have grown (but not by towers: no sensor sees one)
        return pf

    def step(self) -> Status:
        from ..skills.sensing import observation_beams, wheel_travel

        ctx = self.ctx
        profile = robot_profile(ctx)
        pf = self.filter()
        enc = ctx.read("encoders")
        last = ctx.world.odometry_from
        ctx.world.odometry_from = enc
        if last is not None:
            pf.predict(*wheel_travel(last, enc, profile), profile.drive.wheel_base)
        frame = ctx.read("camera") if self.args.use_fiducials and ctx.devices.camera is not None else None
        if frame is not None and frame.has_depth:
            ctx.world.depth_frame = frame  # for the mapper, if these readings show a new wall
        # the fiducials are worked out only for a correction (the filter skips one until the robot has moved)
        fiducials = self.args.use_fiducials and pf.correction_due()
        beams = observation_beams(ctx.read("sonars"), frame, profile, fiducials)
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
        from foxglove.channels import PoseInFrameChannel  # only a traced round needs the trace types

        from ...common.messages import pose_in_frame
        from ...common.trace_messages import Particles

        if self._pose_channel is None:
            self._pose_channel = trace.foxglove_channel("/localization/pose", PoseInFrameChannel)
            self._particles_channel = trace.channel("/localization/particles", Particles)
        self._pose_channel.write(t, pose_in_frame(t, float(pose[0]), float(pose[1]), float(pose[2])))
        tick = self.read("tick") or 0
        if tick % 5 == 0:
            self._particles_channel.write(t, Particles(particles=pf.thinned(100)))


class ResetArgs(LeafArgs):
    around_estimate: bool = arg(False, description="spread around the current estimate instead of the whole map")
    spread: float = arg(0.3, unit="m", description="with around_estimate: the spread of the particles", gt=0)
    keep: float = arg(0.5, description="with around_estimate: the share of particles kept where they are", ge=0, le=1)


@register
class ResetLocalization(Leaf):
    """The collision state's reset: by default the document's, particles spread uniformly over the
    free space of the prior map, and the walls the robot mapped forgotten (they were placed by the
    pose now in doubt); with around_estimate, part of them spread around the current estimate and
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
                self._forget_mapped_walls(pf)
                pf.reset_uniform()
        return Status.SUCCESS

    def _forget_mapped_walls(self, pf) -> None:
        rmap = self.ctx.world.robot_map
        if rmap is None or not rmap.segments:
            return
        count = rmap.forget_walls()
        pf.grid = rmap.walls_grid()
        if self.ctx.trace is not None:
            message = f"forgot {count} mapped wall(s): mapped from the pose the reset gives up"
            self.ctx.trace.log(self.ctx.clock.now(), "warning", message, self.name)
