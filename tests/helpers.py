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


def spawn_until_printed(args: list[str], pattern: str, timeout_s: float = 60):
    """Start `shelterbot ARGS...` and wait for a line matching `pattern` (an address it prints):
    returns (process, the match); fails the test when it never comes."""
    import os
    import re
    import subprocess
    import sys
    import time

    import pytest

    proc = subprocess.Popen(
        [sys.executable, "-m", "shelterbot.tools.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONFAULTHANDLER": "1"},  # SIGABRT prints every thread's stack
    )
    deadline = time.monotonic() + timeout_s
    line = ""
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        found = re.search(pattern, line)
        if found:
            return proc, found.group(0)
        if not line and proc.poll() is not None:
            break
    proc.kill()
    pytest.fail(f"{args[0]} never printed {pattern!r}: {line!r}")


def write_json_trace(path: Path, channels: dict, schemas: dict | None = None, metadata: dict | None = None) -> Path:
    """An MCAP file of JSON messages, `{topic: [(t, message), ...]}`, each channel's schema named by
    `schemas[topic]` with a bare body: what traces looked like before foxglove-sdk, or another tool's."""
    import json

    from mcap.writer import Writer

    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="another writer")
        if metadata:
            writer.add_metadata("run", metadata)
        for topic, messages in channels.items():
            name = (schemas or {}).get(topic, "x")
            schema = writer.register_schema(name, "jsonschema", json.dumps({"title": name, "type": "object"}).encode())
            channel = writer.register_channel(topic, "json", schema)
            for t, message in messages:
                writer.add_message(channel, int(t * 1e9), json.dumps(message).encode(), int(t * 1e9))
        writer.finish()
    return path
