"""Perception skills on real renders from the simulator: block detection, the document's sensor
model, tracking on a tour, recovery after a kidnap, and mapping of a hidden wall."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from shelterbot.behaviours.skills.block_detection import detect_blocks
from shelterbot.behaviours.skills.depth_fiducials import extract_fiducials, wall_distances
from shelterbot.behaviours.skills.localization import LocalizationParams, ParticleFilter
from shelterbot.behaviours.skills.mapping import RobotMap, fit_segments
from shelterbot.behaviours.skills.sensing import observation_beams
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
from shelterbot.maps.model import ArenaMap, Block, Bounds, Fiducial, Pose

sys.path.insert(0, str(Path(__file__).parent.parent / "bench"))
import localization as loc_bench

RSS = load_profile("rss2015")


def frame_of(arena, seed=0):
    hal = make_sim_hal(arena, RSS, seed)
    return hal, hal.devices["camera"].read()


def room(**kw):
    return ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=1.0, y=1.5), **kw)


@pytest.mark.parametrize("distance", [0.6, 1.0, 1.5, 2.0])
def test_a_block_is_detected_with_its_colour_bearing_and_distance(distance):
    a = math.radians(12)
    cam = 1.0 + RSS.camera.x
    _, frame = frame_of(
        room(blocks=[Block(x=cam + distance * math.cos(a), y=1.5 + distance * math.sin(a), colour="orange")])
    )
    found = detect_blocks(frame.rgb, frame.depth, frame.spec, RSS.vision)
    assert [d.colour for d in found] == ["orange"]
    best = found[0]
    assert best.bearing == pytest.approx(a, abs=0.03)
    assert best.ground_range == pytest.approx(distance, rel=0.1)
    if distance < 0.8:  # the depth camera sees nothing this close: the floor contact is used
        assert best.distance_depth is None and best.distance == best.distance_ground


def test_the_closest_block_is_the_largest_and_marker_balls_are_not_blocks():
    cam = 1.0 + RSS.camera.x
    blocks = [Block(x=cam + 1.8, y=1.3, colour="blue"), Block(x=cam + 0.9, y=1.7, colour="red")]
    fiducials = [Fiducial(x=4.95, y=1.5, top_colour="green", bottom_colour="yellow")]
    _, frame = frame_of(room(blocks=blocks, fiducials=fiducials))
    found = detect_blocks(frame.rgb, frame.depth, frame.spec, RSS.vision)
    assert [d.colour for d in found] == ["red", "blue"]


@pytest.mark.parametrize(("distance", "bearing_deg"), [(0.7, 32), (0.9, 30)])
def test_a_marker_ball_nearer_than_the_depth_camera_reaches_is_not_a_far_block(distance, bearing_deg):
    # Cut by the image's side and too near for a depth reading, a marker's lower ball had been taken
    # for a block metres away by its floor contact (1.8-2.2 m), where a block would have been measured:
    # the primary drove to such phantoms, past the arena's wall, two times in 60 s of one round.
    cam = 1.0 + RSS.camera.x
    b = math.radians(bearing_deg)
    at = (cam + distance * math.cos(b), 1.5 + distance * math.sin(b))
    marker = Fiducial(x=at[0], y=at[1], top_colour="orange", bottom_colour="blue")
    _, frame = frame_of(room(fiducials=[marker]))
    assert detect_blocks(frame.rgb, frame.depth, frame.spec, RSS.vision) == []


def test_depth_fiducials_and_wall_distances_see_the_walls():
    hal, _ = frame_of(room())
    hal.world.set_pose(2.5, 1.5, 0.0)
    frame = hal.devices["camera"].read()
    fids = extract_fiducials(frame.depth, frame.spec)
    assert len(fids) >= 8
    to_wall = 5.0 - (2.5 + RSS.camera.x)
    for f in fids:  # the wall at x = 5 fills the view: each range is to_wall / cos(bearing)
        assert f.range == pytest.approx(to_wall / math.cos(f.bearing), rel=0.04)
    walls = wall_distances(frame.depth, frame.spec)
    assert walls.ahead == pytest.approx(to_wall, rel=0.03)
    hal.world.set_pose(4.0, 1.5, 0.0)  # 0.88 m from the wall: still in the depth camera's range
    walls = wall_distances(hal.devices["camera"].read().depth, frame.spec)
    assert walls.ahead == pytest.approx(5.0 - 4.0 - RSS.camera.x, abs=0.05)


def test_the_documents_sensor_model_ranks_the_true_pose_above_displaced_ones():
    arena, _ = load_map()
    hal = make_sim_hal(arena, RSS, 0)
    hal.world.set_pose(2.9, 0.7, 2.0)
    beams = observation_beams(hal.devices["sonars"].read(), hal.devices["camera"].read(), RSS)
    pf = ParticleFilter(
        OccupancyGrid.from_map(arena, include_hidden=False),
        LocalizationParams(model="document"),
        np.random.default_rng(0),
    )
    truth = np.array([[2.9, 0.7, 2.0]])
    shifted = np.array(
        [
            [2.9 + dx, 0.7 + dy, 2.0 + dth]
            for dx, dy, dth in [
                (0.1, 0, 0),
                (-0.1, 0, 0),
                (0, 0.1, 0),
                (0, -0.1, 0),
                (0, 0, 0.15),
                (0, 0, -0.15),
                (0.3, 0.2, 0.3),
            ]
        ]
    )
    scores = pf.log_likelihood(np.vstack([truth, shifted]), beams.valid())
    assert scores[0] > scores[1:].max()


def test_tracking_stays_within_bounds_on_a_tour():
    arena, _ = load_map()
    errors, _ = loc_bench.run(arena, "document", 25.0, seed=1)
    assert np.sqrt(np.mean(errors[:, 0] ** 2)) < 0.08
    assert errors[:, 0].max() < 0.25
    assert math.degrees(np.sqrt(np.mean(errors[:, 1] ** 2))) < 5


def test_the_filter_recovers_after_a_kidnap_once_reset():
    from shelterbot.behaviours.skills.sensing import wheel_travel
    from shelterbot.sim.faults import Faults
    from shelterbot.sim.tour import ScriptedTour

    arena, _ = load_map()
    hal = make_sim_hal(arena, RSS, 0, Faults(kidnap_at_s=5.0))
    world = hal.world
    pf = ParticleFilter(
        OccupancyGrid.from_map(arena, include_hidden=False), LocalizationParams(), np.random.default_rng(0)
    )
    pf.reset_at((arena.start.x, arena.start.y, arena.start.theta))
    tour = ScriptedTour(world)
    last = hal.devices["encoders"].read()
    errors = []
    for tick in range(400):
        tour.step(tick)
        hal.clock.sleep_until((tick + 1) * 0.1)
        if tick == 55:  # the collision state's reset, just after the kidnap
            assert pf.is_lost(hal.clock.now())  # the kidnap was noticed
            pf.reset_uniform()
        enc = hal.devices["encoders"].read()
        pf.predict(*wheel_travel(last, enc, RSS), RSS.drive.wheel_base)
        last = enc
        beams = observation_beams(hal.devices["sonars"].read(), hal.devices["camera"].read(), RSS)
        pf.update(beams, hal.clock.now())
        pose, _ = pf.estimate()
        x, y, _ = world.pose
        errors.append(math.hypot(pose[0] - x, pose[1] - y))
    assert errors[54] > 0.3  # kidnapped: the estimate was well off
    assert max(errors[-50:]) < 0.05  # recovered, and stayed recovered


def test_line_fitting_breaks_at_corners():
    pts = [[1.0, y] for y in np.linspace(0, 1, 10)] + [[1.0 + x, 1.0] for x in np.linspace(0.1, 0.9, 8)]
    segments = fit_segments(np.array(pts) + np.random.default_rng(0).normal(0, 0.004, (18, 2)))
    assert len(segments) == 2


def test_mapping_adds_a_hidden_wall_and_nothing_along_known_walls():
    hidden = [[(3.0, 0.8), (3.03, 0.8), (3.03, 2.2), (3.0, 2.2)]]
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=1.2, y=1.5), hidden_walls=hidden)
    rmap = RobotMap(OccupancyGrid.from_map(arena, include_hidden=False))
    hal = make_sim_hal(arena, RSS, 0)
    frame = hal.devices["camera"].read()  # the hidden wall 1.8 m ahead
    x, y, th = hal.world.pose
    fids = extract_fiducials(frame.depth, frame.spec, rows=1, intervals=24)
    cx = x + RSS.camera.x
    pts = np.array([[cx + f.range * math.cos(th + f.bearing), y + f.range * math.sin(th + f.bearing)] for f in fids])
    added = rmap.add_points(pts)
    assert len(added) == 1
    (ax, _ay), (bx, _by) = added[0]
    assert ax == pytest.approx(3.0, abs=0.05) and bx == pytest.approx(3.0, abs=0.05)
    assert rmap.grid.clearance(3.01, 1.5) == 0  # the robot's own map now has the wall
    # looking at a wall the map already has adds nothing
    hal.world.set_pose(3.5, 1.5, 0.0)
    frame = hal.devices["camera"].read()
    fids = extract_fiducials(frame.depth, frame.spec, rows=1, intervals=24)
    pts = np.array(
        [[3.5 + RSS.camera.x + f.range * math.cos(f.bearing), 1.5 + f.range * math.sin(f.bearing)] for f in fids]
    )
    assert rmap.add_points(pts) == []


def test_mapping_adds_a_hidden_wall_that_meets_the_known_walls():
    """A hidden wall across a corridor touches the mapped walls at both ends: it is new all the same."""
    arena = ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=0.6), start=Pose(x=0.5, y=0.3))
    rmap = RobotMap(OccupancyGrid.from_map(arena, include_hidden=False))
    rng = np.random.default_rng(0)
    across = np.array([[2.0, y] for y in np.linspace(0.0, 0.6, 20)]) + rng.normal(0, 0.004, (20, 2))
    added = rmap.add_points(across)
    assert len(added) == 1
    assert rmap.grid.clearance(2.0, 0.3) == 0
    # a wall seen along a known one (within min_distance everywhere) is the known one
    along = np.array([[x, 0.05] for x in np.linspace(0.5, 1.5, 20)]) + rng.normal(0, 0.004, (20, 2))
    assert rmap.add_points(along) == []


def test_a_mission_localizes_and_detects_blocks_in_the_simulator(tmp_path):
    from shelterbot.engine.loader import load_mission
    from shelterbot.engine.runner import Engine
    from shelterbot.engine.trace import Trace, read_trace

    root = Path(__file__).parent.parent
    mission = load_mission(root / "missions" / "examples" / "look_around.yaml")
    arena, _ = load_map()
    hal = make_sim_hal(arena, RSS, 0)
    engine = Engine(mission, hal, Trace(tmp_path / "look.mcap"), seed=0, prior_map=arena.prior())
    result = engine.run()
    assert result.outcome == "success"
    pose = engine.board.get("pose")
    x, y, th = hal.world.pose
    assert math.hypot(pose[0] - x, pose[1] - y) < 0.08
    assert abs(math.atan2(math.sin(pose[2] - th), math.cos(pose[2] - th))) < 0.08
    assert engine.board.get("sightings") > 0
    assert engine.board.get("lost") is False
    trace = read_trace(tmp_path / "look.mcap")
    assert trace.schemas["/localization/pose"] == "foxglove.PoseInFrame"
    assert trace.topic("/localization/particles")


def _kidnapped_tour(params: LocalizationParams, ticks: int, kidnap_at_s: float = 5.0):
    """The bundled arena's scripted tour with a kidnap, the filter following from the start pose and
    left to itself: its position error at each tick, and the filter."""
    from shelterbot.behaviours.skills.sensing import wheel_travel
    from shelterbot.sim.faults import Faults
    from shelterbot.sim.tour import ScriptedTour

    arena, _ = load_map()
    hal = make_sim_hal(arena, RSS, 0, Faults(kidnap_at_s=kidnap_at_s))
    world = hal.world
    pf = ParticleFilter(OccupancyGrid.from_map(arena, include_hidden=False), params, np.random.default_rng(0))
    pf.reset_at((arena.start.x, arena.start.y, arena.start.theta))
    tour = ScriptedTour(world)
    last = hal.devices["encoders"].read()
    errors = []
    for tick in range(ticks):
        tour.step(tick)
        hal.clock.sleep_until((tick + 1) * 0.1)
        enc = hal.devices["encoders"].read()
        pf.predict(*wheel_travel(last, enc, RSS), RSS.drive.wheel_base)
        last = enc
        beams = observation_beams(hal.devices["sonars"].read(), hal.devices["camera"].read(), RSS)
        pf.update(beams, hal.clock.now())
        pf.is_lost(hal.clock.now())
        pose, _ = pf.estimate()
        x, y, _ = world.pose
        errors.append(math.hypot(pose[0] - x, pose[1] - y))
    return np.array(errors), pf


def test_a_kidnapped_filter_finds_the_robot_again_by_itself():
    """No reset from the mission: the doubt the kidnap raises starts a search over the whole map,
    and once the search has the robot, its pose replaces the wrong one."""
    errors, pf = _kidnapped_tour(LocalizationParams(), 400)
    assert errors[55] > 0.3  # kidnapped: the estimate was well off
    assert pf.relocalizations >= 1
    assert max(errors[-100:]) < 0.05  # found, and stayed found


def test_without_the_global_check_a_kidnapped_filter_stays_wrong():
    """What the check is for: tracking alone never gets back from a kidnap."""
    errors, pf = _kidnapped_tour(LocalizationParams(global_check=False), 400)
    assert pf.checks == 0
    assert min(errors[-100:]) > 0.3


def test_a_global_check_does_not_move_a_well_localized_filter():
    """Checks started on a tour without a kidnap (readings a tower or a hidden wall spoil would start
    them) agree with the tracked pose and end without moving it."""
    errors, pf = _kidnapped_tour(LocalizationParams(doubt_unexplained=0.05), 400, kidnap_at_s=1e9)
    assert pf.checks >= 1 and pf.relocalizations == 0
    assert errors.max() < 0.25


def test_a_reset_round_a_pose_after_a_global_reset_gives_the_normal_particle_count():
    """A global reset spreads more particles than tracking needs; re-spreading round the estimate
    after it (a bump soon after) must not trip over the larger set."""
    arena, _ = load_map(None)
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    pf = ParticleFilter(grid, LocalizationParams(particles=800), np.random.default_rng(0))
    pf.reset_uniform()
    assert len(pf.particles) > 800
    pf.respread(0.3, 0.3)
    assert pf.particles.shape == (800, 3) and len(pf.weights) == 800


def _drive_straight(hal, pf, speed_m_s: float, ticks: int):
    """Drive the simulated robot straight at 10 Hz, the filter following: each tick's update result."""
    from shelterbot.behaviours.skills.sensing import wheel_travel

    last = hal.devices["encoders"].read()
    wheel = speed_m_s / RSS.drive.wheel_radius
    for tick in range(ticks):
        hal.devices["drive"].set_velocity(wheel, wheel)
        hal.clock.sleep_until((tick + 1) * 0.1)
        enc = hal.devices["encoders"].read()
        pf.predict(*wheel_travel(last, enc, RSS), RSS.drive.wheel_base)
        last = enc
        beams = observation_beams(hal.devices["sonars"].read(), hal.devices["camera"].read(), RSS)
        yield pf.update(beams, hal.clock.now())


def test_a_hidden_wall_filling_the_view_is_an_unmapped_obstacle_not_a_lost_robot():
    """Creeping up to a wall the prior map lacks, the camera's beams all fall short while the side
    sonars fit: the filter flags an obstacle for mapping and stays localized (it used to declare
    itself lost about a second in, and a lost robot never maps)."""
    hidden = [[(2.2, 1.9), (2.23, 1.9), (2.23, 2.8), (2.2, 2.8)]]
    arena = ArenaMap(
        bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=1.0, y=2.5, theta=0.0), hidden_walls=hidden
    )
    hal = make_sim_hal(arena, RSS, 0)
    pf = ParticleFilter(
        OccupancyGrid.from_map(arena, include_hidden=False), LocalizationParams(), np.random.default_rng(0)
    )
    pf.reset_at((1.0, 2.5, 0.0))
    flagged, lost = 0, []
    for result in _drive_straight(hal, pf, 0.1, ticks=90):
        flagged += result.unmapped
        lost.append(pf.is_lost(hal.clock.now()))
    assert flagged >= 1
    assert not any(lost[:40])  # the 4 s the excuse lasts (the mapper, not run here, takes a second)
    assert lost[-1]  # unmapped for longer, it stops being excused (after 7.8 s: a correction every 6 cm)
    pose, _ = pf.estimate()
    assert math.hypot(pose[0] - hal.world.pose[0], pose[1] - hal.world.pose[1]) < 0.1


def test_a_bump_respread_keeps_a_localized_robot_where_it_was():
    """After a bump the collision state re-spreads the filter round its estimate. A cloud spread afresh
    could settle on a wrong pose that fits as well (0.2 m along a corridor, traced in a round); with
    half of it kept where it was, the estimate stays put while the robot drives on."""
    arena = ArenaMap(
        bounds=Bounds(xmin=0, ymin=0, xmax=4, ymax=0.7), start=Pose(x=1.0, y=0.35, theta=0.0)
    )  # a corridor: along it only the far end tells where the robot is
    hal = make_sim_hal(arena, RSS, 0)
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    pf = ParticleFilter(grid, LocalizationParams(), np.random.default_rng(1))
    pf.reset_at((1.0, 0.35, 0.0), 0.01, 0.01)
    pf.respread(0.2, 0.2, keep=0.5)
    errors = []
    for _ in _drive_straight(hal, pf, 0.15, ticks=40):
        pose, _ = pf.estimate()
        errors.append(math.hypot(pose[0] - hal.world.pose[0], pose[1] - hal.world.pose[1]))
        assert not pf.is_lost(hal.clock.now())
    assert max(errors) < 0.05


@pytest.mark.parametrize("filter_map", ["walls", "with the tower"])
def test_a_tower_the_robot_released_does_not_pull_the_filter_off(filter_map):
    """No sonar or depth row sees a tower (the sonars are above it, the depth rows look above the
    horizon), so the planner keeps clear of it but the filter must not expect it: driving past one
    with it in the filter's map, the estimate goes off (a robot 0.26 m off then knocked its tower
    over, traced)."""
    arena = room()
    hal = make_sim_hal(arena, RSS, 0)
    rmap = RobotMap(OccupancyGrid.from_map(arena, include_hidden=False))
    rmap.add_obstacle([(1.95, 1.35), (2.13, 1.35), (2.13, 1.53), (1.95, 1.53)])  # ahead of the robot
    assert not rmap.walls_grid().occupied.sum() == rmap.grid.occupied.sum()
    grid = rmap.walls_grid() if filter_map == "walls" else rmap.grid
    pf = ParticleFilter(grid, LocalizationParams(), np.random.default_rng(0))
    pf.reset_at((1.0, 1.5, 0.0), 0.01, 0.01)
    pf.respread(0.2, 0.2)  # a bump on the way
    errors = []
    for _ in _drive_straight(hal, pf, 0.15, ticks=40):
        pose, _ = pf.estimate()
        errors.append(math.hypot(pose[0] - hal.world.pose[0], pose[1] - hal.world.pose[1]))
    if filter_map == "walls":
        assert max(errors) < 0.05
    else:
        assert max(errors) > 0.05  # the failure the walls-only map avoids


def test_a_global_reset_forgets_the_walls_mapped_from_the_pose_it_gives_up():
    """Lost without knowing it, a robot maps walls where its wrong pose puts what it sees. Its
    global reset starting from those walls localized the fallback 3.3-3.8 m off for the rest of the
    round (kidnap seeds 2 and 7, traced); the reset drops them, and the sensors map the real ones again."""
    from shelterbot.behaviours.leaves.access import robot_map
    from shelterbot.behaviours.leaves.localization import ResetArgs, ResetLocalization
    from shelterbot.engine.blackboard import Blackboard
    from shelterbot.engine.context import Devices, RunContext

    arena = room()
    hal = make_sim_hal(arena, RSS, 0)
    ctx = RunContext(Blackboard([]), hal.clock, RSS, Devices.of(hal.devices), prior_map=arena.prior())
    rmap = robot_map(ctx)
    phantom = np.array([(2.0 + 0.02 * k, 1.0) for k in range(20)])  # a wall the room does not have
    assert rmap.add_points(phantom)
    ctx.world.filter = ParticleFilter(rmap.walls_grid(), LocalizationParams(), np.random.default_rng(0))

    ResetLocalization("reset", ResetArgs(around_estimate=True), ctx, {}).step()
    assert rmap.segments  # a bump's re-spread round the estimate keeps them
    ResetLocalization("reset", ResetArgs(), ctx, {}).step()
    assert not rmap.segments
    prior = OccupancyGrid.from_map(arena, include_hidden=False)
    assert np.array_equal(ctx.world.filter.grid.occupied, prior.occupied)  # the filter weighs on the prior map
