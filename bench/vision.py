"""Vision benchmark on rendered frames with noise, blocks within 2 m of the camera:

- precision and recall of block detection (targets at least 0.98 and 0.95): a detection is right
  when a block of that colour is in view within 25% of the detected distance and 4 degrees of its
  bearing;
- median distance error of the fused figure, and of each method alone (target at most 10%);
- the fitted calibration constant c of D = R / sin(c P);
- the same on the hard camera (`camera_realism`, textures, clutter, casts, blur: sim/camera_realism.py);
- milliseconds per frame at 160x120 and at 640x480;
- real camera frames (`../shared/reference/real-frames`, boxes noted by eye, no depth, resized to
  160x120 as the OpenCV camera path does): precision and recall by colour (blocks at least 8 px
  wide), empty frames with no block, red/orange confusion (targets 0.9, 0.85, 90%, 5%).

The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from shelterbot.behaviours.skills.block_detection import detect_blocks
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.generate import generate_arena
from shelterbot.maps.model import COLOURS
from shelterbot.sim.faults import Faults
from shelterbot.tools.vision_truth import Found, load_truth, score_frames

REAL_FRAMES = Path(__file__).resolve().parents[2] / "shared" / "reference" / "real-frames" / "truth.json"

PROFILE = load_profile("rss2015")


def scenes(n: int, seed: int, size: tuple[int, int] | None = None, realism: float = 0.0):
    """Frames from random free poses in generated arenas, with 1-3 blocks placed in front (within 2 m)."""
    rng = np.random.default_rng(seed)
    made = 0
    k = 0
    while made < n:
        arena = generate_arena(seed * 1000 + k)
        k += 1
        faults = Faults(camera_realism=realism)
        hal = make_sim_hal(arena.model_copy(update={"blocks": []}), PROFILE, seed + k, faults, camera_size=size)
        world = hal.world
        for _ in range(25):
            free = np.argwhere(world.grid.distance > 0.35)
            i, j = free[rng.integers(0, len(free))]
            x, y = world.grid.cell_centre(i, j)
            th = rng.uniform(-math.pi, math.pi)
            world.set_pose(float(x), float(y), float(th))
            for b in list(world.blocks.values()):
                world.remove_block(b)
            truth = []
            cam = world.to_world(PROFILE.camera.x, 0.0)
            for colour in rng.choice(COLOURS, int(rng.integers(1, 4)), replace=False):
                d, a = rng.uniform(0.5, 2.0), rng.uniform(-0.4, 0.4)
                bx, by = cam[0] + d * math.cos(th + a), cam[1] + d * math.sin(th + a)
                if world.grid.clearance(bx, by) < 0.06 or world.segments.cast(cam[0], cam[1], th + a, d) < d:
                    continue
                world.add_block(bx, by, str(colour), 1, float(rng.uniform(0, math.pi)))
                truth.append((str(colour), d, a))
            frame = hal.devices["camera"].read()
            frame.rgb  # noqa: B018 - drawn here, not inside a timed detection
            yield frame, truth
            made += 1
            if made >= n:
                return


def evaluate(n: int, seed: int, realism: float = 0.0):
    tp = fp = fn = 0
    errors = {"fused": [], "analytic": [], "depth": [], "ground": []}
    pairs = []
    for frame, truth in scenes(n, seed, realism=realism):
        found = detect_blocks(frame.rgb, frame.depth, frame.spec, PROFILE.vision)
        unmatched = list(truth)
        for det in found:
            match = None
            for t in unmatched:
                near = abs(det.ground_range - t[1]) < 0.25 * t[1]
                if t[0] == det.colour and abs(det.bearing - t[2]) < math.radians(4) and near:
                    match = t
                    break
            if match is None:
                fp += 1
                continue
            unmatched.remove(match)
            tp += 1
            los = math.hypot(match[1], PROFILE.camera.z - 0.025)
            horizontal = det.ground_range / det.distance
            errors["fused"].append(abs(det.ground_range - match[1]) / match[1])
            errors["analytic"].append(abs(det.distance_analytic * horizontal - match[1]) / match[1])
            if det.distance_depth is not None:
                errors["depth"].append(abs(det.distance_depth * horizontal - match[1]) / match[1])
            if det.distance_ground is not None:
                errors["ground"].append(abs(det.distance_ground * horizontal - match[1]) / match[1])
            pairs.append((math.sqrt(det.area / math.pi), los))
        fn += len(unmatched)
    p_r = np.array(pairs)
    c_fit = float(np.median(np.arcsin(PROFILE.vision.block_radius / p_r[:, 1]) / p_r[:, 0])) if len(p_r) else math.nan
    return tp, fp, fn, {k: float(np.median(v)) if v else math.nan for k, v in errors.items()}, c_fit


def timing(size: tuple[int, int], frames: int, passes: int = 5) -> tuple[float, float]:
    """Milliseconds per frame: in a steady state (the best of `passes` passes over the same frames,
    after a first pass), and in that first pass (with the first-use set-up at this resolution)."""
    shots = list(scenes(frames, 77, size))
    seconds = []
    for _ in range(passes + 1):
        start = time.perf_counter()
        for frame, _ in shots:
            detect_blocks(frame.rgb, frame.depth, frame.spec, PROFILE.vision)
        seconds.append(time.perf_counter() - start)
    return min(seconds[1:]) / len(shots) * 1e3, seconds[0] / len(shots) * 1e3


def real_frames() -> dict | None:
    """The detector's score on the real frames, or None when they are not beside the project."""
    if not REAL_FRAMES.exists():
        return None
    camera, vision = PROFILE.camera, PROFILE.vision

    def detector(rgb):
        return [Found(d.colour, d.box) for d in detect_blocks(rgb, None, camera, vision)]

    return score_frames(load_truth(REAL_FRAMES), detector, camera.width, camera.height).summary()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="100 frames instead of 500")
    parser.add_argument(
        "--realism", type=float, default=1.0, help="the hard camera's camera_realism (0 plain renders, 1 as real)"
    )
    opts = parser.parse_args()
    n = 100 if opts.quick else 500
    htp, hfp, hfn, herrors, _ = evaluate(n, seed=3, realism=opts.realism)
    tp, fp, fn, errors, c_fit = evaluate(n, seed=3)
    precision = tp / max(tp + fp, 1)
    recall = tp / max(tp + fn, 1)
    (ms_small, _), (ms_large, ms_large_first) = timing((160, 120), 30), timing((640, 480), 20)
    figures = {
        "frames": n,
        "blocks": tp + fn,
        "precision": round(precision, 4),
        "recall": round(recall, 4),
        "median_distance_error": {k: round(v, 4) for k, v in errors.items()},
        "c_fit_rad_per_px": round(c_fit, 5),
        "c_profile": PROFILE.vision.c_rad_per_px,
        "ms_per_frame_160x120": round(ms_small, 3),
        "ms_per_frame_640x480": round(ms_large, 3),
        "ms_per_frame_640x480_first_pass": round(ms_large_first, 3),
        "ratio_640_to_160": round(ms_large / ms_small, 2),
        "hard_camera": {
            "camera_realism": opts.realism,
            "precision": round(htp / max(htp + hfp, 1), 4),
            "recall": round(htp / max(htp + hfn, 1), 4),
            "median_distance_error": round(herrors["fused"], 4),
        },
    }
    print(f"{n} frames, {tp + fn} blocks: precision {precision:.3f} (target 0.98), recall {recall:.3f} (target 0.95)")
    print("median distance error: " + ", ".join(f"{k} {v * 100:.1f}%" for k, v in errors.items()) + " (target 10%)")
    print(f"fitted c = {c_fit:.5f} rad/px (profile {PROFILE.vision.c_rad_per_px})")
    hard = figures["hard_camera"]
    print(
        f"hard camera (camera_realism {opts.realism}): precision {hard['precision']:.3f}, recall {hard['recall']:.3f},"
        f" median distance error {hard['median_distance_error'] * 100:.1f}%"
    )
    print(f"{ms_small:.2f} ms per frame at 160x120, {ms_large:.2f} ms at 640x480")
    real = real_frames()
    figures["real_frames"] = real
    if real is None:
        print(f"real frames: not found at {REAL_FRAMES}")
    else:
        print(
            f"real frames: precision {real['precision']:.3f} (target 0.9), recall {real['recall']:.3f} (target 0.85),"
            f" empty frames clean {real['empty_frames_clean']} (target 90%),"
            f" red/orange confusion {real['red_orange_confusion']:.1%} (target 5%)"
        )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
