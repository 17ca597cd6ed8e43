"""How many threads a parallel kernel should use right now: the count whose recent calls ran fastest.

A parallel kernel wins on an idle machine and loses badly on a shared one (a thread that waits for a
busy core holds up the whole call). `ThreadChoice` keeps a running time per thread count, uses the
best, and tries the others now and then, so it follows the machine's load. The kernel's results
must not depend on the count (each item computed alone, as numba's prange does)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

EXPLORE_EVERY = 16  # calls between tries of a count that is not the best
SMOOTHING = 0.3  # weight of the newest call in the running times


class ThreadChoice:
    """Choose among 1..`most` threads for repeated calls of one kernel by their running times."""

    def __init__(self, most: int):
        self.counts = list(range(1, max(1, most) + 1))
        self.seconds: dict[int, float | None] = {n: None for n in self.counts}
        self.warm: set[int] = set()  # counts called once: a first call's time (compiling, waking threads) is dropped
        self.calls = 0

    def choose(self) -> int:
        """The count for the next call: an untried one first, the fastest, or now and then another."""
        self.calls += 1
        untried = [n for n in self.counts if self.seconds[n] is None]
        if untried:
            return untried[0]
        best = min(self.counts, key=lambda n: self.seconds[n])
        if len(self.counts) > 1 and self.calls % EXPLORE_EVERY == 0:
            others = [n for n in self.counts if n != best]
            return others[(self.calls // EXPLORE_EVERY) % len(others)]
        return best

    def record(self, count: int, seconds: float) -> None:
        if count not in self.warm:
            self.warm.add(count)
            return
        old = self.seconds[count]
        self.seconds[count] = seconds if old is None else old + SMOOTHING * (seconds - old)

    def run(self, kernel: Callable[..., Any], *args: Any) -> Any:
        """Call `kernel(*args)` on the chosen number of numba threads (at most the process's own
        setting: a batch worker's one thread stays one), and time it."""
        import numba

        before = numba.get_num_threads()
        if before == 1:
            return kernel(*args)
        count = self.choose()
        numba.set_num_threads(min(count, before))
        start = time.perf_counter()
        try:
            return kernel(*args)
        finally:
            self.record(count, time.perf_counter() - start)
            numba.set_num_threads(before)
