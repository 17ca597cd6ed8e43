"""The fast paths give what the plain ones give: the fused document-model kernel to float rounding,
bit for bit on any number of threads; the thread choice follows the faster count; vision on a large
frame reports in its own pixels what the detector finds on the shrunk copy; the compiled footprint
checks, their steps and the renderer's compiled box and ball passes answer as their numpy references."""

import math

import numba
import numpy as np
import pytest

from shelterbot.behaviours.skills import localization
from shelterbot.behaviours.skills.block_detection import detect_blocks
from shelterbot.behaviours.skills.localization import CAST_MARGIN_M, Beams, LocalizationParams, ParticleFilter
from shelterbot.behaviours.skills.range_model import document_log_likelihood
from shelterbot.common.thread_choice import EXPLORE_EVERY, ThreadChoice
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.generate import generate_arena
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map


def random_beams(rng: np.random.Generator, n: int) -> Beams:
    cones = np.where(rng.random(n) < 0.6, 0.2, 0.0)  # sonars have a cone, depth fiducials none
    return Beams(
        rng.uniform(-0.1, 0.1, n),
        rng.uniform(-0.1, 0.1, n),
        rng.uniform(-3, 3, n),
        rng.uniform(0.05, 3.2, n),
        np.full(n, 3.5),
        cones,
    )


def test_the_fused_kernel_weighs_particles_as_the_numpy_path_and_the_same_on_any_thread_count(monkeypatch):
    arena = load_map()[0]
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    pf = ParticleFilter(grid, LocalizationParams(particles=1000), np.random.default_rng(1))
    pf.reset_at((arena.start.x, arena.start.y, arena.start.theta), spread_xy=0.6, spread_theta=1.5)
    rng = np.random.default_rng(7)
    p = pf.params
    try:
        for n in range(2, 13):  # up to max_beams
            beams = random_beams(rng, n)
            reach = np.minimum(beams.max_range.max(), beams.range + (p.max_deviation_m + CAST_MARGIN_M))
            fused = {}
            for threads in (1, 2):
                numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
                fused[threads] = document_log_likelihood(grid, pf.particles, beams, reach, p.max_deviation_m, p.alpha)
            assert np.array_equal(fused[1], fused[2]), n
            monkeypatch.setattr(localization, "compiled_kernels", lambda: False)
            plain = pf.log_likelihood(pf.particles, beams)
            monkeypatch.undo()
            # the numpy path casts in float32: the two differ by rounding only, never by a cell
            assert np.abs(fused[1] - plain).max() < 1e-4, n
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def test_the_thread_choice_drops_first_calls_uses_the_faster_count_and_keeps_trying_the_other():
    choice = ThreadChoice(2)
    times = {1: 2.0, 2: 1.0}
    picked = []
    for _ in range(4 * EXPLORE_EVERY):
        count = choice.choose()
        picked.append(count)
        choice.record(count, 100.0 if len(picked) <= 2 else times[count])  # the first calls compile
    assert picked[:4] == [1, 1, 2, 2]  # each count once to warm up, once to time
    assert picked[-EXPLORE_EVERY:].count(2) >= EXPLORE_EVERY - 1  # two threads are faster here...
    times = {1: 2.0, 2: 6.0}  # ...until the other core gets busy
    for _ in range(6 * EXPLORE_EVERY):
        count = choice.choose()
        choice.record(count, times[count])
        picked.append(count)
    assert picked[-EXPLORE_EVERY:].count(1) >= EXPLORE_EVERY - 1
    assert 2 in picked[-3 * EXPLORE_EVERY :]  # still tried now and then


def test_a_640x480_frame_is_detected_on_a_shrunk_copy_and_reported_in_its_own_pixels():
    profile = load_profile("rss2015")
    arena = generate_arena(11).model_copy(update={"blocks": []})
    hals = {size: make_sim_hal(arena, profile, 1, camera_size=size) for size in ((160, 120), (640, 480))}
    world = hals[(160, 120)].world
    for i, j in np.argwhere(world.grid.distance > 0.3)[::5]:  # a pose with 1.7 m of floor ahead
        x, y = world.grid.cell_centre(i, j)
        if all(world.segments.cast(x, y, a, 1.7) >= 1.7 for a in (-0.25, 0.0, 0.25)):
            break
    for distance, bearing, colour in ((0.7, 0.2, "red"), (1.0, -0.15, "green"), (1.4, 0.0, "blue")):
        found = {}
        for size, hal in hals.items():
            hal.world.set_pose(float(x), float(y), 0.0)
            for block in list(hal.world.blocks.values()):
                hal.world.remove_block(block)
            cam = hal.world.to_world(profile.camera.x, 0.0)
            hal.world.add_block(
                cam[0] + distance * math.cos(bearing), cam[1] + distance * math.sin(bearing), colour, 1, 0.3
            )
            frame = hal.devices["camera"].read()
            (found[size],) = detect_blocks(frame.rgb, frame.depth, frame.spec, profile.vision)
        small, large = found[(160, 120)], found[(640, 480)]
        assert large.colour == colour and abs(large.bearing - bearing) < math.radians(2)
        assert abs(large.ground_range - distance) < 0.05 * distance
        assert abs(large.u / 4 - small.u) < 1.5 and abs(large.v / 4 - small.v) < 1.5  # in the large frame's pixels
        assert abs(large.area / 16 - small.area) < 0.35 * small.area


def test_systematic_resampling_gives_each_particle_its_share_and_repeats_by_seed():
    from shelterbot.behaviours.skills.localization import _systematic

    rng = np.random.default_rng(4)
    for n in (10, 1000, 5000):
        weights = rng.random(n) ** 8
        weights /= weights.sum()
        index = _systematic(weights, np.random.default_rng(9))
        assert index.dtype == np.int32 and len(index) == n and np.all(np.diff(index) >= 0)
        copies = np.bincount(index, minlength=n)
        assert np.all(copies >= np.floor(n * weights) - 1) and np.all(copies <= np.ceil(n * weights) + 1)
        assert np.array_equal(index, _systematic(weights, np.random.default_rng(9)))


class _State:
    """Stands in for an OMPL SE(2) state: the checker only reads these three."""

    def __init__(self, x: float, y: float, yaw: float):
        self.x, self.y, self.yaw = x, y, yaw

    def getX(self) -> float:
        return self.x

    def getY(self) -> float:
        return self.y

    def getYaw(self) -> float:
        return self.yaw


def numpy_footprint_check(cspace, poses: np.ndarray) -> np.ndarray:
    """The vectorised check the compiled `all_valid` replaced, kept here as its reference: the
    clearance screen, then the outline's cells for the poses in between."""
    grid = cspace.grid
    clearance = grid.clearance(poses[:, 0], poses[:, 1])
    out = clearance >= cspace.outer
    maybe = np.nonzero((clearance >= cspace.inner) & ~out)[0]
    p = poses[maybe]
    c, s = np.cos(p[:, 2:3]), np.sin(p[:, 2:3])
    px = p[:, 0:1] + c * cspace.outline[:, 0] - s * cspace.outline[:, 1]
    py = p[:, 1:2] + s * cspace.outline[:, 0] + c * cspace.outline[:, 1]
    i, j = grid.to_cell(px, py)
    out[maybe] = ~grid.occupied[i, j].any(axis=1)
    return out


def test_the_compiled_footprint_checks_answer_as_the_numpy_ones_near_walls_and_in_the_open():
    from shelterbot.maps.cspace import CSpace

    arena = load_map()[0]
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    cspace = CSpace(grid, 0.3, tail=(-0.28, 0.1))
    rng = np.random.default_rng(4)
    rows, cols = grid.shape
    n = 4000
    poses = np.column_stack(
        [
            rng.uniform(grid.x0 - 0.1, grid.x0 + cols * grid.resolution + 0.1, n),
            rng.uniform(grid.y0 - 0.1, grid.y0 + rows * grid.resolution + 0.1, n),
            rng.uniform(-4, 4, n),
        ]
    )
    plain = numpy_footprint_check(cspace, poses)
    assert 0.1 < plain.mean() < 0.9  # both answers are common
    check = cspace.state_checker()
    assert [check(_State(*p)) for p in poses] == [cspace.valid(*p) for p in poses]
    one_by_one = [cspace.all_valid(p[0:1], p[1:2], p[2:3]) for p in poses]
    assert one_by_one == plain.tolist()
    runs = [(k, k + 3) for k in range(0, n, 3)]  # runs of poses: valid only when every one is
    together = [cspace.all_valid(poses[a:b, 0], poses[a:b, 1], poses[a:b, 2]) for a, b in runs]
    assert together == [bool(plain[a:b].all()) for a, b in runs]
    assert any(together) and not all(together)


def test_the_motion_checks_steps_are_numpys_linspace_to_the_last_bit():
    from shelterbot.maps.cspace import steps_to

    rng = np.random.default_rng(3)
    for n, stop in zip(rng.integers(2, 400, 3000), rng.uniform(-7, 7, 3000), strict=True):
        assert steps_to(float(stop), int(n)).tobytes() == np.linspace(0, float(stop), int(n)).tobytes()
    for stop in (0.0, -0.0, 1.0, 5e-324):
        assert steps_to(stop, 7).tobytes() == np.linspace(0, stop, 7).tobytes()


def test_the_compiled_motion_check_answers_as_ompls_own_discrete_validator():
    """Every motion the planner's compiled validator judges, OMPL's default validator (the
    validity callback at each of its steps) judges the same: so plans are the same."""
    ob = pytest.importorskip("ompl.base")
    og = pytest.importorskip("ompl.geometric")
    from shelterbot.behaviours.skills.planning import _compiled_motion_validator, ompl_setup
    from shelterbot.maps.cspace import CSpace

    arena = load_map()[0]
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    cspace = CSpace(grid, 0.3, tail=(-0.28, 0.1))
    rows, cols = grid.shape
    space, setup, info = ompl_setup(ob, og, cspace, 0.025)
    setup.setPlanner(og.RRT(info))
    setup.setup()
    compiled = _compiled_motion_validator(ob, info, space, cspace)
    rng = np.random.default_rng(5)
    a, b = space.allocState(), space.allocState()
    answers = []
    for _ in range(3000):
        x = rng.uniform(grid.x0, grid.x0 + cols * grid.resolution)
        y = rng.uniform(grid.y0, grid.y0 + rows * grid.resolution)
        a.setX(x)
        a.setY(y)
        a.setYaw(rng.uniform(-math.pi, math.pi))  # across the +-pi seam too
        b.setX(x + rng.uniform(-0.6, 0.6))
        b.setY(y + rng.uniform(-0.6, 0.6))
        b.setYaw(rng.uniform(-math.pi, math.pi))
        ompl_says = info.checkMotion(a, b)  # the default validator, set up by SimpleSetup
        assert compiled.checkMotion(a, b) == ompl_says
        answers.append(ompl_says)
    assert 0.1 < np.mean(answers) < 0.9  # both answers are common


def numpy_box(renderer, rgb, depth, window, rel_x, rel_y, ang, half_len, height, cz, colour, wx, wy) -> None:
    """The renderer's numpy slab test that `box_pass` replaced, kept as its reference."""
    from shelterbot.maps.model import BLOCK_SIZE_M
    from shelterbot.sim.camera import COLOURS_RGB

    rs, cs = window
    ca, sa = math.cos(ang), math.sin(ang)
    ox, oy = ca * -rel_x + sa * -rel_y, -sa * -rel_x + ca * -rel_y
    dxw, dyw, dzw = wx[rs, cs], wy[rs, cs], renderer.dz[rs, cs]
    dx = ca * dxw + sa * dyw
    dy = -sa * dxw + ca * dyw
    with np.errstate(divide="ignore", invalid="ignore"):
        tx1, tx2 = (-half_len - ox) / dx, (half_len - ox) / dx
        ty1, ty2 = (-BLOCK_SIZE_M / 2 - oy) / dy, (BLOCK_SIZE_M / 2 - oy) / dy
        tz1, tz2 = (0.0 - cz) / dzw, (height - cz) / dzw
    near = np.stack([np.minimum(tx1, tx2), np.minimum(ty1, ty2), np.minimum(tz1, tz2)])
    far = np.minimum(np.minimum(np.maximum(tx1, tx2), np.maximum(ty1, ty2)), np.maximum(tz1, tz2))
    t_in = near.max(axis=0)
    sub_depth = depth[rs, cs]
    hit = (far >= t_in) & (t_in > 0) & (t_in < sub_depth)
    if not hit.any():
        return
    face = near.argmax(axis=0)[hit]
    shade = np.where(face == 2, 1.15, np.where(face == 0, 1.0, 0.82)).astype(np.float32)
    sub_rgb = rgb[rs, cs]
    sub_rgb[hit] = np.asarray(COLOURS_RGB[colour], np.float32) * shade[:, None]
    sub_depth[hit] = t_in[hit]


def numpy_ball(renderer, rgb, depth, window, ox_, oy_, oz_, r, colour, wx, wy) -> None:
    """The renderer's numpy ray-sphere test that `ball_pass` replaced, kept as its reference."""
    from shelterbot.sim.camera import COLOURS_RGB

    rs, cs = window
    dxw, dyw, dzw = wx[rs, cs], wy[rs, cs], renderer.dz[rs, cs]
    ox, oy, oz = -ox_, -oy_, -oz_
    a = dxw * dxw + dyw * dyw + dzw * dzw
    b = 2 * (ox * dxw + oy * dyw + oz * dzw)
    c = ox * ox + oy * oy + oz * oz - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    sub_depth = depth[rs, cs]
    hit = (disc > 0) & (t > 0) & (t < sub_depth)
    if not hit.any():
        return
    rgb[rs, cs][hit] = COLOURS_RGB[colour]
    sub_depth[hit] = t[hit]


@pytest.mark.parametrize("realism", [0.0, 1.0])
def test_the_compiled_box_and_ball_passes_render_the_frames_the_numpy_ones_did(monkeypatch, realism):
    from shelterbot.maps.model import Block
    from shelterbot.sim.camera import CameraRenderer
    from shelterbot.sim.faults import Faults

    arena = load_map()[0]
    rng = np.random.default_rng(3)
    extra = [
        Block(x=float(x), y=float(y), colour="green", theta=float(t)) for x, y, t in rng.uniform(0.3, 2.5, (12, 3))
    ]
    arena = arena.model_copy(update={"blocks": [*arena.blocks, *extra]})
    drawn = {"box": 0, "ball": 0}  # objects the reference drew pixels of: the frames must show some

    def counted(kind, reference):
        def draw(renderer, rgb, depth, *args):
            before = depth.copy()
            reference(renderer, rgb, depth, *args)
            drawn[kind] += int((before != depth).any())

        return draw

    frames = {}
    for variant in ("compiled", "numpy"):
        hal = make_sim_hal(arena, load_profile("rss2015"), 5, Faults(camera_realism=realism))
        if variant == "numpy":
            monkeypatch.setattr(CameraRenderer, "_box", counted("box", numpy_box))
            monkeypatch.setattr(CameraRenderer, "_ball", counted("ball", numpy_ball))
        poses = np.random.default_rng(11)
        frames[variant] = []
        for _ in range(40):
            hal.world.set_pose(poses.uniform(0.3, 2.6), poses.uniform(0.3, 2.6), poses.uniform(-math.pi, math.pi))
            frame = hal.devices["camera"].read()
            frames[variant].append((frame.rgb.copy(), np.nan_to_num(frame.depth, nan=-1.0)))
        monkeypatch.undo()
    assert drawn["box"] >= 20 and drawn["ball"] >= 5
    for (rgb_a, depth_a), (rgb_b, depth_b) in zip(frames["compiled"], frames["numpy"], strict=True):
        assert np.array_equal(rgb_a, rgb_b) and np.array_equal(depth_a, depth_b)
