"""Helpers for running small missions written inline in tests."""

from __future__ import annotations

import textwrap
from pathlib import Path

from shelterbot.engine.loader import load_mission
from shelterbot.engine.runner import Engine, RunResult
from shelterbot.engine.trace import Trace
from shelterbot.hal.base import Hal
from shelterbot.hal.clock import SimClock


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text))
    return path


def run_text(folder: Path, text: str, trace: bool = True, overrides=None, **engine_args) -> tuple[RunResult, Engine]:
    """Load `text` as a mission, run it on simulated time, and return the result and the engine."""
    path = write(folder, "mission.yaml", text)
    mission = load_mission(path, overrides)
    recorder = Trace(folder / "run.mcap") if trace else None
    engine = Engine(mission, Hal(SimClock()), recorder, **engine_args)
    return engine.run(), engine
