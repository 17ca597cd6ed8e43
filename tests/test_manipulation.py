"""Block collection and construction leaves in the simulator: visual servoing and the grasp
sequence, the flipper, and the tower's release with the design document's loads."""

import math
from pathlib import Path

import pytest

from shelterbot.engine.loader import load_mission
from shelterbot.engine.runner import Engine
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.model import ArenaMap, Block, Bounds, Pose, Site
from shelterbot.sim.faults import Faults
from shelterbot.sim.scoring import score

EXAMPLES = Path(__file__).parent.parent / "missions" / "examples"


def run(mission, arena, seed=0):
    hal = make_sim_hal(arena, mission.robot, seed)
    engine = Engine(mission, hal, None, seed=seed, prior_map=arena.prior())
    return engine.run(), engine, hal.world


def room(**kw):
    return ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=1.0, y=1.5), **kw)


def test_visual_servoing_picks_up_a_block_1_m_ahead_at_20_degrees():
    a = math.radians(20)
    arena = room(blocks=[Block(x=1.0 + math.cos(a), y=1.5 + math.sin(a), colour="red")])
    result, engine, world = run(load_mission(EXAMPLES / "collect_one.yaml"), arena)
    assert result.outcome == "success"
    assert world.hopper.columns == [["red"], []]  # in the column flipper A selects
    assert engine.board.get("blocks_stored") == 1 and engine.board.get("column_counts") == [1, 0]
    assert engine.board.get("flipper") == "B"  # changed side after the release


def test_an_approach_that_drives_past_where_the_block_should_be_gives_up():
    """The block goes (pushed aside, say) as the robot aligns on it: blind below the view, the robot
    gives up once it has driven `overshoot` past where the jaws should have met it, not at the 25 s
    timeout round the approach (a blind creep of 1.1 m until the timeout: traced, arena 1007)."""
    arena = room(blocks=[Block(x=2.2, y=1.5, colour="red")])
    mission = load_mission(EXAMPLES / "collect_one.yaml")
    hal = make_sim_hal(arena, mission.robot, 0)
    aligned = []

    def watch(engine):
        if not aligned and hal.world.pose[0] > 2.2 - 0.6:  # within the blind distance: about to align
            aligned.append(hal.world.time)
            for block in list(hal.world.blocks.values()):
                hal.world.remove_block(block)

    engine = Engine(mission, hal, None, seed=0, prior_map=arena.prior(), on_tick=watch)
    result = engine.run()
    assert result.outcome == "failure"
    assert result.time_s - aligned[0] < 12.0
    assert hal.world.pose[0] < 2.2 - 0.30 + 0.15 + 0.05  # no further than the overshoot, and a tick's stop


def test_a_remembered_block_by_the_goal_is_planned_round_unless_the_goal_itself_would_touch_it(tmp_path):
    """A block 0.33 m from the goal, clear of the base there, stays in the map the path is planned
    in (left out, the path to the goal ran through it); one the base at the goal would overlap is
    left out, so that the goal stays reachable."""
    from shelterbot.behaviours.leaves.access import block_memory
    from shelterbot.behaviours.leaves.places import cspace_with_blocks

    path = tmp_path / "still.yaml"
    path.write_text("mission: stand still\nrobot: rss2015\ntree:\n  Drive: {seconds: 0.1}\n")
    mission = load_mission(path)
    engine = Engine(mission, make_sim_hal(room(), mission.robot, 0), None, seed=0, prior_map=room().prior())
    engine.run()
    ctx = engine.ctx
    block_memory(ctx).observe((0.0, 0.0, 0.0), [(2.0, 1.5, "red")], 0.0, 0.0)
    start = (1.0, 1.5, 0.0)
    beside = cspace_with_blocks(ctx, start, (2.0, 1.83, 0.0))
    assert beside.valid(2.0, 1.83, 0.0) and not beside.valid(2.0, 1.6, 0.0)  # the block is in it
    on_it = cspace_with_blocks(ctx, start, (2.0, 1.65, 0.0))
    assert on_it is None or on_it.valid(2.0, 1.65, 0.0)


DRIVE_ON_AFTER_A_BLOCK = """
mission: drive on after a block
robot: rss2015
round: {duration_s: 60, deploy_before_end_s: 0}
include: [shelterbot:shared/collect.yaml]
blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
tree:
  parallel:
    policy: selected
    selected: [collect]
    children:
      - subtree: hopper flipper
      - sequence:
          name: collect
          children:
            - DetectBlocks
            - MoveArm: {pose: ready, gripper: open}
            - timeout: {seconds: 25, child: ApproachBlock}
            - GraspBlock
            - MoveArm: {pose: stow}
            - Drive: {forward: 0.2, seconds: 4}
"""


def test_the_flipper_switches_while_the_robot_drives_on(tmp_path):
    """The hopper's flipper, repeated beside the tasks, changes side its delay after the release,
    once, while the robot already drives away (it used to stand still for the delay)."""
    path = tmp_path / "drive_on.yaml"
    path.write_text(DRIVE_ON_AFTER_A_BLOCK)
    arena = room(blocks=[Block(x=2.0, y=1.5, colour="red")])
    mission = load_mission(path)
    hal = make_sim_hal(arena, mission.robot, 0)
    hopper, switches = hal.devices["hopper"], []

    def set_flipper(side, _set=hopper.set_flipper):
        switches.append((hal.world.time, side, math.hypot(*hal.world.body.velocity)))
        _set(side)

    hopper.set_flipper = set_flipper
    engine = Engine(mission, hal, None, seed=0, prior_map=arena.prior())
    assert engine.run().outcome == "success"
    assert hal.world.hopper.columns == [["red"], []]
    released = engine.board.get("last_release_s")
    assert [side for _, side, _ in switches] == ["B"]  # once, to the other column
    when, _, speed = switches[0]
    assert when == pytest.approx(released + 2.0, abs=0.15)
    assert speed > 0.1  # driving on, not waiting for it


FULL_HOPPER = """
mission: full hopper
robot: rss2015
round: {duration_s: 20, deploy_before_end_s: 0}
params:
  blocks_per_tower: {type: int, default: 6}
  rest_after_failure_s: {type: float, default: 12.0}
include: [shelterbot:shared/tasks.yaml]
blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  collect_after_s: {type: float, default: 0.0}
tree:
  parallel:
    policy: selected
    selected: [tasks]
    children:
      - repeat: {child: {Localize: {particles: 300}}}
      - sequence:
          name: tasks
          children:
            - set: {blocks_stored: 6}  # full, and construction did not take it (lost, say)
            - repeat:
                child:
                  selector:
                    children:
                      - subtree: collect
                      - subtree: fetch
                      - Drive: {seconds: 0.1}
"""


def test_a_robot_with_a_full_hopper_collects_no_more_blocks(tmp_path):
    """Six stored and construction not under way (the fallback, lost, waits to release): a seventh
    block in view is left where it lies, and remembered for later. It used to be collected and fall
    out of its full column (block-at-start arena 1007: 8 counted, a tower of 3)."""
    path = tmp_path / "full.yaml"
    path.write_text(FULL_HOPPER)
    arena = room(sites=[Site(x=4.2, y=0.6)], blocks=[Block(x=1.8, y=1.5, colour="red")])
    result, engine, world = run(load_mission(path), arena)
    assert result.outcome == "round_end"
    assert engine.board.get("blocks_stored") == 6 and world.held is None
    red = [b for b in world.blocks.values() if b.colour == "red"]
    assert len(red) == 1 and math.dist(tuple(red[0].body.position), (1.8, 1.5)) < 0.02
    remembered = engine.ctx.world.blocks.blocks if engine.ctx.world.blocks is not None else []
    assert any(math.dist((b.x, b.y), (1.8, 1.5)) < 0.1 for b in remembered)


def test_a_failed_collection_rests_that_block_only(tmp_path):
    """The block whose collection just failed is left alone for rest_after_failure_s; another block
    in view is collected at once. All collection used to rest, and the robot, not seeing blocks
    meanwhile, drove into them (classic arena 1064: 8 rests and 17 bumps by 174 s)."""
    path = tmp_path / "rest.yaml"
    path.write_text(
        FULL_HOPPER.replace("default: 12.0}", "default: 60.0}").replace(
            "- set: {blocks_stored: 6}  # full, and construction did not take it (lost, say)",
            "- DetectBlocks  # the red one, nearest\n            - GiveUpBlock  # its collection failed, just now",
        )
    )
    arena = room(
        sites=[Site(x=4.2, y=0.6)], blocks=[Block(x=1.8, y=1.5, colour="red"), Block(x=1.9, y=1.85, colour="blue")]
    )
    result, _, world = run(load_mission(path), arena)
    assert result.outcome == "round_end"
    assert [c for column in world.hopper.columns for c in column] == ["blue"]
    red = [b for b in world.blocks.values() if b.colour == "red"]
    assert len(red) == 1 and math.dist(tuple(red[0].body.position), (1.8, 1.5)) < 0.05


def test_failure_on_failure_rests_all_collection():
    """Two collections failed within 30 s (a doubted pose, false detections) tell the collect task to
    rest all collection; one failure, or two far apart, rest only the block that failed."""
    from shelterbot.behaviours.leaves.blocks import CollectionsFailedLately, FailedLatelyArgs
    from shelterbot.engine.blackboard import Blackboard
    from shelterbot.engine.context import Devices, RunContext
    from shelterbot.engine.registry import Status
    from shelterbot.hal.profiles import load_profile

    arena, profile = room(), load_profile("rss2015")
    hal = make_sim_hal(arena, profile, 0)
    ctx = RunContext(Blackboard([]), hal.clock, profile, Devices.of(hal.devices), prior_map=arena.prior())
    leaf = CollectionsFailedLately("failed lately", FailedLatelyArgs(), ctx, {})
    now = ctx.clock.now()
    ctx.world.failed_blocks[:] = [(1.0, 1.0, now - 5.0)]
    assert leaf.update() == Status.FAILURE
    ctx.world.failed_blocks.insert(0, (3.0, 2.0, now - 40.0))
    assert leaf.update() == Status.FAILURE
    ctx.world.failed_blocks.append((3.0, 2.0, now - 1.0))
    assert leaf.update() == Status.SUCCESS


def test_the_grasp_sequence_fails_with_nothing_in_the_jaws(tmp_path):
    mission = tmp_path / "grasp.yaml"
    mission.write_text(
        """
mission: empty grasp
blackboard:
  blocks_stored: {type: int}
  column_counts: {type: list, default: [0, 0]}
  flipper: {type: str, default: A}
  last_release_s: {type: float}
tree:
  sequence:
    children:
      - MoveArm: {pose: ready, gripper: open}
      - GraspBlock
"""
    )
    result, engine, world = run(load_mission(mission), room())
    assert result.outcome == "failure"
    assert engine.board.get("blocks_stored") == 0 and world.hopper.columns == [[], []]


DEPLOY = """
mission: deploy
blackboard:
  blocks_stored: {type: int}
  column_counts: {type: list, default: [0, 0]}
  towers_built: {type: int}
tree:
  DeployTower: {distance: 0.35}
"""


@pytest.mark.parametrize(
    "load,towers",
    [((0, 0), []), ((3, 0), [(3, 1)]), ((3, 1), [(4, 2)]), ((3, 3), [(6, 2)])],
    ids=["empty", "one full column", "uneven 3+1", "six blocks"],
)
def test_the_release_with_the_documents_loads(tmp_path, load, towers):
    path = tmp_path / "deploy.yaml"
    path.write_text(DEPLOY)
    mission = load_mission(path)
    hal = make_sim_hal(room(), mission.robot, 0)
    hal.world.hopper.columns = [["red"] * load[0], ["blue"] * load[1]]
    engine = Engine(mission, hal, None, seed=0, prior_map=room().prior())
    assert engine.run().outcome == "success"
    assert [(t.blocks, t.columns) for t in score(hal.world).towers] == towers
    assert engine.board.get("towers_built") == 1
    x, _, _ = hal.world.pose
    assert x == pytest.approx(1.35, abs=0.05)  # drove on the set distance


def test_the_drive_over_robot_collects_a_block_and_leaves_a_wall(tmp_path):
    mission = tmp_path / "drive_over.yaml"
    mission.write_text(
        """
mission: drive over
robot: drive_over
round: {duration_s: 60}
blackboard:
  block_visible: {type: bool}
  blocks_stored: {type: int}
tree:
  sequence:
    children:
      - timeout: {seconds: 30, child: DriveOverBlock}
      - timeout: {seconds: 30, child: DriveOverBlock}
      - ReleaseChannel: {distance: 0.5}
"""
    )
    a = math.radians(15)
    blocks = [
        Block(x=1.0 + math.cos(a), y=1.5 + math.sin(a), colour="green"),
        Block(x=1.0 + 1.7 * math.cos(a), y=1.5 + 1.7 * math.sin(a), colour="blue"),
    ]
    result, engine, world = run(load_mission(mission), room(blocks=blocks))
    assert result.outcome == "success", result
    assert engine.board.get("blocks_stored") == 0 and not world.channel
    laid = sorted(world.blocks.values(), key=lambda b: b.body.position[0])
    assert len(laid) == 2
    gap = math.dist(laid[0].body.position, laid[1].body.position)
    assert gap < 0.07  # side by side behind the robot: a one-block-high wall


def _drive_over_one(tmp_path, arena, faults=None):
    """One DriveOverBlock (25 s at most) on the drive-over robot in `arena`, seed 3: (result, engine, hal)."""
    mission = tmp_path / "drive_over.yaml"
    mission.write_text(
        """
mission: drive over one
robot: drive_over
round: {duration_s: 30}
blackboard:
  block_visible: {type: bool}
  blocks_stored: {type: int}
tree:
  timeout: {seconds: 25, child: DriveOverBlock}
"""
    )
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, 3, faults=faults)
    engine = Engine(loaded, hal, None, seed=3, prior_map=arena.prior())
    return engine.run(), engine, hal


@pytest.mark.parametrize("realism", [0.0, 1.0])
@pytest.mark.parametrize("offset", [0.03, -0.035])
def test_the_drive_over_robot_lines_up_on_a_near_block_off_its_centre_line_and_takes_it_in(tmp_path, offset, realism):
    """A block already near (inside the approach's blind distance) and 3-3.5 cm to one side, where
    the channel's skirts would push it: the robot turns until it is centred and takes it in, and a
    block farther off does not take its place as it slides below the view."""
    arena = room(blocks=[Block(x=1.56, y=1.5 + offset, colour="green"), Block(x=2.2, y=1.5 - 0.33, colour="blue")])
    result, engine, hal = _drive_over_one(tmp_path, arena, Faults(camera_realism=realism))
    assert result.outcome == "success", result
    assert hal.world.channel == ["green"] and engine.board.get("blocks_stored") == 1


def test_the_drive_over_robot_drives_over_a_block_below_its_view_at_the_approach_speed(tmp_path):
    """Lined up on a block 0.9 m ahead, the robot creeps only while the block is in view and for the
    last `slow_within`: the channel takes it within 9 s (13.4 s before, creeping the whole way)."""
    result, _, hal = _drive_over_one(tmp_path, room(blocks=[Block(x=1.9, y=1.5, colour="green")]))
    assert result.outcome == "success"
    assert hal.world.channel == ["green"]
    took = next(t for t, text in hal.world.events if text.startswith("channel took"))
    assert took < 9.0


def test_the_drive_over_robot_lays_its_wall_by_a_site_that_lies_on_an_obstacles_face(tmp_path):
    """The map's site on an obstacle's face (as construction_map_2012's): no stop lies within 0.2 m of
    it (the base keeps its margin from the face), so the robot stops farther off, its wall along the
    face. It used to be sent to the site itself, a goal no plan reaches, for the rest of the round."""
    import shutil

    from shelterbot.maps.model import Site

    shutil.copytree(EXAMPLES.parent / "shared", tmp_path / "shared")
    mission = tmp_path / "wall.yaml"
    mission.write_text(
        """
mission: lay a wall
robot: drive_over
round: {duration_s: 90}
include: [shared/common.yaml]
blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
tree:
  parallel:
    policy: selected
    selected: [lay]
    children:
      - repeat: {child: {Localize: {particles: 600}}}
      - sequence:
          name: lay
          children:
            - set: {blocks_stored: 6}
            - wait: 1.0
            - ChooseSite: {drive_out: 0.5}
            - PlanPath: {planner: rrt}
            - FollowPath: {max_speed: 0.25}
            - TurnToGoal
            - ReleaseChannel: {distance: 0.45}
"""
    )
    face = [(3.0, 0.8), (3.4, 0.8), (3.4, 2.2), (3.0, 2.2)]
    arena = room(sites=[Site(x=3.0, y=1.5)], obstacles=[face])
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, 1)
    hal.world.channel = ["red", "green", "blue", "yellow", "orange", "red"]
    result = Engine(loaded, hal, None, seed=1, prior_map=arena.prior()).run()
    assert result.outcome == "success", result
    laid = [b.body.position for b in hal.world.blocks.values()]
    assert not hal.world.channel and len(laid) == 6
    assert all(math.hypot(x - 3.0, y - 1.5) <= 0.4 for x, y in laid)
    xs = sorted(x for x, _ in laid)
    assert xs[-1] - xs[0] < 0.05  # a row along the face


def test_an_arm_leaf_does_not_validate_for_the_drive_over_robot(tmp_path):
    from shelterbot.common.errors import UserError

    mission = tmp_path / "grasp.yaml"
    mission.write_text("mission: m\nrobot: drive_over\ntree:\n  MoveArm: {pose: ready}\n")
    with pytest.raises(UserError) as info:
        load_mission(mission)
    assert [d.kind for d in info.value.diagnostics] == ["capability"]


SERVO_PAST_A_TOWER = """
mission: servo past a tower
robot: rss2015
round: {duration_s: 60, deploy_before_end_s: 0}
blackboard:
  pose: {type: pose}
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
  block_visible: {type: bool}
  block_colour: {type: str}
  block_bearing: {type: float}
  block_distance: {type: float}
  blocks_in_view: {type: int}
  blocks_stored: {type: int, default: 0}
  column_counts: {type: list, default: [0, 0]}
  flipper: {type: str, default: A}
  last_release_s: {type: float, default: -100.0}
tree:
  parallel:
    policy: selected
    selected: [collect]
    children:
      - repeat: {child: {Localize: {particles: 300}}}
      - sequence:
          name: collect
          children:
            - DetectBlocks
            - MoveArm: {pose: ready, gripper: open}
            - timeout: {seconds: 25, child: ApproachBlock}
            - GraspBlock
"""


def test_servoing_never_takes_a_block_standing_at_the_site(tmp_path):
    """The nearest block in view stands at the construction site (a tower's): the robot servos at
    the loose one beyond it, and the one at the site stays where it is."""
    path = tmp_path / "servo.yaml"
    path.write_text(SERVO_PAST_A_TOWER)
    a = math.radians(22)
    arena = room(
        sites=[Site(x=1.7, y=1.5)],
        blocks=[
            Block(x=1.7, y=1.5, colour="red"),
            Block(x=1.0 + 1.4 * math.cos(a), y=1.5 + 1.4 * math.sin(a), colour="blue"),  # 0.8 m from the site
        ],
    )
    result, _, world = run(load_mission(path), arena)
    assert result.outcome == "success"
    assert world.hopper.columns == [["blue"], []]
    red = [b for b in world.blocks.values() if b.colour == "red"]
    assert len(red) == 1 and math.dist(tuple(red[0].body.position), (1.7, 1.5)) < 0.05


def test_a_loose_block_half_a_metre_from_the_site_is_collected(tmp_path):
    """A tower is 11 cm wide: a block 0.45 m from a site with nothing released at it lies loose
    (challenge_2015.txt has two within 0.6 m of its site, which left six it could collect, one
    against an obstacle's face: towers of five). Blocks within 0.3 m are a tower's, as before."""
    path = tmp_path / "servo.yaml"
    path.write_text(SERVO_PAST_A_TOWER)
    arena = room(sites=[Site(x=2.6, y=1.5)], blocks=[Block(x=2.15, y=1.5, colour="green")])
    result, _, world = run(load_mission(path), arena)
    assert result.outcome == "success"
    assert world.hopper.columns == [["green"], []]


def test_visual_servoing_gets_the_block_with_half_the_camera_frames_dropped(tmp_path):
    """A dropped frame is no news, not the block lost from view: counted as misses, four in a row
    gave the block up (0.3^4 a tick at 30% drops, most of a long approach)."""
    a = math.radians(15)
    arena = room(blocks=[Block(x=1.0 + 1.2 * math.cos(a), y=1.5 + 1.2 * math.sin(a), colour="green")])
    path = tmp_path / "collect.yaml"  # the example, looking until a frame comes
    text = (EXAMPLES / "collect_one.yaml").read_text()
    path.write_text(text.replace("      - DetectBlocks\n", "      - retry: {attempts: 20, child: DetectBlocks}\n"))
    assert path.read_text() != text
    mission = load_mission(path)
    hal = make_sim_hal(arena, mission.robot, 3, Faults(camera_drop=0.5))
    result = Engine(mission, hal, None, seed=3, prior_map=arena.prior()).run()
    assert result.outcome == "success"
    assert hal.world.hopper.columns == [["green"], []]


class _InstantArm:
    """Servos that are where they were told at once: the grasp skill alone, without py_trees."""

    def __init__(self):
        self.pulses, self.commands = (0.0, 0.0, 0.0), []

    def command(self, shoulder_us, elbow_us, gripper_us):
        self.pulses = (shoulder_us, elbow_us, gripper_us)
        self.commands.append(self.pulses)

    def read(self):
        from shelterbot.hal.interfaces import ArmState

        return ArmState(0.0, *self.pulses, False)


@pytest.mark.parametrize(("held", "events"), [
    (True, ["running", "running", "lifted", "running", "released"]),
    (False, ["running", "running", "dropped"]),
])  # fmt: skip
def test_the_grasp_skill_closes_lifts_checks_the_jaws_and_releases_over_the_funnel(held, events):
    from shelterbot.behaviours.skills.grasp import Grasp
    from shelterbot.hal.profiles import load_profile

    spec, arm = load_profile("rss2015").arm, _InstantArm()
    grasp = Grasp(arm, spec, hold_s=0.5, now=0.0)
    got = [grasp.step(t, lambda: held) for t in (0.1, 0.6, 0.7, 0.8, 0.9)[: len(events)]]
    assert got == events
    last_gripper = arm.commands[-1][2]
    assert last_gripper == spec.gripper_open_us  # let go over the funnel, or opened again on a drop


@pytest.mark.parametrize("faults", [None, "camera_realism=1,encoder_slip=0.05,sonar_dropout=0.1"])
def test_an_aligned_approach_creeps_only_the_last_centimetres_and_still_grasps(tmp_path, faults):
    """Once aligned, the block is below the camera's view: the robot drives on at the approach speed
    by the pose estimate and creeps only the last `slow_within` to the jaws (creeping the whole blind 0.3 m
    took 6 s of every pick-up). Against creeping all the way, the block is in the hopper sooner, and
    the jaws get it all the same."""
    grasped = {}
    for name, slow_within in (("driving on", None), ("creep all the way", 5.0)):
        text = (
            SERVO_PAST_A_TOWER
            if slow_within is None
            else SERVO_PAST_A_TOWER.replace(
                "child: ApproachBlock}", f"child: {{ApproachBlock: {{slow_within: {slow_within}}}}}}}"
            )
        )
        path = tmp_path / f"{len(grasped)}.yaml"
        path.write_text(text)
        arena = room(blocks=[Block(x=2.2, y=1.55, colour="red")])
        mission = load_mission(path)
        hal = make_sim_hal(arena, mission.robot, 4, Faults.parse(faults))
        result = Engine(mission, hal, None, seed=4, prior_map=arena.prior()).run()
        assert result.outcome == "success", name
        assert hal.world.hopper.columns == [["red"], []], name
        grasped[name] = next(t for t, e in hal.world.events if e.startswith("grasp"))
    assert grasped["driving on"] < grasped["creep all the way"] - 2.0, grasped
