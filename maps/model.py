"""The map model: what the robot is told (the prior map) and what the simulator knows besides.

Obstacles are the prior map's polygons; `hidden_walls` exist in the world but not in the prior map
(simulation truth only). Polygons are stored counter-clockwise whichever way the source had them.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

Colour = Literal["red", "blue", "yellow", "orange", "green"]
COLOURS: tuple[str, ...] = ("red", "blue", "yellow", "orange", "green")
BLOCK_SIZE_M = 0.05
Point = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


MAX_WORLD_M = 50.0  # a side of the world rectangle: 25 M grid cells at 1 cm
MAX_COORDINATE_M = 1000.0


class Bounds(_Strict):
    """The world rectangle; its edges are walls."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @model_validator(mode="after")
    def _positive(self) -> Bounds:
        if self.xmax <= self.xmin or self.ymax <= self.ymin:
            raise ValueError("the world rectangle must have xmax > xmin and ymax > ymin")
        if self.xmax - self.xmin > MAX_WORLD_M or self.ymax - self.ymin > MAX_WORLD_M:
            raise ValueError(
                f"the world is {self.xmax - self.xmin:g} x {self.ymax - self.ymin:g} m; at most {MAX_WORLD_M:g} m"
                " a side is accepted (a map in centimetres or millimetres? convert it to metres)"
            )
        if max(abs(self.xmin), abs(self.ymin), abs(self.xmax), abs(self.ymax)) > MAX_COORDINATE_M:
            raise ValueError(f"the world lies over {MAX_COORDINATE_M:g} m from the origin: move it nearer")
        return self

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin


class Pose(_Strict):
    x: float
    y: float
    theta: float = 0.0


class Site(_Strict):
    """A construction site: where a tower is to be built."""

    x: float
    y: float


class Block(_Strict):
    x: float
    y: float
    colour: Colour
    size: int = Field(1, ge=1, le=2, description="number of 5 cm cubes (2: a double block)")
    theta: float = 0.0


class Fiducial(_Strict):
    """A marker: two stacked coloured balls at a known place."""

    x: float
    y: float
    top_colour: Colour
    bottom_colour: Colour
    top_radius: float = Field(0.055, gt=0)
    bottom_radius: float = Field(0.055, gt=0)


def _ccw(points: list[Point]) -> list[Point]:
    """The points counter-clockwise (reversed as shapely's `orient` does: the first point stays first)."""
    if len(points) < 3:
        raise ValueError("a polygon needs at least 3 points")
    ring = [(float(x), float(y)) for x, y in points]
    twice_area = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1], strict=True))
    if abs(twice_area) / 2 < 1e-8:
        raise ValueError("the polygon has no area (its points are in a line)")
    return ring if twice_area > 0 else [ring[0], *reversed(ring[1:])]


Polygon_ = Annotated[list[Point], AfterValidator(_ccw)]  # counter-clockwise, at least 3 points, some area


class ArenaMap(_Strict):
    """A whole arena. `source` says which file it came from (not written back)."""

    name: str = "arena"
    description: str = ""
    bounds: Bounds
    start: Pose = Pose(x=0.0, y=0.0)
    sites: list[Site] = []
    obstacles: list[Polygon_] = []
    hidden_walls: list[Polygon_] = []
    blocks: list[Block] = []
    fiducials: list[Fiducial] = []
    wall_height: float = Field(0.50, gt=0, description="height of every wall and obstacle (above the camera)")
    source: str = Field("", exclude=True)

    def walls(self, include_hidden: bool) -> list[list[Point]]:
        """Every wall polygon: the prior map's, and the hidden ones when asked (simulation truth)."""
        return self.obstacles + (self.hidden_walls if include_hidden else [])

    def prior(self) -> ArenaMap:
        """What the robot is given: the same map without hidden walls or blocks."""
        return self.model_copy(update={"hidden_walls": [], "blocks": []})
