"""Navigation in the simulator: path following, replanning after a stray, collision detection and
recovery, and the exploration mission."""

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from shelterbot.behaviours.leaves.access import robot_map
from shelterbot.behaviours.leaves.places import TOWER_HALF_BARE_M, TOWER_HALF_M, cspace
from shelterbot.behaviours.skills.block_memory import CONTACT, CONTACT_MEMORY_S, BlockMemory
from shelterbot.behaviours.skills.control import FollowerParams, PathFollower, Pid, wheel_speeds
from shelterbot.behaviours.skills.mapping import point_segment_distance
from shelterbot.behaviours.skills.planning import CSpace, PlannerConfig, plan
from shelterbot.engine.loader import load_mission
from shelterbot.engine.runner import Engine
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
from shelterbot.maps.model import ArenaMap, Bounds, Pose

RSS = load_profile("rss2015")
EXAMPLES = Path(__file__).parent.parent / "missions" / "examples"


def follow(hal, path, shove_at=None, limit_s=60.0, poses=None):
    """Follow `path` on the true pose; returns the follower's final state and the follower. Each pose
    the follower is given goes into `poses`, if given."""
    world = hal.world
    follower = PathFollower(path, FollowerParams(), Pid(2.0, 0, 0.1), Pid(0.8))
    d = RSS.drive
    for tick in range(int(limit_s * 10)):
        if shove_at is not None and tick == shove_at:
            x, y, th = world.pose
            world.set_pose(x - 0.3 * math.sin(th), y + 0.3 * math.cos(th), th)  # pushed 0.3 m sideways
        if poses is not None:
            poses.append(world.pose)
        forward, turn, state = follower.command(world.pose, 0.1)
        if state != "running":
            hal.devices["drive"].stop()
            return state, follower
        hal.devices["drive"].set_velocity(*wheel_speeds(forward, turn, d.wheel_base, d.wheel_radius))
        hal.clock.sleep_until((tick + 1) * 0.1)
    return "timeout", follower


def test_path_following_reaches_the_goal_close_to_the_path():
    arena, _ = load_map()
    arena = arena.model_copy(update={"blocks": []})
    hal = make_sim_hal(arena, RSS, 0)
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=True), RSS.footprint_side)
    start = hal.world.pose
    goal = (arena.sites[0].x, arena.sites[0].y, 0.0)
    result = plan(cspace, start, goal, PlannerConfig())
    assert result.ok
    state, follower = follow(hal, result.path)
    assert state == "done"
    x, y, _ = hal.world.pose
    assert math.hypot(x - goal[0], y - goal[1]) < 0.08
    assert np.mean(follower.deviations) < 0.05 and max(follower.deviations) < 0.2  # the document's waypoint test


def test_a_strayed_robot_replans_and_still_arrives():
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=0.6, y=1.5))
    hal = make_sim_hal(arena, RSS, 0)
    cspace = CSpace(OccupancyGrid.from_map(arena, include_hidden=True), RSS.footprint_side)
    goal = (4.3, 1.5, 0.0)
    first = plan(cspace, hal.world.pose, goal, PlannerConfig())
    state, _ = follow(hal, first.path, shove_at=40)
    assert state == "strayed"
    second = plan(cspace, hal.world.pose, goal, PlannerConfig())
    assert second.ok
    state, _ = follow(hal, second.path)
    assert state == "done"
    assert math.hypot(hal.world.pose[0] - goal[0], hal.world.pose[1] - goal[1]) < 0.08


def drive_time(path, limit_s=60.0):
    """Follow `path` on an open floor: seconds taken, final state, final pose, and the farthest the
    robot came from the path (its polyline)."""
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=4), start=Pose(x=0.5, y=0.5))
    hal = make_sim_hal(arena, RSS, 0)
    poses = []
    state, _ = follow(hal, path, limit_s=limit_s, poses=poses)
    hal.devices["drive"].stop()
    legs = list(itertools.pairwise(path))
    widest = max(min(point_segment_distance(pose[:2], a, b) for a, b in legs) for pose in poses)
    return hal.clock.now(), state, hal.world.pose, widest


def test_a_path_bending_gently_is_driven_without_stopping_at_each_waypoint():
    # 2.4 m in 12 legs of 0.2 m, each turning 0.1 rad: slowing for every waypoint took 21 s
    points, heading, (x, y) = [(0.5, 0.5, 0.0)], 0.0, (0.5, 0.5)
    for _ in range(12):
        x, y = x + 0.2 * math.cos(heading), y + 0.2 * math.sin(heading)
        points.append((x, y, 0.0))
        heading += 0.1
    seconds, state, pose, widest = drive_time(points)
    assert state == "done"
    assert math.hypot(pose[0] - x, pose[1] - y) < 0.08
    assert seconds < 2.4 / 0.3 + 3.0  # at top speed but for the start and the stop at the end
    assert widest < 0.03


def test_the_robot_brakes_for_the_end_of_a_path_instead_of_creeping_up_to_it():
    seconds, state, pose, _ = drive_time([(0.5, 0.5, 0.0), (2.0, 0.5, 0.0)])
    assert state == "done"
    assert math.hypot(pose[0] - 2.0, pose[1] - 0.5) < 0.08
    assert seconds <= 1.5 / 0.3 + 0.5  # the distance PID alone crept up to it: 5.9 s


def test_a_sharp_corner_is_still_turned_on_the_spot():
    corner = [(0.5, 0.5, 0.0), (2.0, 0.5, 0.0), (2.0, 2.0, 0.0)]
    _, state, pose, widest = drive_time(corner)
    assert state == "done"
    assert math.hypot(pose[0] - 2.0, pose[1] - 2.0) < 0.08
    assert widest < 0.05  # it stops at the corner rather than swinging wide of it


def test_collision_recovery_frees_a_robot_driven_into_a_corner(tmp_path):
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=4, ymax=3), start=Pose(x=0.6, y=0.6, theta=-2.36))
    mission = tmp_path / "corner.yaml"
    mission.write_text(
        """
mission: corner
round: {duration_s: 30}
blackboard:
  collision: {type: bool}
tree:
  sequence:
    children:
      - parallel:
          policy: one
          children:
            - Drive: {forward: 0.2, seconds: 10}
            - retry: {attempts: 1000, child: DetectCollision}  # until it hits something
      - RecoverFromCollision
"""
    )
    hal = make_sim_hal(arena, RSS, 3)
    engine = Engine(load_mission(mission), hal, None, seed=3, prior_map=arena.prior())
    result = engine.run()
    assert result.outcome == "success"
    x, y, _ = hal.world.pose
    assert min(x, y) > 0.3  # backed out of the corner it was pinned in
    bump = hal.devices["bumpers"].read()
    assert not (bump.front_left or bump.front_right)


def test_the_exploration_mission_reaches_its_goals():
    arena, _ = load_map()
    arena = arena.model_copy(update={"blocks": []})  # blocks are collected, not avoided: issue 6's mission
    mission = load_mission(EXAMPLES / "explore.yaml", {"goals": "3"})
    hal = make_sim_hal(arena, mission.robot, 0)
    engine = Engine(mission, hal, None, seed=0, prior_map=arena.prior(), duration_s=480)
    result = engine.run()
    assert result.outcome == "success", result
    assert engine.board.get("goals_reached") == 3
    pose = engine.board.get("pose")
    assert math.hypot(pose[0] - hal.world.pose[0], pose[1] - hal.world.pose[1]) < 0.08


WALL_MISSIONS = {
    "reflexive": "  FollowWall: {target: 0.2}\n",
    "map-informed": """  parallel:
    policy: all
    children:
      - repeat: {child: {Localize: {particles: 500}}}
      - FollowWallMapped: {target: 0.2}
""",
}


WALL_ROOM = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=2), start=Pose(x=1.5, y=1.0, theta=0.0))


LOCALIZE_KEYS = """\
  pose: {type: pose}
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
"""  # the blackboard keys Localize writes


def _wall_mission(tmp_path, variant: str, duration_s: int) -> Path:
    """A mission file that runs one WALL_MISSIONS variant for `duration_s`."""
    mission = tmp_path / "wall.yaml"
    mission.write_text(
        f"""
mission: wall
round: {{duration_s: {duration_s}}}
blackboard:
  wall_state: {{type: str}}
{LOCALIZE_KEYS}tree:
"""
        + WALL_MISSIONS[variant]
    )
    return mission


def _released_tower(tx: float, ty: float, world, gaps: list):
    """An on_tick that puts a released tower at (tx, ty) as DeployTower leaves it (in the robot's map
    and its list of towers: no sensor sees one), then appends each tick's gap from the bare footprint
    to the tower as it stands to `gaps` (negative: the base is in it)."""

    def tick(engine):
        if not engine.ctx.world.released_towers:
            engine.ctx.world.released_towers.append((tx, ty, 0.0))
            r = TOWER_HALF_M
            robot_map(engine.ctx).add_obstacle([(tx - r, ty - r), (tx + r, ty - r), (tx + r, ty + r), (tx - r, ty + r)])
        x, y, th = world.pose
        o = cspace(engine.ctx).without_margin().outline
        px = x + math.cos(th) * o[:, 0] - math.sin(th) * o[:, 1]
        py = y + math.sin(th) * o[:, 0] + math.cos(th) * o[:, 1]
        gaps.append(float(np.maximum(np.abs(px - tx), np.abs(py - ty)).min()) - TOWER_HALF_BARE_M)

    return tick


def test_the_wall_follower_does_not_swing_its_hopper_into_a_tower_beside_it(tmp_path):
    """A tower the robot released stands just behind and left of where the follower turns at the
    room's first corner (as in a traced round that lost a column): the turn must not sweep the
    footprint, hopper and all, through it. No sensor sees a tower; only the robot's map has it."""
    loaded = load_mission(_wall_mission(tmp_path, "map-informed", 40))
    hal = make_sim_hal(WALL_ROOM, loaded.robot, 0)
    world = hal.world
    gaps = []  # 0.26 m beside the straight run, 0.14 m behind the turn
    Engine(loaded, hal, None, prior_map=WALL_ROOM.prior(), on_tick=_released_tower(2.33, 1.26, world, gaps)).run()
    assert min(gaps) > 0.0  # without the guard the hopper's corner went 4.7 cm into it
    x, y, _ = world.pose
    assert math.hypot(x - 1.5, y - 1.0) > 0.5  # and it went on round the room


def _beside_localization(tmp_path, duration_s: int, child: str) -> Path:
    """A mission file that runs `child` (one line of YAML) beside the particle filter for `duration_s`."""
    mission = tmp_path / "beside_localization.yaml"
    mission.write_text(
        f"""
mission: beside localization
round: {{duration_s: {duration_s}}}
blackboard:
{LOCALIZE_KEYS}  collision: {{type: bool}}
tree:
  parallel:
    policy: all
    children:
      - repeat: {{child: {{Localize: {{particles: 500}}}}}}
      - {child}
"""
    )
    return mission


def test_a_collision_recovery_beside_a_tower_turns_only_as_far_as_clears_it(tmp_path):
    """A tower the robot released stands just left of it: turning either way would sweep the base's
    corner or the hopper through it, so the recovery's turn stops short (the primary, blocked after a
    pickup beside its tower on challenge_2015, turned its random half-turn anyway and felled it)."""
    loaded = load_mission(_beside_localization(tmp_path, 15, "repeat: {child: {RecoverFromCollision: {back_up: 0.0}}}"))
    hal = make_sim_hal(WALL_ROOM, loaded.robot, 0)
    gaps = []
    Engine(loaded, hal, None, prior_map=WALL_ROOM.prior(), on_tick=_released_tower(1.5, 1.33, hal.world, gaps)).run()
    assert min(gaps) > 0.0


def test_a_robot_too_near_a_wall_to_turn_backs_up_to_where_it_can_and_then_finds_a_plan(tmp_path):
    """A wall 0.24 m beside the robot's centre leaves it no turn on the spot of 0.6 rad either way: the
    recovery backs up along its heading until the planner can turn it any way (the two-towers example stood
    at such a pose for 500 s, turning a few degrees to and fro and planning in vain)."""
    from shelterbot.behaviours.leaves.collisions import turns_freely

    wall = [(1.33, 1.24), (2.22, 1.24), (2.22, 1.33), (1.33, 1.33)]  # 0.24 m to the left of the robot
    ahead = [(2.13, 0.88), (2.22, 0.88), (2.22, 1.24), (2.13, 1.24)]  # and 0.63 m ahead
    room = WALL_ROOM.model_copy(update={"obstacles": [wall, ahead]})
    tail = (RSS.hopper.rear_x, RSS.hopper.half_width)
    space = CSpace(OccupancyGrid.from_map(room, include_hidden=False), RSS.footprint_side, tail=tail)
    goal = (1.5, 0.4, 0.0)
    assert not any(plan(space, (x, 1.0, 0.0), goal, PlannerConfig(), seed=1).ok for x in (1.5, 1.4))  # nor 0.1 m back
    recovery = "sequence: {memory: true, children: [RecoverFromCollision: {back_up: 0.1}, wait: 30]}"
    loaded = load_mission(_beside_localization(tmp_path, 8, recovery))
    hal = make_sim_hal(room, loaded.robot, 0)
    Engine(loaded, hal, None, prior_map=room.prior()).run()
    x, y, th = hal.world.pose
    assert turns_freely(space, x, y) and x > 1.0  # backed up 0.35 m or so, no farther than it had to
    assert plan(space, (x, y, th), goal, PlannerConfig(), seed=1).ok


@pytest.mark.parametrize("variant", list(WALL_MISSIONS))
def test_wall_following_goes_round_a_room_at_20_cm(tmp_path, variant):
    mission = _wall_mission(tmp_path, variant, 80)
    arena = WALL_ROOM
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, 0)
    world = hal.world
    engine = Engine(loaded, hal, None, prior_map=arena.prior())
    samples = []
    step_until = world.step_until

    def in_a_corner(x, y):  # within 0.7 m of two walls of the 3 x 2 m room
        return min(x, 3 - x) < 0.7 and min(y, 2 - y) < 0.7

    def watch(t):  # the true distance from the robot's left side to the nearest wall, each tick
        step_until(t)
        x, y, th = world.pose
        lx, ly = x - 0.189 * math.sin(th), y + 0.189 * math.cos(th)
        samples.append((x, y, min(lx, 3 - lx, ly, 2 - ly), engine.board.get("wall_state")))

    hal.clock._advance = watch
    engine.run()
    aligned = np.array([d for _, _, d, state in samples if state == "align with wall"])
    assert len(aligned) > 0.6 * len(samples)
    assert abs(np.median(aligned) - 0.2) < 0.03
    # along a wall, away from the corners (where it turns and settles on the next wall), it holds
    # 20 cm; the share of all aligned samples within 5 cm is 0.79-0.8+ by host, corners and all
    along = np.array([d for x, y, d, state in samples if state == "align with wall" and not in_a_corner(x, y)])
    assert len(along) > 0.4 * len(samples)
    assert np.mean(np.abs(along - 0.2) < 0.05) > 0.9
    assert min(d for _, _, d, _ in samples) > 0.1  # never near touching, at the corners either
    xs, ys = np.array([s[0] for s in samples]), np.array([s[1] for s in samples])
    assert xs.min() < 0.5 and xs.max() > 2.5 and ys.min() < 0.5 and ys.max() > 1.5  # all the way round


def _width(square) -> float:
    return max(x for x, _ in square) - min(x for x, _ in square)


def test_what_the_bumper_met_is_kept_while_the_camera_sees_no_block_there_and_a_block_is_not():
    """A wall's end the robot's corner met is no block, so the camera looking at the spot and seeing
    none must not wipe it (replanning without it drove into it again: traced); a block the camera
    should see again but does not is gone after a few looks. The contact expires in its own time."""
    memory = BlockMemory()
    memory.observe((0.0, 0.0, 0.0), [(0.8, 0.0, CONTACT), (0.8, 0.5, "red")], 0.0, 0.0)
    for k in range(10):  # the camera faces both from 0.8-0.95 m and sees neither
        memory.observe((0.0, 0.0, 0.3), [], 1.0 + 0.1 * k, 0.5)
    assert [b.colour for b in memory.blocks] == [CONTACT]
    assert _width(memory.obstacles()[0]) > 0.1  # where along the bumper it was is unknown
    memory.observe((0.0, 0.0, 0.3), [], CONTACT_MEMORY_S + 1.0, 0.5)
    assert memory.blocks == []


def test_a_block_pushed_along_by_the_bumper_leaves_one_contact_not_a_fence():
    """A block too near to see, pushed 5 cm at each of ten bumps along one line: only where it is
    now stays a contact (a contact at every bump fenced the robot in with a full hopper: traced)."""
    memory = BlockMemory()
    for k in range(10):
        memory.observe((0.0, 0.0, 0.0), [(0.5 + 0.05 * k, 0.0, CONTACT)], float(k), 0.0)
    assert [(round(b.x, 2), b.colour) for b in memory.blocks] == [(0.95, CONTACT)]
    memory.observe((0.0, 0.0, 0.0), [(0.95, 0.6, CONTACT)], 11.0, 0.0)  # something else, elsewhere
    assert len(memory.blocks) == 2


@pytest.mark.parametrize("variant", list(WALL_MISSIONS))
def test_the_map_informed_wall_follower_keeps_off_a_tower_the_robot_built(tmp_path, variant):
    """No sonar sees a tower, so a tower standing by a wall is in the reflexive follower's way; the
    map-informed one has it in the robot's map (DeployTower puts it there) and treats it as a wall
    ahead (a localized robot following a wall drove into its own: traced)."""
    mission = _wall_mission(tmp_path, variant, 60)
    arena = WALL_ROOM
    tower = (1.5, 0.3)  # by the bottom wall, where the robot follows it at 20 cm
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, 0)
    nearest = []

    def watch(engine):
        if not nearest:  # as DeployTower puts it in the map: the tower's half-width, and a little
            x, y, r = *tower, 0.09
            robot_map(engine.ctx).add_obstacle([(x - r, y - r), (x + r, y - r), (x + r, y + r), (x - r, y + r)])
        x, y, th = hal.world.pose
        dx, dy = tower[0] - x, tower[1] - y  # the tower in the robot's frame
        along, across = dx * math.cos(th) + dy * math.sin(th), -dx * math.sin(th) + dy * math.cos(th)
        nearest.append(max(abs(along), abs(across)) - 0.189)  # <= 0.05: the base is over the tower

    Engine(loaded, hal, None, prior_map=arena.prior(), on_tick=watch).run()
    if variant == "map-informed":
        assert min(nearest) > 0.05  # passed it, clear of its 10 cm width
    else:
        assert min(nearest) < 0.05  # what the map-informed follower avoids


@pytest.mark.parametrize("tower", [(1.25, 1.2), (1.4, 1.35), (1.2, 1.3)])
def test_the_map_informed_follower_turning_round_a_walls_end_does_not_arc_into_a_tower_there(tmp_path, tower):
    """The follower arcs round a wall's end once its left sonars lose the wall; a tower the robot
    built just beyond the end is in that arc, and no sonar sees it (dead-ends 9020 lost a column so).
    The map-informed follower reads a tower on its left as a wall there, as it reads one ahead."""

    peninsula = [(1.45, 0.0), (1.55, 0.0), (1.55, 1.0), (1.45, 1.0)]  # up from the bottom wall, to y = 1
    arena = ArenaMap(
        bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=2),
        obstacles=[peninsula],
        start=Pose(x=2.0, y=0.6, theta=math.pi / 2),
    )
    loaded = load_mission(_wall_mission(tmp_path, "map-informed", 40))
    hal = make_sim_hal(arena, loaded.robot, 0)
    gaps = []
    Engine(loaded, hal, None, prior_map=arena.prior(), on_tick=_released_tower(*tower, hal.world, gaps)).run()
    assert min(gaps) > 0.02  # reading only the sonars, the hopper or a corner went 1-2 cm into it


def test_loose_blocks_round_the_goal_do_not_make_the_planner_drive_through_a_contact_on_the_way():
    """Blocks lying round the site make its approach pose collide, and planning round all remembered
    blocks then fell back to a plan through every one of them: arena 1015 bumped the same block on
    the way 40 times in 250 s. The blocks round the goal are left out; the one on the way is not."""
    from shelterbot.behaviours.leaves.access import block_memory
    from shelterbot.behaviours.leaves.places import cspace_with_blocks
    from shelterbot.engine.blackboard import Blackboard
    from shelterbot.engine.context import Devices, RunContext

    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=4.0, ymax=3.0), start=Pose(x=0.6, y=1.5, theta=0.0))
    hal = make_sim_hal(arena, RSS, 0)
    ctx = RunContext(Blackboard([]), hal.clock, RSS, Devices.of(hal.devices), prior_map=arena.prior())
    start, goal = (0.6, 1.5, 0.0), (3.2, 1.5, 0.0)
    round_goal = [(3.2, 1.75, "red"), (3.45, 1.5, "green"), (3.2, 1.25, "blue")]
    block_memory(ctx).observe(start, [*round_goal, (1.9, 1.5, CONTACT)], 0.0, 0.0)
    assert not cspace_with_blocks(ctx, start, None).valid(*goal)  # every block in: the goal collides
    result = plan(cspace_with_blocks(ctx, start, goal), start, goal, PlannerConfig(algorithm="rrt"), seed=1)
    assert result.ok, result.reason
    points = np.array([p[:2] for p in result.path])
    dense = np.concatenate([np.linspace(a, b, 20) for a, b in itertools.pairwise(points)])
    assert np.hypot(dense[:, 0] - 1.9, dense[:, 1] - 1.5).min() > 0.2  # round the contact, not into it


def test_servoing_on_stops_short_of_a_tower_standing_beside_the_block():
    """block-at-start 9007: a block 0.26 m from the first tower was servoed at, and the base's corner
    knocked a column of the tower over."""
    from shelterbot.behaviours.leaves.places import tower_in_the_way

    half = RSS.footprint_side / 2
    tower = [(3.6, 0.86, 0.0)]
    assert tower_in_the_way((3.0, 0.68, 0.0), 0.6, half, tower)  # 0.18 m to the side of the line driven
    assert not tower_in_the_way((3.0, 0.3, 0.0), 0.6, half, tower)  # 0.56 m to the side: the base passes
    assert not tower_in_the_way((3.0, 0.68, math.pi), 0.6, half, tower)  # behind the robot
    assert not tower_in_the_way((2.0, 0.86, 0.0), 0.6, half, tower)  # too far ahead to reach


PLAN_TO_A_GOAL = """
mission: go round the divider
robot: rss2015
round: {duration_s: 90}
blackboard:
  pose: {type: pose}
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  goal: {type: pose}
  path: {type: path}
  planner: {type: str}
  plan_failures: {type: int, default: 0}
  strayed: {type: bool}
  blocked: {type: bool}
tree:
  parallel:
    policy: selected
    selected: [go]
    children:
      - repeat: {child: {Localize: {particles: 600}}}
      - sequence:
          name: go
          children:
            - set: {goal: [3.2, 1.0, 0.0]}
            - wait: 0.5
            - PlanPath: {planner: rrt}
            - FollowPath: {max_speed: 0.3}
"""


def test_walls_mapped_from_a_wrong_pose_that_cut_the_goal_off_are_forgotten(tmp_path):
    """A wall the robot mapped from a wrong pose (after a kidnap, before the global check found it)
    closed the only way to the site for the rest of a round: 'the goal is not reachable on the
    grid' at every plan, 250 s. The prior map has a way, so the mapped walls go, and it drives there."""
    divider = [(1.95, 0.0), (2.05, 0.0), (2.05, 2.0), (1.95, 2.0)]  # the way round is at y 2-3
    arena = ArenaMap(
        bounds=Bounds(xmin=0, ymin=0, xmax=4, ymax=3), obstacles=[divider], start=Pose(x=0.8, y=1.0, theta=0.0)
    )
    mission = tmp_path / "go.yaml"
    mission.write_text(PLAN_TO_A_GOAL)
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, 0)

    maps = []

    def phantom(engine):  # mapped from a wrong pose: across the gap above the divider
        if not maps:
            maps.append(robot_map(engine.ctx))
            maps[0].add_points(np.array([[2.0, 2.0 + 0.05 * k] for k in range(21)]), 0.04)
            assert maps[0].segments

    result = Engine(loaded, hal, None, seed=0, prior_map=arena.prior(), on_tick=phantom).run()
    assert result.outcome == "success", result
    x, y, _ = hal.world.pose
    assert math.hypot(x - 3.2, y - 1.0) < 0.1
    assert maps[0].segments == []  # and the real walls are all in the prior: nothing was mapped again


def test_a_filter_made_by_the_mission_before_a_switch_goes_on_with_the_new_missions_settings(tmp_path):
    """Regression: after a switch the fallback's Localize kept the primary's filter with the primary's
    settings (its global check off in the sabotage test), so the fallback could not find itself."""
    mission_file = _wall_mission(tmp_path, "map-informed", 3)
    text = mission_file.read_text()
    mission_file.write_text(text.replace("{particles: 500}", "{particles: 500, global_check: true}"))
    mission = load_mission(mission_file)
    hal = make_sim_hal(WALL_ROOM, mission.robot, 0)
    seen = []

    def tick(engine):
        pf = engine.ctx.world.filter
        seen.append((id(pf), pf.params.global_check))
        if len(seen) == 5:  # as the filter of a mission before would be: other settings, same state
            pf.params = pf.params.model_copy(update={"global_check": False})

    Engine(mission, hal, None, seed=0, prior_map=WALL_ROOM, duration_s=3, on_tick=tick).run()
    assert len({pf for pf, _ in seen}) == 1  # the same filter, its particles kept
    assert seen[5][1] is True and all(check for _, check in seen[5:])
