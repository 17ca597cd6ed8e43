"""The simulated camera made as hard as a real one (`--faults camera_realism=R`)."""

import numpy as np

from shelterbot.behaviours.skills.block_detection import detect_blocks
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.model import ArenaMap, Block, Bounds, Pose
from shelterbot.sim.faults import Faults

RSS = load_profile("rss2015")
ARENA = ArenaMap(
    bounds=Bounds(xmin=0, ymin=0, xmax=4, ymax=3),
    start=Pose(x=1.0, y=1.5),
    obstacles=[[(3.0, 0.5), (3.1, 0.5), (3.1, 2.5), (3.0, 2.5)]],
    blocks=[Block(x=2.2, y=1.5, colour="green")],
)


def frame(realism: float, seed: int = 4):
    hal = make_sim_hal(ARENA, RSS, seed, Faults(camera_realism=realism))
    return hal.devices["camera"].read()


def test_realism_zero_renders_as_before_and_one_is_harder_but_repeatable():
    plain, again = frame(0.0), frame(0.0)
    assert np.array_equal(plain.rgb, again.rgb)
    hard, hard_again = frame(1.0), frame(1.0)
    assert np.array_equal(hard.rgb, hard_again.rgb)  # the same seed, the same clutter and light
    floor = (slice(100, 120), slice(0, 160))
    assert hard.rgb[floor].std() > 2 * plain.rgb[floor].std()  # tiles, seams and grain on the floor
    assert not np.array_equal(hard.rgb, frame(1.0, seed=5).rgb)


def test_the_block_is_still_found_on_the_hard_camera():
    for seed in range(4):
        f = frame(1.0, seed)
        found = [d for d in detect_blocks(f.rgb, f.depth, f.spec, RSS.vision) if d.colour == "green"]
        assert len(found) == 1 and abs(found[0].ground_range - (2.2 - 1.0 - RSS.camera.x)) < 0.1


def test_camera_realism_is_a_checked_setting():
    assert Faults.parse("camera_realism=0.5").camera_realism == 0.5
    try:
        Faults.parse("camera_realism=2")
    except Exception as exc:
        assert "camera_realism" in str(exc)
    else:
        raise AssertionError("camera_realism above 1 was accepted")


def test_the_frame_is_the_same_whether_the_decals_out_of_view_are_cut_or_not(monkeypatch):
    """The renderer hands the texture pass only the decals a frame can show: every frame from 300
    poses over a cluttered arena, by walls and in the open, is the same bit for bit as with all."""
    from shelterbot.maps.families import generate
    from shelterbot.sim.camera import CameraRenderer, Scene
    from shelterbot.sim.camera_realism import Clutter

    arena = generate("classic", 9000)
    hal = make_sim_hal(arena, RSS, 7, Faults(camera_realism=1.0))
    renderer = CameraRenderer(hal.world, RSS.camera)
    rng = np.random.default_rng(11)
    b = arena.bounds
    frames = []
    for _ in range(300):
        x, y, th = rng.uniform(b.xmin, b.xmax), rng.uniform(b.ymin, b.ymax), rng.uniform(-np.pi, np.pi)
        light = (np.ones(3, np.float32), 0.1, 0.0, 0.1, 0.0)
        frames.append(Scene(x, y, RSS.camera.z, th, [], light, np.float32(1.0), 0))
    cut = [renderer.draw(scene)[0] for scene in frames]
    monkeypatch.setattr(Clutter, "in_view", lambda self, *args: self)
    every = [renderer.draw(scene)[0] for scene in frames]
    assert all(np.array_equal(a, e) for a, e in zip(cut, every, strict=True))
    assert len(renderer.clutter.wall) > 5 and len(renderer.clutter.tapes) > 2  # there is clutter to cut
