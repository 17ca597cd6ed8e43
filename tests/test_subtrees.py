"""The shared subtrees, each ticked on its own against scripted scenes: the design document's
state-machine testing, once with clean inputs and once with noisy ones (sonar dropouts, dropped
camera frames, wheel slip). The scenes are real simulator worlds set up for one state each: a
block in view, a full hopper away from the site, a robot pinned against a wall."""

import math
import shutil
from pathlib import Path

import pytest

from shelterbot.engine.loader import load_mission
from shelterbot.engine.runner import Engine
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.model import ArenaMap, Block, Bounds, Pose, Site
from shelterbot.sim.faults import Faults
from shelterbot.sim.scoring import score

ROOT = Path(__file__).parent.parent
CLEAN = Faults()
NOISY = Faults(sonar_dropout=0.2, camera_drop=0.2, encoder_slip=0.05)
INPUTS = pytest.mark.parametrize("faults", [CLEAN, NOISY], ids=["clean", "noisy"])

KEYS = """
blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
"""


def one_subtree(tmp_path: Path, body: str, seconds: float = 120, robot: str = "rss2015") -> Path:
    """A mission that localizes and runs `body` (which uses the shared subtrees) once."""
    shutil.copytree(ROOT / "missions" / "shared", tmp_path / "shared")
    mission = tmp_path / "one.yaml"
    children = "\n".join("            " + line for line in body.strip().splitlines())
    mission.write_text(
        f"""
mission: one
robot: {robot}
round: {{duration_s: {seconds}, deploy_before_end_s: 0}}
include: [shared/{"collect" if robot == "rss2015" else "common"}.yaml]
{KEYS}
tree:
  parallel:
    policy: selected
    selected: [under test]
    children:
      - repeat: {{child: {{Localize: {{particles: 600}}}}}}
      - sequence:
          name: under test
          children:
{children}
"""
    )
    return mission


def run(mission: Path, arena: ArenaMap, faults: Faults, seed: int = 1, on_tick=None):
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, seed, faults)
    engine = Engine(loaded, hal, None, seed=seed, prior_map=arena.prior(), on_tick=on_tick)
    return engine.run(), engine, hal


def room(**kw) -> ArenaMap:
    """A 4 x 3 m room with its site in a far corner unless one is given (without one, the site is
    the roomiest point, the middle, and blocks within 0.6 m of a site are a tower's, never taken)."""
    kw.setdefault("sites", [Site(x=3.5, y=2.6)])
    return ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=4.0, ymax=3.0), **kw)


@INPUTS
def test_block_collection_picks_up_a_block_in_view_and_stores_it(tmp_path, faults):
    arena = room(start=Pose(x=1.0, y=1.5, theta=0.0), blocks=[Block(x=1.7, y=1.6, colour="green")])
    mission = one_subtree(tmp_path, "- DetectBlocks\n- subtree: block collection")
    result, engine, hal = run(mission, arena, faults)
    assert result.outcome == "success", result.reason
    assert engine.board.get("blocks_stored") == 1
    assert hal.world.hopper.columns == [["green"], []]


@INPUTS
def test_block_collection_drives_round_a_wall_to_a_block_seen_past_its_end(tmp_path, faults):
    """A block seen 2 m off, past a wall's end: the straight line to it crosses the wall, so the
    subtree plans to face it first instead of servoing into the wall."""
    wall = [(1.6, 1.3), (1.7, 1.3), (1.7, 2.0), (1.6, 2.0)]  # its end 9 cm from the line of sight
    arena = room(
        start=Pose(x=0.8, y=1.5, theta=-0.35),
        obstacles=[wall],
        blocks=[Block(x=2.6, y=0.85, colour="blue")],
    )
    mission = one_subtree(tmp_path, "- DetectBlocks\n- subtree: block collection")
    from shapely.geometry import Point, Polygon

    clearance = []
    result, engine, _hal = run(
        mission, arena, faults, on_tick=lambda e: clearance.append(Polygon(wall).distance(Point(e.hal.world.pose[:2])))
    )
    assert result.outcome == "success", result.reason
    assert engine.board.get("blocks_stored") == 1
    assert min(clearance) > 0.2  # the base (0.19 m to its sides) never touched the wall


def _base(pose, side: float = 0.378):
    """The robot's square base at `pose`, as a shapely polygon."""
    from shapely import affinity
    from shapely.geometry import box

    square = box(-side / 2, -side / 2, side / 2, side / 2)
    return affinity.translate(affinity.rotate(square, pose[2], use_radians=True, origin=(0, 0)), pose[0], pose[1])


@INPUTS
def test_block_collection_goes_round_a_wall_corner_beside_a_near_block(tmp_path, faults):
    """A block 0.7 m off, just past a wall's corner: servoing straight at it from here would bring
    the base's corner into the wall's (traced in arena 1038, bump after bump), so the subtree first
    drives to face it from where the way in is clear."""
    wall = [(0.3, 0.93), (0.93, 0.93), (0.93, 1.05), (0.3, 1.05)]
    arena = room(start=Pose(x=0.55, y=0.43, theta=0.62), obstacles=[wall], blocks=[Block(x=1.2, y=0.89, colour="red")])
    mission = one_subtree(tmp_path, "- DetectBlocks\n- subtree: block collection")
    from shapely.geometry import Polygon

    gaps = []
    result, engine, _hal = run(
        mission, arena, faults, on_tick=lambda e: gaps.append(Polygon(wall).distance(_base(e.hal.world.pose)))
    )
    assert result.outcome == "success", result.reason
    assert engine.board.get("blocks_stored") == 1
    assert min(gaps) > 0.0  # the base never touched the wall


@INPUTS
def test_a_block_seen_before_and_out_of_view_now_is_fetched_and_collected(tmp_path, faults):
    """A block seen once and then left behind (the robot turned away from it): the fetch subtree
    drives back to face it from the block memory alone, and block collection picks it up."""
    arena = room(start=Pose(x=1.0, y=1.5, theta=0.0), blocks=[Block(x=2.4, y=2.0, colour="red")])
    body = """
- DetectBlocks
- Drive: {turn: 1.0, seconds: 3.2}  # about turn: the block is behind now
- inverter: {child: DetectBlocks}
- subtree: fetch a block seen before
- DetectBlocks
- subtree: block collection
"""
    result, engine, hal = run(one_subtree(tmp_path, body, seconds=150), arena, faults)
    assert result.outcome == "success", result.reason
    assert engine.board.get("blocks_stored") == 1
    assert hal.world.hopper.columns == [["red"], []]


@INPUTS
def test_shelter_construction_releases_a_standing_tower_at_the_site(tmp_path, faults):
    arena = room(start=Pose(x=0.8, y=0.8, theta=0.0), sites=[Site(x=3.0, y=2.0)])
    mission = one_subtree(tmp_path, "- set: {blocks_stored: 6, column_counts: [3, 3]}\n- subtree: shelter construction")
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, 2, faults)
    hal.world.hopper.columns = [["red", "green", "blue"], ["yellow", "orange", "red"]]
    result = Engine(loaded, hal, None, seed=2, prior_map=arena.prior()).run()
    assert result.outcome == "success", result.reason
    [tower] = score(hal.world).towers
    assert (tower.blocks, tower.columns) == (6, 2) and tower.distance_to_site_m <= 0.15


@INPUTS
def test_the_collision_state_backs_off_a_wall_and_keeps_the_robot_localized(tmp_path, faults):
    arena = room(start=Pose(x=0.6, y=1.5, theta=math.pi))
    drive_into_the_wall = """
- parallel:
    policy: one
    children:
      - Drive: {forward: 0.15, seconds: 10}
      - retry: {attempts: 1000, child: DetectCollision}
- subtree: collision state
"""
    mission = one_subtree(tmp_path, drive_into_the_wall, seconds=30)
    result, engine, hal = run(mission, arena, faults)
    assert result.outcome == "success", result.reason
    x, y, _ = hal.world.pose
    assert x > 0.3  # backed away
    bump = hal.devices["bumpers"].read()
    assert not (bump.front_left or bump.front_right)
    est = engine.board.get("pose")
    assert math.hypot(est[0] - x, est[1] - y) < 0.1  # the reset spread round the estimate, not the map


@INPUTS
def test_a_far_block_the_robot_cannot_reach_is_refused_at_once(tmp_path, faults):
    """A block seen inside a closed pen: no pose facing it is reachable, so the approach fails at
    once (the mission then gives it a rest) instead of driving at the pen's wall."""
    pen = [(2.5, 1.0), (3.6, 1.0), (3.6, 2.2), (2.5, 2.2)]
    arena = room(start=Pose(x=1.0, y=1.6, theta=0.0), obstacles=[pen])
    mission = one_subtree(tmp_path, "- set: {block_bearing: 0.0, block_distance: 1.93}\n- subtree: get near the block")
    result, _, hal = run(mission, arena, faults)
    assert result.outcome == "failure"
    assert result.time_s < 2
    assert hal.world.pose[0] < 1.1  # it did not set off
