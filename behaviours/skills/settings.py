"""The localization and planning skills' settings (pydantic models), apart from the numeric code:
a leaf's arguments are built from them when its module loads, so checking a mission needs no numpy."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class LocalizationParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    particles: int = Field(1000, ge=10, le=20000, description="number of particles")
    model: Literal["document", "likelihood"] = Field("document", description="measurement model")
    alpha: float = Field(1.5, gt=0, description="the document model's exponent")
    max_deviation_m: float = Field(0.5, gt=0, description="the document model caps each beam's deviation here")
    sigma_hit: float = Field(
        0.06, gt=0, description="range noise of the likelihood field", json_schema_extra={"unit": "m"}
    )
    z_rand: float = Field(0.1, ge=0, le=1, description="weight of unexplained readings")
    odom_trans: float = Field(0.05, ge=0, description="translation noise per metre travelled")
    odom_rot: float = Field(0.05, ge=0, description="rotation noise per radian turned")
    odom_cross: float = Field(0.02, ge=0, description="rotation noise per metre and translation per radian")
    resample_ratio: float = Field(0.5, gt=0, le=1, description="resample when N_eff < ratio * N")
    estimate: Literal["best", "mean"] = Field("mean", description="best particle or weighted mean")
    bad_fit_m: float = Field(0.25, gt=0, description="the best particle's RMS miss above which no correction")
    inject: bool = Field(False, description="inject random particles when the fit drops (AMCL)")
    lost_spread_m: float = Field(0.6, gt=0, description="a position spread above this counts as lost")
    lost_after_bad_s: float = Field(4.0, gt=0, description="bad fits for this long count as lost")
    explained_m: float = Field(0.08, gt=0, description="a beam whose end point misses the map by more is unexplained")
    lost_unexplained: float = Field(
        0.3, gt=0, le=1, description="a running share of unexplained beams above this is lost"
    )
    footprint_clearance_m: float = Field(0.16, ge=0, description="particles nearer a wall than this are unlikely")
    max_beams: int = Field(12, ge=2, le=200, description="beams used per correction (AMCL's max_beams)")
    anneal: float = Field(0.1, ge=0, le=1, description="likelihood exponent while the cloud is wide (0: off)")
    global_particles: int = Field(5000, ge=10, le=50000, description="particles after a uniform reset")
    obstacle_excuse_s: float = Field(
        4.0, ge=0, description="misses in one direction count as an unmapped obstacle, not lost, this long"
    )
    update_min_m: float = Field(0.06, ge=0, description="correct only after this much travel (AMCL's update_min_d)")
    update_min_rad: float = Field(0.1, ge=0, description="or this much turning (update_min_a)")
    global_check: bool = Field(True, description="when the pose is in doubt, search the whole map alongside")
    doubt_unexplained: float = Field(
        0.5, gt=0, le=1, description="a share of unexplained beams in one update above this puts the pose in doubt"
    )
    check_window_s: float = Field(30.0, gt=0, description="a global check gives up after this long")
    check_min_s: float = Field(8.0, ge=0, description="a global check decides no sooner than this")
    check_margin: float = Field(
        30.0, ge=0, description="log-likelihood by which the search's pose must beat the tracked one to replace it"
    )


class PlannerConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    algorithm: Literal["rrt", "rrtconnect", "rrtstar", "bfs"] = Field("rrt", description="the planner")
    time_budget_s: float = Field(
        0.5,
        gt=0,
        description="OMPL's time to solve (a backstop: it stops at five times this)",
        json_schema_extra={"unit": "s"},
    )
    iterations: int = Field(20000, ge=1, description="OMPL planner iterations (counted, so plans repeat)")
    grid_check_after: int = Field(
        5000, ge=0, description="RRT still unsolved after this many iterations stops if BFS finds no way (0: never)"
    )
    goal_tolerance_m: float = Field(0.05, gt=0)
    check_step_m: float = Field(0.025, gt=0, description="OMPL's motion checking step; under the C-space margin")
    simplify: bool = True
    bfs_resolution_m: float = Field(0.02, gt=0)
    fallback_bfs: bool = Field(True, description="fall back to BFS when RRT fails, times out or OMPL is missing")
