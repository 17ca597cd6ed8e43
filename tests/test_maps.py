"""Maps: every legacy course map loads, the YAML arena format round-trips and reports errors by
line and column, generated arenas are reachable, and the grid's ray casting is right."""

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from shelterbot.common.errors import UserError
from shelterbot.maps.arena_yaml import arena_to_yaml, load_arena_yaml
from shelterbot.maps.generate import generate_arena, reach_report
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
from shelterbot.maps.legacy import load_challenge_map
from shelterbot.maps.model import ArenaMap, Bounds
from shelterbot.maps.segments import SegmentSet
from shelterbot.tools.cli import app

LEGACY = Path(__file__).resolve().parents[2] / "shared" / "reference" / "legacy-maps"
HERE = Path(__file__).parent / "maps"
LEGACY_FILES = sorted(LEGACY.glob("*")) if LEGACY.exists() else []


@pytest.mark.skipif(not LEGACY_FILES, reason="shared/reference/legacy-maps is not beside the repository")
@pytest.mark.parametrize("path", LEGACY_FILES, ids=lambda p: p.name)
def test_every_legacy_map_loads(path):
    arena, notes = load_map(path)
    assert arena.bounds.width > 2 and arena.bounds.height > 2
    assert arena.obstacles
    assert len(arena.sites) == 1  # the robot goal became the construction site
    for poly in arena.obstacles:  # stored counter-clockwise whatever the file had
        area = sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1], strict=True))
        assert area > 0
    if path.name == "global-nav-maze.map":
        assert any("'.35'" in n for n in notes)


@pytest.mark.skipif(not LEGACY_FILES, reason="no legacy maps")
def test_challenge_map_contents():
    arena, _ = load_challenge_map(LEGACY / "challenge_2012.txt")
    assert len(arena.fiducials) == 7 and len(arena.obstacles) == 8 and len(arena.blocks) == 8
    assert arena.fiducials[0].top_colour == "green" and arena.fiducials[0].bottom_colour == "blue"
    assert arena.blocks[6].size == 2
    assert (arena.sites[0].x, arena.sites[0].y) == (2.0574, 0.0)
    arena, _ = load_challenge_map(LEGACY / "challenge_2012.txt", goal_is_site=False)
    assert arena.sites == []


def test_legacy_errors_name_line_and_column():
    with pytest.raises(UserError) as info:
        load_map(HERE / "bad_maze.map")
    d = info.value.diagnostics[0]
    assert (d.location.line, d.location.col, d.kind) == (4, 17, "map-syntax")
    assert "odd number" in d.message
    with pytest.raises(UserError) as info:
        load_map(HERE / "bad_challenge.txt")
    d = info.value.diagnostics[0]
    assert (d.location.line, d.location.col) == (10, 13)
    assert "expected a number, found 'two'" in d.message


def test_yaml_arena_errors_name_line_and_column():
    with pytest.raises(UserError) as info:
        load_arena_yaml(HERE / "bad_arena.yaml")
    got = {(d.location.line, d.location.col, d.kind) for d in info.value.diagnostics}
    assert (4, 30, "bad-value") in got  # the colour purple
    assert (6, 5, "bad-value") in got  # a polygon of two points (the first obstacle)


def test_arena_yaml_round_trips(tmp_path):
    arena = generate_arena(7)
    path = tmp_path / "a.yaml"
    path.write_text(arena_to_yaml(arena))
    again = load_arena_yaml(path)
    assert again.model_dump() == arena.model_dump()


@pytest.mark.parametrize("seed", range(6))
def test_generated_arenas_are_like_the_challenge_and_reachable(seed):
    arena = generate_arena(seed)
    assert arena.bounds.width == pytest.approx(4.6) and arena.bounds.height == pytest.approx(3.0)
    assert 5 <= len(arena.obstacles) <= 10
    assert 10 <= len(arena.blocks) <= 17
    assert 1 <= len(arena.hidden_walls) <= 3
    assert arena.fiducials and arena.sites
    assert reach_report(arena) == []
    assert generate_arena(seed).model_dump() == arena.model_dump()


def test_reach_report_finds_an_unreachable_block():
    arena = generate_arena(1)
    boxed = arena.model_copy(
        update={"blocks": [*arena.blocks, arena.blocks[0].model_copy(update={"x": 0.01, "y": 0.01})]}
    )
    assert any("cannot be reached" in p for p in reach_report(boxed))


def test_grid_and_exact_casts_agree_in_a_box():
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=4, ymax=3), obstacles=[[(2, 1), (2.5, 1), (2.5, 2), (2, 2)]])
    grid = OccupancyGrid.from_map(arena, include_hidden=True)
    seg = SegmentSet.from_map(arena, include_hidden=True)
    angles = np.linspace(-math.pi, math.pi, 720)
    exact = seg.cast(1.0, 1.5, angles, 6.0)
    approx = grid.cast(1.0, 1.5, angles, 6.0)
    assert exact[360] == pytest.approx(1.0, abs=1e-4)  # straight ahead to the obstacle's face at x = 2
    assert np.median(np.abs(approx - exact)) < 0.02
    assert np.percentile(np.abs(approx - exact), 95) < 0.05


def test_map_commands(tmp_path):
    runner = CliRunner()
    out = tmp_path / "arena.yaml"
    assert runner.invoke(app, ["map", "generate", "--seed", "3", "-o", str(out)]).exit_code == 0
    assert load_arena_yaml(out).name == "generated-3"
    png = tmp_path / "arena.png"
    assert runner.invoke(app, ["map", "show", str(out), "-o", str(png)]).exit_code == 0
    assert png.read_bytes().startswith(b"\x89PNG")
    shown = runner.invoke(app, ["map", "show"])
    assert shown.exit_code == 0 and "default" in shown.stdout
    bad = runner.invoke(app, ["map", "show", str(HERE / "bad_maze.map")])
    assert bad.exit_code == 2 and "bad_maze.map:4:17: error:" in bad.stderr
    if LEGACY_FILES:
        conv = tmp_path / "c.yaml"
        assert (
            runner.invoke(app, ["map", "convert", str(LEGACY / "construction_map_2012.txt"), "-o", str(conv)]).exit_code
            == 0
        )
        assert len(load_arena_yaml(conv).blocks) == 17


def test_compiled_and_numpy_casts_agree():
    arena = generate_arena(4)
    grid = OccupancyGrid.from_map(arena, include_hidden=True)
    rng = np.random.default_rng(0)
    free = np.argwhere(grid.distance > 0.1)
    pick = free[rng.integers(0, len(free), 5000)]
    x, y = grid.cell_centre(pick[:, 0], pick[:, 1])
    angle = rng.uniform(-math.pi, math.pi, 5000)
    compiled, plain = grid.cast(x, y, angle, 6.0), grid.cast_numpy(x, y, angle, 6.0)
    assert np.percentile(np.abs(compiled - plain), 99) <= grid.resolution
    # a sensor's few rays are cast on one thread, many on several: the same distances either way
    assert np.array_equal(
        compiled,
        np.concatenate([grid.cast(x[k : k + 50], y[k : k + 50], angle[k : k + 50], 6.0) for k in range(0, 5000, 50)]),
    )


@pytest.mark.parametrize(
    "family", ["classic", "s-corridor", "rooms", "pillars", "dead-ends", "corners", "block-at-start", "challenge-2015"]
)
def test_every_arena_family_gives_reachable_arenas_the_same_for_the_same_seed(family):
    from shelterbot.maps.families import generate
    from shelterbot.maps.generate import reach_report

    for seed in (11, 12):
        arena = generate(family, seed)
        assert reach_report(arena) == [] and len(arena.blocks) >= 10 and arena.sites
        assert arena == generate(family, seed)
        if family not in ("classic", "block-at-start", "challenge-2015"):
            assert 3.0 <= arena.bounds.width <= 6.0 and 3.0 <= arena.bounds.height <= 5.0


def test_the_families_make_the_shapes_they_are_named_for():
    from shelterbot.maps.families import generate

    s = generate("s-corridor", 5)
    bottom, top = sorted(s.obstacles, key=lambda p: min(y for _, y in p))
    height = s.bounds.height
    assert min(y for _, y in bottom) == 0.0 and max(y for _, y in bottom) > 0.55 * height  # from the bottom
    assert max(y for _, y in top) == height and min(y for _, y in top) < 0.45 * height  # from the top
    corners = generate("corners", 5)
    b = corners.bounds
    in_corner = [
        k for k in corners.blocks
        if 0.15 <= min(k.x - b.xmin, b.xmax - k.x) <= 0.2 and 0.15 <= min(k.y - b.ymin, b.ymax - k.y) <= 0.2
    ]  # fmt: skip
    assert len(in_corner) >= 2
    at_start = generate("block-at-start", 5)
    assert any(abs(k.x - at_start.start.x) < 1e-6 and abs(k.y - at_start.start.y) < 1e-6 for k in at_start.blocks)


def test_map_generate_takes_a_family_and_refuses_an_unknown_one():
    result = CliRunner().invoke(app, ["map", "generate", "--family", "rooms", "--seed", "2"])
    assert result.exit_code == 0 and "name: rooms-2" in result.output
    result = CliRunner().invoke(app, ["map", "generate", "--family", "room"])
    assert result.exit_code == 2 and "did you mean 'rooms'" in result.output
