"""Simulation benchmarks: the real-time factor while the robot drives a scripted tour with the
camera and sonars read at 10 Hz (against physics alone, measured in the same run), and ray-casting
throughput of the occupancy grid (against the exact segment caster on the same rays).

Targets: at least 100x real time; at least 5 million rays/s. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
from shelterbot.maps.segments import SegmentSet
from shelterbot.sim.world import PHYSICS_HZ


def tour(seconds: float, sensors: bool, seed: int = 0) -> float:
    """Sim seconds per wall second for a reactive tour: forward, turn away from what is close."""
    arena, _ = load_map()
    hal = make_sim_hal(arena, load_profile("rss2015"), seed)
    drive, sonars, camera = hal.devices["drive"], hal.devices["sonars"], hal.devices["camera"]
    world = hal.world
    turning = 0
    camera.read()  # load the compiled kernels before timing: a one-off cost per process (about 0.4 s)
    sonars.read()
    start = time.perf_counter()
    for tick in range(int(seconds * 10)):
        if sensors:
            ranges = sonars.read().ranges
            camera.read().rgb  # noqa: B018 - a sim frame is drawn when used: use it, as a robot does
            front = np.nanmin([ranges[2], ranges[3], 9.0])
        else:  # physics alone: steer on the true clearance ahead instead of sensor readings
            x, y, th = world.pose
            front = float(world.grid.clearance(x + 0.3 * math.cos(th), y + 0.3 * math.sin(th)))
        if turning > 0 or front < (0.45 if sensors else 0.12):
            turning = turning - 1 if turning > 0 else 8
            drive.set_pwm(-120, 120)
        else:
            drive.set_pwm(170, 160 + 20 * math.sin(tick / 20))
        hal.clock.sleep_until((tick + 1) * 0.1)
    return seconds / (time.perf_counter() - start)


def rays(n: int, seed: int = 0) -> tuple[float, float, float]:
    arena, _ = load_map()
    grid = OccupancyGrid.from_map(arena, include_hidden=True)
    segments = SegmentSet.from_map(arena, include_hidden=True)
    rng = np.random.default_rng(seed)
    free = np.argwhere(grid.distance > 0.1)
    pick = free[rng.integers(0, len(free), n)]
    x, y = grid.cell_centre(pick[:, 0], pick[:, 1])
    ang = rng.uniform(-math.pi, math.pi, n)
    grid.cast(x[:100], y[:100], ang[:100], 6.0)
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        d_grid = grid.cast(x, y, ang, 6.0)
        best = min(best, time.perf_counter() - t)
    m = min(n, 20000)
    t = time.perf_counter()
    d_exact = segments.cast(x[:m], y[:m], ang[:m], 6.0)
    exact_rate = m / (time.perf_counter() - t)
    error = float(np.median(np.abs(d_grid[:m] - d_exact)))
    return n / best, exact_rate, error


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter tours and fewer rays")
    opts = parser.parse_args()
    seconds, n = (30.0, 200_000) if opts.quick else (180.0, 1_000_000)
    physics_rtf = tour(seconds, sensors=False)
    full_rtf = tour(seconds, sensors=True)
    grid_rate, exact_rate, error = rays(n)
    figures = {
        "tour_sim_s": seconds,
        "rtf_with_camera_and_sonars": round(full_rtf, 1),
        "rtf_physics_alone": round(physics_rtf, 1),
        "rtf_ratio_to_physics_alone": round(full_rtf / physics_rtf, 3),
        "target_rtf": 100,
        "grid_rays_per_s": round(grid_rate),
        "exact_rays_per_s": round(exact_rate),
        "grid_ratio_to_exact": round(grid_rate / exact_rate, 2),
        "grid_median_error_m": round(error, 4),
        "target_rays_per_s": 5_000_000,
    }
    print(f"scripted tour of {seconds:g} s, camera 160x120 and 4 sonars at 10 Hz, physics at {PHYSICS_HZ} Hz")
    print(
        f"  real-time factor {full_rtf:7.1f}x (target >= 100x); physics alone {physics_rtf:.1f}x, "
        f"ratio {full_rtf / physics_rtf:.2f}"
    )
    print(
        f"ray casting on the 2 cm grid: {grid_rate / 1e6:.2f} M rays/s (target >= 5); exact segment "
        f"caster {exact_rate / 1e6:.2f} M rays/s, ratio {grid_rate / exact_rate:.1f}; "
        f"median difference {error * 100:.1f} cm"
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
