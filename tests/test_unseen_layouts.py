"""Arenas unlike the classic generator's: exploration reaches every part of an S-shaped route, and
blocks in a corner or by a wall are collected, with clean sensors and noisy ones."""

import math
from pathlib import Path

import pytest

from shelterbot.engine.loader import load_mission
from shelterbot.engine.runner import Engine
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.families import generate
from shelterbot.maps.model import ArenaMap, Block, Bounds, Pose, Site
from shelterbot.sim.faults import Faults
from shelterbot.sim.scoring import score
from shelterbot.sim.sensors import read_bumpers

MISSIONS = Path(__file__).parent.parent / "missions"


def test_exploration_enters_every_leg_of_an_s_corridor():
    """No blocks to distract it: the primary's exploration alone must take the robot through both
    doors of the S within 300 s, from whichever leg it starts in."""
    arena = generate("s-corridor", 21).model_copy(update={"blocks": []})
    x1, x2 = sorted(min(x for x, _ in wall) for wall in arena.obstacles)
    mission = load_mission(MISSIONS / "primary.yaml")
    hal = make_sim_hal(arena, mission.robot, 21)
    entered: dict[int, float] = {}

    def note_leg(engine: Engine) -> None:
        x = hal.world.pose[0]
        entered.setdefault(0 if x < x1 else 1 if x < x2 + 0.05 else 2, hal.world.time)

    Engine(mission, hal, None, seed=21, duration_s=300.0, prior_map=arena.prior(), on_tick=note_leg).run()
    assert sorted(entered) == [0, 1, 2], entered


NOISY = Faults(camera_realism=1.0, sonar_dropout=0.1, encoder_slip=0.02, camera_drop=0.1)


@pytest.mark.parametrize("faults", [Faults(), NOISY], ids=["clean", "noisy"])
def test_a_block_in_a_corner_and_one_by_a_wall_are_both_collected(faults):
    """0.15 m from each of two walls, and 0.10 m from one: both end up in the hopper."""
    arena = ArenaMap(
        bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3),
        start=Pose(x=1.5, y=1.5, theta=3.9),
        sites=[Site(x=2.2, y=2.4)],
        blocks=[Block(x=0.15, y=0.15, colour="red"), Block(x=2.9, y=1.5, colour="blue")],
    )
    mission = load_mission(MISSIONS / "primary.yaml")
    hal = make_sim_hal(arena, mission.robot, 2, faults)
    Engine(mission, hal, None, seed=2, duration_s=240.0, prior_map=arena.prior()).run()
    result = score(hal.world)
    assert result.blocks_placed + result.blocks_held == 2


@pytest.mark.parametrize("faults", [Faults(), NOISY], ids=["clean", "noisy"])
def test_the_drive_over_robot_leaves_a_block_by_a_wall_alone_and_takes_the_free_ones(faults):
    """A block 0.10 m from a wall cannot pass under a base 0.38 m wide as it lies: the drive-over
    robot tries it twice at most (a bump can push such a block clear: forbidding the try lost 5
    walls of 100 on the bench), then leaves it alone, and takes in the two free blocks before
    deploy time."""
    wall_block = (2.9, 1.5)
    arena = ArenaMap(
        bounds=Bounds(xmin=0, ymin=0, xmax=3, ymax=3),
        start=Pose(x=1.6, y=1.5, theta=0.0),  # facing the block by the wall
        sites=[Site(x=1.5, y=0.45)],
        blocks=[
            Block(x=wall_block[0], y=wall_block[1], colour="red"),
            Block(x=0.7, y=0.9, colour="blue"),
            Block(x=0.7, y=2.2, colour="green"),
        ],
    )
    mission = load_mission(MISSIONS / "drive_over.yaml")
    hal = make_sim_hal(arena, mission.robot, 2, faults)
    taken: dict[int, float] = {}  # blocks in the channel -> when first
    bumps: list[float] = []  # times a front bumper closed by the block at the wall
    pressed_before = False

    def watch(engine: Engine) -> None:
        nonlocal pressed_before
        world = hal.world
        taken.setdefault(len(world.channel), world.time)
        pressed = read_bumpers(world).any_front
        if pressed and not pressed_before and math.dist(world.pose[:2], wall_block) < 0.45:
            bumps.append(world.time)
        pressed_before = pressed

    Engine(mission, hal, None, seed=2, duration_s=240.0, prior_map=arena.prior(), on_tick=watch).run()
    tries = [t for k, t in enumerate(bumps) if k == 0 or t - bumps[k - 1] > 5.0]  # a push presses it more than once
    assert len(tries) <= 2, bumps
    assert 2 in taken and taken[2] < 180.0, taken  # deploy time is 60 s before the end
