"""The simulated world: driving, sensors, camera, grasping, the hopper and its tower, determinism."""

import math

import cv2
import numpy as np
import pytest

from shelterbot.behaviours.skills.arm import reach
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.model import ArenaMap, Block, Bounds, Pose, Site
from shelterbot.sim.faults import Faults
from shelterbot.sim.scoring import score

RSS = load_profile("rss2015")


def open_arena(**kw) -> ArenaMap:
    return ArenaMap(bounds=Bounds(xmin=0, ymin=0, xmax=5, ymax=3), start=Pose(x=1.0, y=1.5, theta=0.0), **kw)


def sim(arena=None, profile=RSS, seed=0, faults=None, camera_size=None):
    hal = make_sim_hal(arena or open_arena(), profile, seed, faults, camera_size)
    return hal, hal.world


def wait(hal, seconds):
    hal.clock.sleep_until(hal.clock.now() + seconds)


def encoder_distance(hal, start):
    d = RSS.drive
    now = hal.devices["encoders"].read()
    ticks = ((now.left_ticks - start.left_ticks) + (now.right_ticks - start.right_ticks)) / 2
    return ticks / d.ticks_per_rev * 2 * math.pi * d.wheel_radius


def test_driving_one_metre_straight_moves_one_metre_and_the_encoders_agree():
    hal, world = sim()
    drive, start = hal.devices["drive"], hal.devices["encoders"].read()
    x0 = world.pose[0]
    for _ in range(400):  # a P controller on the encoder distance, at 10 Hz
        remaining = 1.0 - encoder_distance(hal, start)
        if abs(remaining) < 0.003:
            break
        speed = max(-6.0, min(6.0, 12.0 * remaining))
        drive.set_velocity(speed, speed)
        wait(hal, 0.1)
    drive.stop()
    wait(hal, 1.0)
    moved = world.pose[0] - x0
    assert moved == pytest.approx(1.0, abs=0.02)
    assert encoder_distance(hal, start) == pytest.approx(moved, abs=0.01)
    assert abs(world.pose[1] - 1.5) < 0.02


def test_a_robot_driven_into_a_wall_stalls_and_its_bumpers_close():
    hal, world = sim()
    world.set_pose(4.5, 1.5, 0.0)  # 0.311 m from the wall at x = 5: its front is 0.12 m away
    hal.devices["drive"].set_pwm(200, 200)
    wait(hal, 2.0)
    start = hal.devices["encoders"].read()
    wait(hal, 1.0)
    assert abs(encoder_distance(hal, start)) < 0.005  # driven, but no motion: the stall
    assert world.pose[0] == pytest.approx(5.0 - 0.189, abs=0.01)
    bump = hal.devices["bumpers"].read()
    assert bump.front_left and bump.front_right


def test_a_sonar_facing_a_wall_reads_its_distance():
    hal, world = sim()
    world.set_pose(3.5, 1.5, 0.0)
    sonars = hal.devices["sonars"]
    readings = np.array([sonars.read()["front_left"] for _ in range(200)])
    expected = 5.0 - (3.5 + 0.189)
    noise = RSS.sonar.noise_sd + RSS.sonar.noise_rel * expected
    valid = readings[np.isfinite(readings)]
    assert len(valid) > 180  # about 1% dropouts
    assert np.mean(valid) == pytest.approx(expected, abs=0.01)
    assert np.std(valid) == pytest.approx(noise, rel=0.3)
    world.set_pose(4.75, 1.5, 0.0)  # closer than the minimum range: invalid
    assert math.isnan(sonars.read()["front_left"])


def test_sonar_dropout_fault():
    hal, _world = sim(faults=Faults(sonar_dropout=0.5))
    lost = np.mean([math.isnan(r) for _ in range(100) for r in hal.devices["sonars"].read().ranges])
    assert 0.4 < lost < 0.62


def red_mask(rgb):
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    return cv2.inRange(hsv, (0, 120, 60), (8, 255, 255)) | cv2.inRange(hsv, (172, 120, 60), (180, 255, 255))


def test_a_red_block_one_metre_ahead_shows_where_and_as_far_as_expected():
    cam_x = RSS.camera.x
    hal, _ = sim(open_arena(blocks=[Block(x=1.0 + cam_x + 1.0, y=1.5, colour="red")]))
    frame = hal.devices["camera"].read()
    mask = red_mask(frame.rgb)
    _ys, xs = np.nonzero(mask)
    assert len(xs) > 15
    assert xs.mean() == pytest.approx(RSS.camera.width / 2, abs=1.5)
    # the block's front face is 0.975 m ahead of the camera and 0.3 m below it; depth is measured
    # along the (tilted) optical axis
    depth = np.nanmedian(frame.depth[mask > 0])
    pitch, drop = RSS.camera.pitch, RSS.camera.z - 0.025
    assert depth == pytest.approx(0.975 * math.cos(pitch) + drop * math.sin(pitch), abs=0.03)
    # 20 degrees to the left: the column moves left by fx * tan(20 deg)
    a = math.radians(20)
    hal, _world = sim(open_arena(blocks=[Block(x=1.0 + cam_x + math.cos(a), y=1.5 + math.sin(a), colour="red")]))
    xs = np.nonzero(red_mask(hal.devices["camera"].read().rgb))[1]
    assert xs.mean() == pytest.approx(RSS.camera.width / 2 - RSS.camera.fx * math.tan(a), abs=2.5)


def test_camera_resolution_depth_range_and_frame_drops():
    hal, _ = sim(camera_size=(640, 480))
    frame = hal.devices["camera"].read()
    assert frame.rgb.shape == (480, 640, 3) and frame.depth.shape == (480, 640)
    valid = frame.depth[np.isfinite(frame.depth)]
    assert valid.min() >= RSS.camera.depth_min and valid.max() <= RSS.camera.depth_max
    assert np.isnan(frame.depth[-1, :]).all()  # the floor just ahead is nearer than the depth camera sees
    hal, _ = sim(faults=Faults(camera_drop=1.0))
    assert hal.devices["camera"].read() is None


def test_a_camera_frame_shows_the_scene_of_its_read_time_whenever_its_pixels_are_used():
    """Frames are drawn on first use: a frame looked at late, or never, changes no pixel of any frame."""
    arena = open_arena(blocks=[Block(x=1.6, y=1.5, colour="red"), Block(x=1.9, y=1.3, colour="green")])
    faults = Faults(camera_realism=1.0, lighting=0.2)
    at_once, _ = sim(arena, seed=4, faults=faults)
    late, _ = sim(arena, seed=4, faults=faults)
    seen = []
    for hal, look_now in ((at_once, True), (late, False)):
        first = hal.devices["camera"].read()
        pixels = (first.rgb.copy(), first.depth.copy()) if look_now else None
        hal.devices["drive"].set_velocity(0.2, 0.35)  # the robot turns away, the blocks fall out of view
        wait(hal, 1.5)
        skipped = hal.devices["camera"].read()  # never looked at in the late run
        if look_now:
            skipped.rgb  # noqa: B018 - drawn in this run only
        third = hal.devices["camera"].read()
        seen.append(((first.rgb, first.depth) if pixels is None else pixels, (third.rgb, third.depth)))
    (now_first, now_third), (late_first, late_third) = seen
    for a, b in ((now_first, late_first), (now_third, late_third)):
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1], equal_nan=True)
    assert not np.array_equal(now_first[0], now_third[0])  # the view did change in between


def put_tip(hal, x, z, gripper_us, settle=1.5):
    pulses = reach(RSS.arm, x, z)
    assert pulses is not None
    hal.devices["arm"].command(pulses.shoulder_us, pulses.elbow_us, gripper_us)
    wait(hal, settle)


def grasp_block_at(hal, world, x_robot):
    arm = RSS.arm
    put_tip(hal, x_robot, 0.03, arm.gripper_open_us)
    put_tip(hal, x_robot, 0.03, arm.gripper_closed_us, settle=0.6)
    return world.held is not None


def test_a_grasp_in_reach_succeeds_and_one_out_of_reach_fails():
    hal, world = sim(open_arena(blocks=[Block(x=1.0 + 0.30, y=1.5, colour="blue")]))
    assert grasp_block_at(hal, world, 0.30)
    assert world.held == ("blue", 1) and not world.blocks
    assert hal.devices["bumpers"].read().gripper
    hal, world = sim(open_arena(blocks=[Block(x=1.0 + 0.36, y=1.5, colour="blue")]))
    assert not grasp_block_at(hal, world, 0.30)  # 6 cm beyond the jaws
    assert world.held is None and len(world.blocks) == 1


def test_grasp_failure_fault():
    hal, world = sim(open_arena(blocks=[Block(x=1.3, y=1.5, colour="blue")]), faults=Faults(grasp_failure=1.0))
    assert not grasp_block_at(hal, world, 0.30)


def deposit(hal, world, colour, flipper):
    world.add_block(*world.to_world(0.30, 0.0), colour)
    assert grasp_block_at(hal, world, 0.30)
    hal.devices["hopper"].set_flipper(flipper)
    put_tip(hal, RSS.arm.funnel_x, RSS.arm.funnel_z, RSS.arm.gripper_closed_us, settle=2.0)
    put_tip(hal, RSS.arm.funnel_x, RSS.arm.funnel_z, RSS.arm.gripper_open_us, settle=0.6)


def test_six_deposits_and_a_release_leave_a_standing_3x2_tower():
    hal, world = sim(open_arena(sites=[Site(x=0.75, y=1.5)]))
    for k, colour in enumerate(["red", "blue", "green", "yellow", "orange", "red"]):
        deposit(hal, world, colour, "A" if k % 2 == 0 else "B")
    assert hal.devices["hopper"].read().columns == (3, 3)
    hal.devices["hopper"].set_door(True)
    hal.devices["drive"].set_velocity(3.0, 3.0)
    wait(hal, 1.2)
    hal.devices["drive"].stop()
    wait(hal, 0.5)
    hal.devices["hopper"].set_door(False)
    result = score(world)
    assert len(result.towers) == 1
    tower = result.towers[0]
    assert (tower.blocks, tower.columns) == (6, 2)
    assert tower.distance_to_site_m < 0.05
    assert result.blocks_placed == 6


@pytest.mark.parametrize("load,expected", [((0, 0), []), ((3, 0), [3]), ((3, 1), [4])])
def test_hopper_release_with_the_documents_loads(load, expected):
    hal, world = sim()
    world.hopper.columns = [["red"] * load[0], ["blue"] * load[1]]
    hal.devices["hopper"].set_door(True)
    hal.devices["drive"].set_velocity(3.0, 3.0)
    wait(hal, 1.2)
    hal.devices["drive"].stop()
    hal.devices["hopper"].set_door(False)
    assert [t.blocks for t in score(world).towers] == expected


def test_closing_the_door_on_the_tower_knocks_it_over():
    hal, world = sim()
    world.hopper.columns = [["red"] * 3, ["blue"] * 3]
    hal.devices["hopper"].set_door(True)
    wait(hal, 0.3)
    hal.devices["hopper"].set_door(False)  # without driving away first
    assert score(world).towers == []
    assert len(world.blocks) == 6


def test_a_block_where_the_robot_starts_is_moved_clear_of_its_base_and_not_dragged_along():
    """challenge_2012 puts a block on the start: inside the base, the physics dragged it along for
    89 s and left it beside the site."""
    hal, world = sim(open_arena(blocks=[Block(x=1.0, y=1.5, colour="red")]))
    (block,) = world.blocks.values()
    at_start = tuple(block.body.position)
    assert math.hypot(at_start[0] - 1.0, at_start[1] - 1.5) > RSS.footprint_side / 2  # clear of the base
    assert any("under the robot's start" in text for _, text in world.events)
    hal.devices["drive"].set_velocity(4.0, 4.0)  # about 1 m ahead
    wait(hal, 4.0)
    hal.devices["drive"].stop()
    assert world.pose[0] > 1.8
    assert math.dist(tuple(block.body.position), at_start) < 0.1  # left where it was


def test_a_block_in_the_drive_over_channel_at_the_start_stays_there():
    _, world = sim(open_arena(blocks=[Block(x=1.0, y=1.5, colour="red")]), profile=load_profile("drive_over"))
    assert not any("under the robot's start" in text for _, text in world.events)


def test_drive_over_collects_blocks_and_leaves_a_wall():
    profile = load_profile("drive_over")
    blocks = [Block(x=1.6 + 0.3 * k, y=1.5, colour="green") for k in range(3)]
    hal, world = sim(open_arena(blocks=blocks), profile=profile)
    hal.devices["drive"].set_velocity(4.0, 4.0)  # 0.25 m/s for 6 s: over all three
    wait(hal, 6.0)
    hal.devices["drive"].stop()
    wait(hal, 0.5)
    assert hal.devices["channel"].count() == 3 and not world.blocks
    hal.devices["channel"].set_rear_wall(True)
    hal.devices["drive"].set_velocity(3.0, 3.0)
    wait(hal, 1.5)
    hal.devices["drive"].stop()
    ys = [b.body.position[1] for b in world.blocks.values()]
    xs = sorted(b.body.position[0] for b in world.blocks.values())
    assert len(xs) == 3 and max(abs(y - 1.5) for y in ys) < 0.02
    assert np.diff(xs).max() < 0.06  # side by side: a one-block-high wall


def test_a_kidnap_moves_the_robot_without_telling_the_encoders():
    hal, world = sim(faults=Faults(kidnap_at_s=1.0))
    before = world.pose
    start = hal.devices["encoders"].read()
    wait(hal, 1.5)
    assert math.hypot(world.pose[0] - before[0], world.pose[1] - before[1]) > 0.05
    assert encoder_distance(hal, start) == pytest.approx(0.0, abs=1e-3)


def scripted_run(seed):
    hal, world = sim(open_arena(blocks=[Block(x=2.5, y=1.6, colour="red")]), seed=seed)
    out = []
    for k in range(30):
        hal.devices["drive"].set_pwm(120 + 3 * k, 160 - 2 * k)
        wait(hal, 0.1)
        frame = hal.devices["camera"].read()
        sonar = tuple(np.nan_to_num(hal.devices["sonars"].read().ranges, nan=-1.0))  # NaN != NaN
        out.append(
            (
                world.pose,
                hal.devices["encoders"].read(),
                sonar,
                frame.rgb.tobytes(),
                np.nan_to_num(frame.depth, nan=-1).tobytes(),
            )
        )
    return out


def test_the_same_seed_gives_the_same_run_bit_for_bit():
    a, b, c = scripted_run(3), scripted_run(3), scripted_run(4)
    assert a == b
    assert a != c


def test_the_extra_wall_fault_closes_a_corridor_and_keeps_the_arena_solvable():
    import numpy as np

    from shelterbot.maps.generate import generate_arena, reach_report
    from shelterbot.sim.faults import corridor_wall

    arena = generate_arena(1000)
    walled = corridor_wall(arena, np.random.default_rng(1))
    assert len(walled.hidden_walls) == len(arena.hidden_walls) + 1
    assert reach_report(walled) == []  # the site and every block still reachable, another way
    assert walled.prior() == arena.prior()  # the robot is not told


def test_the_pushed_blocks_fault_moves_every_loose_block():
    from shelterbot.maps.generate import generate_arena
    from shelterbot.sim.faults import Faults
    from shelterbot.sim.world import SimWorld

    world = SimWorld(generate_arena(1001), load_profile("rss2015"), 3, Faults(push_blocks_at_s=0.5))
    before = {i: tuple(b.body.position) for i, b in world.blocks.items()}
    world.step_until(1.0)
    moved = [math.dist(before[i], tuple(b.body.position)) for i, b in world.blocks.items()]
    assert moved and min(moved) >= 0.2 and any("pushed" in what for _, what in world.events)
