"""The progress line of `run` and `sim` on a terminal: the round's time, blocks stored, towers
built, and the wall time left. Off with `--json` and when stderr is not a terminal."""

from __future__ import annotations

import time
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

REFRESH_S = 0.25  # how often the line is redrawn, in wall time


class RoundProgress:
    """A transient progress line; `tick(engine)` after every tick updates it (cheaply, by wall time)."""

    def __init__(self, console: Console, duration_s: float):
        self.duration_s = duration_s
        self._shown = -1.0
        self.progress = Progress(
            TextColumn("[bold]round[/]"),
            BarColumn(),
            TextColumn("{task.fields[status]}"),
            TextColumn("wall left"),
            TimeRemainingColumn(),
            console=console,
            transient=True,
        )
        self.task = self.progress.add_task("round", total=duration_s, status="starting")

    def __enter__(self) -> RoundProgress:
        self.progress.start()
        return self

    def __exit__(self, *_: Any) -> None:
        self.progress.stop()

    def tick(self, engine: Any) -> None:
        now = time.monotonic()
        if now - self._shown < REFRESH_S or engine.board is None:
            return
        self._shown = now
        values = engine.board.values
        elapsed = float(values.get("round_elapsed_s", 0.0))
        status = f"{elapsed:6.1f} / {self.duration_s:g} s · blocks {values.get('blocks_stored', 0)}"
        if "towers_built" in values:
            status += f" · towers {values['towers_built']}"
        self.progress.update(self.task, completed=elapsed, status=status)
