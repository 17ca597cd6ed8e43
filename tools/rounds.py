"""One round of a mission on a HAL backend, and its summary: what `shelterbot run`, `sim` and
`batch` all print. On the simulated robot the summary carries the challenge's score (towers, blocks,
success: a standing tower of six within 0.3 m of the site when the round ends) and the filter's
error against the simulator's truth."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

import numpy as np

FAULT_EXIT = 4  # the run ended because the robot's readings or link could not be trusted (3 is an internal error)


def run_metadata(loaded, seed: int, hal_name: str, map_label: str, rate_hz: float) -> dict[str, Any]:
    """What a trace's `run` metadata says of the run: the mission, seed, backend, map and tick rate."""
    return {"mission": loaded.display, "seed": seed, "hal": hal_name, "map": map_label, "rate_hz": rate_hz}


def record_connection_fault(
    trace_path: Path | None, loaded, seed: int, hal_name: str, map_label: str, rate_hz: float, reason: str
) -> None:
    """A trace of a run that never started because the backend failed to connect: its one fault."""
    if trace_path is None:
        return
    from ..engine.trace import Trace

    trace = Trace(trace_path, metadata=run_metadata(loaded, seed, hal_name, map_label, rate_hz))
    try:
        trace.event(0.0, 0, "fault", reason=reason)
        trace.event(0.0, 0, "stop", outcome="fault", reason=reason)
    finally:
        trace.close()


def play_round(
    loaded,
    backend,
    seed: int,
    map_label: str,
    duration: float | None = None,
    rate_hz: float = 10.0,
    trace_path: Path | None = None,
    hal_name: str = "sim",
    handle_signals: bool = True,
    prior_map: Any = None,
    record_frames: bool = False,
    live: Any = None,
    watcher: Any = None,
    observer: Any = None,
) -> tuple[dict[str, Any], Any]:
    """Run `loaded` (a loaded mission) on `backend` to its end; return (summary, engine result).

    The prior map is the simulated arena's when there is one, else `prior_map` (the real robot's).
    With `live` (a LiveServer) the trace's channels are also served while the round runs; with
    `watcher` (a reload.MissionWatcher) saved edits of the mission replace its tree between ticks;
    `observer(engine)` is called after every tick (the progress line)."""
    from ..engine.runner import Engine
    from ..engine.trace import Trace
    from ..hal.recording import HalRecorder
    from ..sim.recorder import WorldRecorder

    recorder = None
    world = backend.world
    truth = None
    if trace_path is not None or live is not None:
        recorder = Trace(trace_path, metadata=run_metadata(loaded, seed, hal_name, map_label, rate_hz), live=live)
        HalRecorder(backend, recorder, profile=loaded.robot, every_frame=record_frames)
        if world is not None:
            truth = WorldRecorder(world, recorder)
    errors: list[float] = []

    def localization_error(engine) -> None:  # the estimate against the simulator's truth, every tick
        if truth is not None:
            truth.tick(world.time)
        pose = engine.board.values.get("pose") if engine.board is not None else None
        if world is not None and pose is not None:
            x, y, _ = world.pose
            errors.append((pose[0] - x) ** 2 + (pose[1] - y) ** 2)
            if truth is not None:
                truth.estimate(world.time, pose)
        if observer is not None:
            observer(engine)

    engine = Engine(
        loaded,
        backend,
        recorder,
        rate_hz=rate_hz,
        seed=seed,
        duration_s=duration,
        prior_map=world.arena.prior() if world is not None else prior_map,
        on_tick=localization_error,
        watcher=watcher,
    )
    with engine.signals() if handle_signals else contextlib.nullcontext():
        result = engine.run()
    summary: dict[str, Any] = {
        "success": result.succeeded,
        "outcome": result.outcome,
        "reason": result.reason,
        "mission": loaded.display,
        "final_mission": result.mission,
        "ticks": result.ticks,
        "time_s": round(result.time_s, 3),
        "fallback_switch_s": None if result.switched_at_s is None else round(result.switched_at_s, 3),
        "seed": seed,
        "map": map_label,
        "trace": str(trace_path) if trace_path else None,
    }
    if world is not None:
        summary.update(sim_score(world, errors))
    link = backend.stats()
    if link:
        summary["link"] = link
    return summary, result


def sim_score(world, errors: list[float]) -> dict[str, Any]:
    """The challenge's score of what stands where in the simulated world (`sim.scoring`)."""
    from ..sim.scoring import score

    result = score(world)
    towers = [
        {"x": t.x, "y": t.y, "blocks": t.blocks, "columns": t.columns, "distance_to_site_m": t.distance_to_site_m}
        for t in result.towers
    ]
    return {
        "towers": towers,
        "blocks_placed": result.blocks_placed,
        "blocks_collected": result.blocks_placed + result.blocks_held,
        "localization_rmse_m": round(float(np.sqrt(np.mean(errors))), 4) if errors else None,
        "success": result.success,
        "tower_time_s": result.success_s,  # when the winning tower (or wall) was released
    }
