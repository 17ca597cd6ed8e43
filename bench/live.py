"""Live figures: tick-to-client latency of `--live`, its cost on a sim round's wall time, and how
long a saved mission edit takes to be the running tree (`--watch`).

- Latency: a round paced to the wall clock (`--realtime`, as a person watches) is served live; a
  WebSocket client in this process (the foxglove.sdk.v1 protocol) subscribes to every channel. The
  figure is from the moment a tick's status is handed to the server to its arrival at the client.
- Cost: the same round at full speed, with a trace only (the baseline) and with a trace and
  `--live` and a subscribed client, alternated; the ratio of the medians.
- Reload: a realtime round of the primary mission with `--watch`; another thread saves an edit of
  an included file; the figure is from the save to the new tree being in place.
The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from shelterbot.engine.live import Address, LiveServer
from shelterbot.engine.loader import load_mission
from shelterbot.engine.reload import MissionWatcher
from shelterbot.engine.runner import Engine
from shelterbot.tools.cli_support import bundled_mission, make_backend
from shelterbot.tools.live_client import watch
from shelterbot.tools.rounds import play_round

TIMED = ("/shelterbot/status", "/localization/pose")  # the tree's status (on change), the pose (every tick)


class _TimedLive(LiveServer):
    """A live server that notes when each status and pose message was handed to it."""

    def __init__(self) -> None:
        super().__init__(Address("127.0.0.1", 0))
        self.sent: dict[tuple[str, int], float] = {}

    def remember(self, topic, channel, payload, stamp):
        if topic in TIMED:
            self.sent.setdefault((topic, stamp), time.monotonic())
        super().remember(topic, channel, payload, stamp)


def _client(url: str, got: dict[tuple[str, int], float], done: threading.Event) -> threading.Thread:
    def keep(message) -> bool:
        if message.topic in TIMED:
            got.setdefault((message.topic, round(message.log_time_s * 1e9)), message.received_s)
        return done.is_set()

    thread = threading.Thread(target=watch, args=(url, keep), kwargs={"connect_s": 30}, daemon=True)
    thread.start()
    return thread


def _round(folder: Path, seconds: float, live: LiveServer | None, realtime: bool, name: str) -> float:
    mission = load_mission(bundled_mission("primary.yaml"))
    backend = make_backend("sim", mission.robot, None, 1, None, realtime, None)
    start = time.perf_counter()
    try:
        play_round(
            mission, backend, 1, "bundled", seconds, 10.0, folder / f"{name}.mcap", handle_signals=False, live=live
        )
    finally:
        backend.close()
    return time.perf_counter() - start


def latency(folder: Path, seconds: float) -> dict:
    live = _TimedLive()
    got: dict[tuple[str, int], float] = {}
    done = threading.Event()
    _client(live.address.url(), got, done)
    time.sleep(0.5)
    try:
        _round(folder, seconds, live, True, "latency")
    finally:
        done.set()
        live.close()
    lags = np.array([(got[k] - sent) * 1000 for k, sent in live.sent.items() if k in got])
    return {
        "messages_timed": len(live.sent),
        "received": len(lags),
        "latency_median_ms": round(float(np.median(lags)), 2),
        "latency_p95_ms": round(float(np.percentile(lags, 95)), 2),
    }


_COUNTING_CLIENT = """
import sys
from shelterbot.tools.live_client import watch
seen = [0]
def count(message):
    seen[0] += 1
print("connecting", flush=True)
watch(sys.argv[1], count, connect_s=30)
print(seen[0])
"""


def cost(folder: Path, seconds: float, repeats: int) -> dict:
    plain, served = [], []
    counts = []
    for i in range(repeats):
        plain.append(_round(folder, seconds, None, False, f"plain{i}"))
        live = LiveServer(Address("127.0.0.1", 0))
        client = subprocess.Popen(  # a client in its own process, as Foxglove is
            [sys.executable, "-c", _COUNTING_CLIENT, live.address.url()], stdout=subprocess.PIPE, text=True
        )
        client.stdout.readline()  # started; it connects and subscribes as the round begins
        try:
            served.append(_round(folder, seconds, live, False, f"live{i}"))
        finally:
            live.close()
            counts.append(int(client.communicate(timeout=30)[0].split()[-1]))
    return {
        "round_wall_s_trace_only": round(float(np.median(plain)), 2),
        "round_wall_s_trace_and_live": round(float(np.median(served)), 2),
        "live_cost_ratio": round(float(np.median(served) / np.median(plain)), 3),
        "rounds_each": repeats,
        "client_received_median": int(np.median(counts)),
        "simulated_s": seconds,
    }


def reload_latency(folder: Path, edits: int) -> dict:
    missions = folder / "missions"
    shutil.copytree(bundled_mission("primary.yaml").parent, missions, ignore=shutil.ignore_patterns("examples"))
    path = missions / "primary.yaml"
    edited = missions / "shared" / "collect.yaml"
    mission = load_mission(path)
    watcher = MissionWatcher(path, mission)
    backend = make_backend("sim", mission.robot, None, 1, None, True, None)
    engine = Engine(mission, backend, None, duration_s=edits * 0.6 + 3, prior_map=backend.world.arena.prior(),
                    watcher=watcher)  # fmt: skip
    saved: list[float] = []
    placed: list[float] = []
    work: list[float] = []
    noticed: list[float] = []
    original = engine._reload
    poll = watcher.poll

    def timed_poll():
        began = time.monotonic()
        change = poll()
        if change is not None:
            work.append(time.monotonic() - began)  # loading and checking the edit
            noticed.append(began)
        return change

    watcher.poll = timed_poll

    def timed_reload(change, t, tick):
        began = time.monotonic()
        original(change, t, tick)
        placed.append(time.monotonic())
        work.append(placed[-1] - began)

    engine._reload = timed_reload
    text = edited.read_text()

    pauses = np.random.default_rng(1).uniform(0.5, 0.7, edits)  # not in step with the ticks

    def editor() -> None:
        time.sleep(1.0)
        for i in range(edits):
            edited.write_text(text.replace("block(s) stored", f"block(s) stored (edit {i})"))
            saved.append(time.monotonic())
            time.sleep(pauses[i])

    thread = threading.Thread(target=editor, daemon=True)
    thread.start()
    try:
        engine.run()
    finally:
        backend.close()
    thread.join()
    lags = np.array([(p - s) * 1000 for s, p in zip(saved, placed, strict=False)])
    return {
        "edits": len(saved),
        "reloads": len(placed),
        "reload_median_ms": round(float(np.median(lags)), 1),
        "reload_p95_ms": round(float(np.percentile(lags, 95)), 1),
        "noticed_median_ms": round(float(np.median([(n - s) * 1000 for s, n in zip(saved, noticed, strict=False)])), 1),
        "load_and_check_median_ms": round(float(np.median(work[0::2])) * 1000, 1),
        "swap_tree_median_ms": round(float(np.median(work[1::2])) * 1000, 1),
        "tick_period_ms": 100,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="short rounds (under a minute in all)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        lat = latency(folder, 8.0 if args.quick else 60.0)
        print(f"live latency, tick to client: median {lat['latency_median_ms']} ms, p95 {lat['latency_p95_ms']} ms "
              f"({lat['received']} of {lat['messages_timed']} status and pose messages)")  # fmt: skip
        price = cost(folder, 20.0 if args.quick else 120.0, 2 if args.quick else 3)
        print(f"a {price['simulated_s']:g} s round at full speed: {price['round_wall_s_trace_only']} s with a trace "
              f"(baseline), {price['round_wall_s_trace_and_live']} s with --live and a client: "
              f"ratio {price['live_cost_ratio']}")  # fmt: skip
        again = reload_latency(folder, 5 if args.quick else 20)
        print(f"reload, save to new tree in place: median {again['reload_median_ms']} ms, "
              f"p95 {again['reload_p95_ms']} ms over {again['reloads']} edits (ticks every 100 ms); of it, loading "
              f"and checking {again['load_and_check_median_ms']} ms, "
              f"swapping the tree {again['swap_tree_median_ms']} ms")  # fmt: skip
    print(json.dumps({**lat, **price, **again}))


if __name__ == "__main__":
    main()
