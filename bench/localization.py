"""Localization benchmarks, the two measurement models side by side in one run:

- tracking error against the simulator's truth on scripted tours (the bundled arena and generated
  arenas with hidden walls): targets RMSE at most 3 cm and 2 degrees;
- global localization from a uniform start: converged to within 10 cm inside 20 s of motion in at
  least 90% of runs;
- update time for 1000 particles: target at most 2 ms;
- kidnap recovery (the document model): a robot teleported 10 s into a tour, the filter left to
  itself, found again (within 10 cm for the last 5 s of a 60 s tour) with the global check and,
  as the baseline, without it.

The last line is one JSON object with every figure.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time

import numpy as np

from shelterbot.behaviours.skills.localization import LocalizationParams, ParticleFilter
from shelterbot.behaviours.skills.sensing import observation_beams, wheel_travel
from shelterbot.hal.profiles import load_profile
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.generate import generate_arena
from shelterbot.maps.grid import OccupancyGrid
from shelterbot.maps.io import load_map
from shelterbot.sim.faults import Faults
from shelterbot.sim.tour import ScriptedTour

PROFILE = load_profile("rss2015")


def run(
    arena, model: str, seconds: float, seed: int, start: str = "known", particles: int = 1000, faults=None, **params
):
    """Run the filter on a tour; returns per-tick (position error, heading error) and update times."""
    hal = make_sim_hal(arena, PROFILE, seed, faults)
    world = hal.world
    grid = OccupancyGrid.from_map(arena, include_hidden=False)
    pf = ParticleFilter(
        grid, LocalizationParams(particles=particles, model=model, **params), np.random.default_rng(seed)
    )
    if start == "known":
        pf.reset_at((arena.start.x, arena.start.y, arena.start.theta))
    else:
        pf.reset_uniform()
    tour = ScriptedTour(world)
    last = hal.devices["encoders"].read()
    errors, times = [], []
    travelled = 0.0
    previous = world.pose
    for tick in range(int(seconds * 10)):
        tour.step(tick)
        hal.clock.sleep_until((tick + 1) * 0.1)
        enc = hal.devices["encoders"].read()
        sonars = hal.devices["sonars"].read()
        frame = hal.devices["camera"].read()
        beams = observation_beams(sonars, frame, PROFILE)
        t0 = time.perf_counter()  # the filter's own work: predict, weigh, resample, estimate
        pf.predict(*wheel_travel(last, enc, PROFILE), PROFILE.drive.wheel_base)
        last = enc
        result = pf.update(beams, hal.clock.now())
        pose, _ = pf.estimate()
        if result.corrected or result.unmapped:  # time the ticks that weighed the particles
            times.append(time.perf_counter() - t0)
        x, y, th = world.pose
        travelled += math.hypot(x - previous[0], y - previous[1])
        previous = (x, y, th)
        errors.append(
            (math.hypot(pose[0] - x, pose[1] - y), abs(math.atan2(math.sin(pose[2] - th), math.cos(pose[2] - th))))
        )
    run.travelled = travelled  # metres driven on the last tour, for the report
    return np.array(errors), np.array(times)


BUSY = "import time\nend = time.time() + 120\nwhile time.time() < end:\n    pass\n"  # bounded: 2 minutes at most


def load_timing(arena, seconds: float) -> dict:
    """Median document-model update, idle and beside a process keeping a core busy (started and
    stopped here), for the fused kernel ("fused") and, as the baseline, the ray casts and numpy
    ("baseline", the path before the fused kernel)."""
    import shelterbot.behaviours.skills.localization as localization

    fused = localization.compiled_kernels
    out = {}
    for path, choice in (("fused", fused), ("baseline", lambda: False)):
        localization.compiled_kernels = choice
        try:
            run(arena, "document", 3.0, seed=0)  # warm up: compile or load the kernels
            idle = float(np.median(run(arena, "document", seconds, seed=0)[1])) * 1e3
            busy_process = subprocess.Popen([sys.executable, "-c", BUSY])
            try:
                time.sleep(0.3)
                busy = float(np.median(run(arena, "document", seconds, seed=0)[1])) * 1e3
            finally:
                busy_process.kill()
                busy_process.wait()
        finally:
            localization.compiled_kernels = fused
        out[path] = {"idle_ms": round(idle, 3), "busy_ms": round(busy, 3), "busy_to_idle": round(busy / idle, 2)}
    out["fused_to_baseline_idle"] = round(out["fused"]["idle_ms"] / out["baseline"]["idle_ms"], 3)
    out["fused_to_baseline_busy"] = round(out["fused"]["busy_ms"] / out["baseline"]["busy_ms"], 3)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer arenas and shorter tours")
    opts = parser.parse_args()
    n_arenas, seconds, n_global = (3, 30.0, 4) if opts.quick else (20, 90.0, 20)
    arenas = [load_map()[0]] + [generate_arena(1000 + k) for k in range(n_arenas)]
    figures: dict = {"arenas": len(arenas), "tour_s": seconds}
    grid = OccupancyGrid.from_map(arenas[0], include_hidden=False)
    grid.cast(np.zeros(4), np.zeros(4), np.zeros(4), 1.0)  # compile (or load) the numba kernel before timing
    for model in ("document", "likelihood"):
        pos, head, upd = [], [], []
        metres = 0.0
        for k, arena in enumerate(arenas):
            errors, times = run(arena, model, seconds, seed=k)
            metres += run.travelled
            pos.append(errors[:, 0])
            head.append(errors[:, 1])
            upd.append(times)
        pos, head, upd = np.concatenate(pos), np.concatenate(head), np.concatenate(upd)
        converged = 0
        for k in range(n_global):
            arena = generate_arena(2000 + k)
            errors, _ = run(arena, model, 20.0, seed=100 + k, start="uniform")
            converged += bool(errors[-1, 0] < 0.10)
        figures[model] = {
            "rmse_m": round(float(np.sqrt(np.mean(pos**2))), 4),
            "rmse_deg": round(math.degrees(float(np.sqrt(np.mean(head**2)))), 3),
            "p95_m": round(float(np.percentile(pos, 95)), 4),
            "global_converged": f"{converged}/{n_global}",
            "global_rate": round(converged / n_global, 3),
            "update_ms_1000": round(float(np.median(upd)) * 1e3, 3),  # a full update: predict, weigh, estimate
            "tour_m": round(metres, 1),
        }
        f = figures[model]
        print(
            f"{model:10s} RMSE {f['rmse_m'] * 100:.1f} cm {f['rmse_deg']:.2f} deg (targets 3 cm, 2 deg); "
            f"p95 {f['p95_m'] * 100:.1f} cm; global {f['global_converged']} within 10 cm after 20 s "
            f"(target 90%); update {f['update_ms_1000']:.2f} ms (target 2 ms)"
        )
    n_kidnap = 2 if opts.quick else 10
    for label, check in (("kidnap_with_check", True), ("kidnap_without_check", False)):
        found, times = 0, []
        for k in range(n_kidnap):
            kidnap = Faults(kidnap_at_s=10.0)
            errors, _ = run(generate_arena(3000 + k), "document", 60.0, 200 + k, faults=kidnap, global_check=check)
            far = np.nonzero(errors[:, 0] >= 0.10)[0]
            if not far.size or far[-1] < len(errors) - 50:  # within 10 cm for the last 5 s
                found += 1
                times.append(max(0.0, (far[-1] + 1) / 10 - 10.0) if far.size else 0.0)
        figures[label] = {
            "found": f"{found}/{n_kidnap}",
            "rate": round(found / n_kidnap, 3),
            "median_s_to_found": round(float(np.median(times)), 1) if times else None,
        }
        print(f"{label:21s} found again in {found}/{n_kidnap} tours, median {figures[label]['median_s_to_found']} s")
    figures["kidnap_found_ratio_to_baseline"] = round(
        figures["kidnap_with_check"]["rate"] / max(figures["kidnap_without_check"]["rate"], 1 / n_kidnap), 3
    )
    figures["update_under_load"] = load_timing(arenas[0], 20.0 if opts.quick else 60.0)
    for path in ("fused", "baseline"):
        f = figures["update_under_load"][path]
        print(
            f"{path:9s} document update {f['idle_ms']:.2f} ms idle (target 1 ms), {f['busy_ms']:.2f} ms beside a"
            f" busy process ({f['busy_to_idle']:.2f}x, target 1.5x)"
        )
    ratio = figures["likelihood"]["update_ms_1000"] / max(figures["document"]["update_ms_1000"], 1e-9)
    figures["likelihood_to_document_update_ratio"] = round(ratio, 3)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
