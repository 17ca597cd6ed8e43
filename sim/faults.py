"""Fault injection, set per run. Off by default, apart from the realistic noise the sensor models
always have. A spec string such as `sonar_dropout=0.2,kidnap_at_s=120` sets them from the command line."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..common.errors import UserError, did_you_mean


class Faults(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    sonar_dropout: float = Field(0.0, ge=0, le=1, description="extra chance that a sonar reading is lost")
    encoder_slip: float = Field(0.0, ge=0, le=1, description="standard deviation of wheel slip, as a fraction")
    camera_drop: float = Field(0.0, ge=0, le=1, description="chance that a camera frame is dropped")
    grasp_failure: float = Field(0.0, ge=0, le=1, description="chance that a good grasp still fails")
    kidnap_at_s: float | None = Field(None, ge=0, description="teleport the robot to a random free pose then")
    lighting: float = Field(0.15, ge=0, le=1, description="frame-to-frame brightness variation (realistic noise)")
    camera_realism: float = Field(
        0.0,
        ge=0,
        le=1,
        description="how hard the camera is: 0 plain renders, 1 as hard as real frames (textures, clutter,"
        " light gradients, white-balance casts, exposure, motion blur, grain)",
    )
    extra_wall: bool = Field(
        False, description="close a corridor of the prior map with a wall the robot is not told of"
    )
    push_blocks_at_s: float | None = Field(None, ge=0, description="then push every loose block 0.25-0.5 m away")

    @classmethod
    def parse(cls, spec: str | None) -> Faults:
        """Faults from `name=value,name=value` (an empty spec: none)."""
        if not spec:
            return cls()
        values: dict[str, object] = {}
        for part in spec.split(","):
            name, sep, value = part.partition("=")
            name = name.strip()
            if name not in cls.model_fields:
                hint = did_you_mean(name, cls.model_fields) or f"faults: {', '.join(cls.model_fields)}"
                raise UserError.single("--faults", "bad-faults", f"bad fault '{part.strip()}'", hint)
            field = cls.model_fields[name]
            if not sep and field.annotation is bool:
                value = "true"  # a switch named alone is on
            elif not sep:
                what = f"fault '{name}' needs a value: {name}=VALUE"
                raise UserError.single("--faults", "bad-faults", what, field.description or "")
            values[name] = value.strip()
        try:
            return cls.model_validate(values)
        except ValidationError as exc:
            first = exc.errors()[0]
            raise UserError.single("--faults", "bad-faults", f"{first['loc'][0]}: {first['msg']}") from None


def corridor_wall(arena, rng, tries: int = 300):
    """The arena with one more hidden wall, 5 cm thick, closing a corridor (a free passage under
    1.1 m wide between two walls) where everything stays reachable some other way; the arena as
    it was when no corridor qualifies."""
    import math

    import numpy as np

    from ..maps.generate import reach_report
    from ..maps.grid import OccupancyGrid

    grid = OccupancyGrid.from_map(arena, include_hidden=True)
    free = np.argwhere(grid.distance > 0.3)
    b = arena.bounds
    for _ in range(tries if len(free) else 0):
        i, j = free[rng.integers(0, len(free))]
        x, y = (float(v) for v in grid.cell_centre(i, j))
        if (
            min((math.hypot(x - s.x, y - s.y) for s in arena.sites), default=math.inf) < 0.8
            or math.hypot(x - arena.start.x, y - arena.start.y) < 0.8
        ):
            continue
        angles = np.linspace(0, math.pi, 12, endpoint=False)
        ahead = grid.cast(np.full(12, x), np.full(12, y), angles, 2.0).astype(float)
        behind = grid.cast(np.full(12, x), np.full(12, y), angles + math.pi, 2.0).astype(float)
        widths = ahead + behind
        k = int(np.argmin(widths))
        if widths[k] > 1.1:
            continue
        a = float(angles[k])
        ux, uy, nx, ny = math.cos(a), math.sin(a), -math.sin(a) * 0.025, math.cos(a) * 0.025
        x0, y0 = x - ux * (behind[k] + 0.03), y - uy * (behind[k] + 0.03)
        x1, y1 = x + ux * (ahead[k] + 0.03), y + uy * (ahead[k] + 0.03)
        wall = [(x0 - nx, y0 - ny), (x1 - nx, y1 - ny), (x1 + nx, y1 + ny), (x0 + nx, y0 + ny)]
        wall = [
            (round(min(max(float(px), b.xmin), b.xmax), 4), round(min(max(float(py), b.ymin), b.ymax), 4))
            for px, py in wall
        ]
        candidate = arena.model_copy(update={"hidden_walls": [*arena.hidden_walls, wall]})
        try:
            candidate = type(arena).model_validate(candidate.model_dump())
        except Exception:
            continue
        if any(_covers(wall, blk.x, blk.y) for blk in arena.blocks):
            continue
        if not reach_report(candidate):
            return candidate
    return arena


def _covers(polygon, x: float, y: float, margin: float = 0.08) -> bool:
    from shapely.geometry import Point, Polygon

    return Polygon(polygon).buffer(margin).contains(Point(x, y))
