"""Engine benchmarks: tick cost of a YAML-loaded tree against the same tree built by hand in
py_trees (without and with the full trace), and load + validation time of a 500-node mission.

Each figure is printed with its ratio to a baseline measured in the same run; the last line is
one JSON object with every figure. `--quick` runs in a few seconds.
"""

from __future__ import annotations

import argparse
import gc
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import py_trees
import yaml

from shelterbot.engine.loader import load_mission
from shelterbot.engine.registry import Leaf, LeafArgs, Status, arg, register
from shelterbot.engine.runner import Engine
from shelterbot.engine.trace import Trace
from shelterbot.hal.base import Hal
from shelterbot.hal.clock import SimClock

BRANCHES = 12  # 12 branches x 8 nodes + root = 97 nodes


class WorkArgs(LeafArgs):
    period: int = arg(3, description="ticks per cycle", ge=1)


@register
class BenchWork(Leaf):
    """Runs for `period` ticks, then succeeds, adding one to `work` each time."""

    kind = "BenchWork"
    Args = WorkArgs
    reads = {"work": "int"}
    writes = {"work": "int"}
    category = "bench"

    def start(self) -> None:
        self.left = self.args.period

    def step(self) -> Status:
        self.left -= 1
        if self.left > 0:
            return Status.RUNNING
        self.write("work", self.read("work") + 1)
        return Status.SUCCESS


class HandWork(py_trees.behaviour.Behaviour):
    """BenchWork written directly against py_trees, as a user would without shelterbot."""

    def __init__(self, name: str, values: dict, period: int):
        super().__init__(name)
        self.values, self.period = values, period

    def initialise(self) -> None:
        self.left = self.period

    def update(self) -> Status:
        self.left -= 1
        if self.left > 0:
            return Status.RUNNING
        self.values["work"] += 1
        return Status.SUCCESS


class HandCondition(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, test):
        super().__init__(name)
        self.test = test

    def update(self) -> Status:
        return Status.SUCCESS if self.test() else Status.FAILURE


def mission_yaml(branches: int) -> str:
    lines = [
        "mission: bench",
        "round: {duration_s: 100000}",
        "blackboard:",
        "  work: {type: int, default: 0}",
        "tree:",
        "  parallel:",
        "    policy: all",
        "    synchronise: false",
        "    children:",
    ]
    for b in range(branches):
        lines += [
            "      - repeat:",
            "          child:",
            "            sequence:",
            "              memory: false",
            f"              name: branch {b}",
            "              children:",
            f"                - condition: work >= 0 and work != {-1 - b}",
            "                - inverter: {child: {inverter: {child: {BenchWork: {period: 1}}}}}",
            "                - timeout:",
            "                    seconds: 1000",
            f"                    child: {{BenchWork: {{period: {2 + b % 3}}}}}",
        ]
    return "\n".join(lines) + "\n"


def hand_tree(branches: int, values: dict) -> py_trees.behaviour.Behaviour:
    children = []
    for b in range(branches):
        seq = py_trees.composites.Sequence(
            f"branch {b}",
            memory=False,
            children=[
                HandCondition("cond", lambda b=b: values["work"] >= 0 and values["work"] != -1 - b),
                py_trees.decorators.Inverter("inv", py_trees.decorators.Inverter("inv", HandWork("w", values, 1))),
                py_trees.decorators.Timeout("timeout", HandWork("w", values, 2 + b % 3), duration=1000),
            ],
        )
        children.append(py_trees.decorators.Repeat("repeat", seq, num_success=-1))
    policy = py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False)
    return py_trees.composites.Parallel("root", policy=policy, children=children)


def time_hand(ticks: int) -> float:
    values = {"work": 0}
    root = hand_tree(BRANCHES, values)
    start = time.perf_counter()
    for _ in range(ticks):
        root.tick_once()
    return (time.perf_counter() - start) / ticks


def time_loaded(path: Path, ticks: int, traced: bool, folder: Path) -> float:
    mission = load_mission(path)
    trace = Trace(folder / "bench.mcap") if traced else None
    engine = Engine(mission, Hal(SimClock()), trace, rate_hz=10.0, duration_s=ticks / 10.0)
    start = time.perf_counter()
    result = engine.run()
    elapsed = time.perf_counter() - start
    assert result.ticks == ticks, result
    return elapsed / ticks


def big_mission(nodes_wanted: int) -> str:
    """A mission of about `nodes_wanted` nodes once its subtrees are expanded."""
    lines = [
        "mission: big",
        "params:",
        "  dwell: {type: float, default: 0.5, min: 0}",
        "blackboard:",
        "  work: {type: int, default: 0}",
        "  flag: {type: bool, default: false}",
        "subtrees:",
        "  step:",
        "    params:",
        "      n: {type: int, default: 1}",
        "    tree:",
        "      sequence:",
        "        children:",
        "          - condition: work >= args.n and not flag",
        "          - BenchWork: {period: '${args.n}'}",
        "          - wait: '${params.dwell}'",
        "tree:",
        "  selector:",
        "    children:",
    ]
    count = 2
    i = 0
    while count < nodes_wanted:
        lines += [
            "      - sequence:",
            "          children:",
            f"            - set: {{work: {{expr: work + {i % 5}}}}}",
            "            - timeout:",
            "                seconds: 10",
            f"                child: {{subtree: {{use: step, params: {{n: {1 + i % 4}}}}}}}",
            "            - log: 'at {work}'",
        ]
        count += 9  # sequence, set, timeout, subtree, sequence, condition, BenchWork, wait, log
        i += 1
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer ticks and repeats (a few seconds)")
    opts = parser.parse_args()
    ticks, repeats = (500, 11) if opts.quick else (3000, 11)  # best of many: the machine is shared and noisy
    folder = Path(tempfile.mkdtemp(prefix="shelterbot-bench-"))
    path = folder / "bench.yaml"
    path.write_text(mission_yaml(BRANCHES))
    node_count = sum(1 for _ in load_mission(path).tree.walk())

    hand, plain, traced = [], [], []
    gc.disable()
    for _ in range(repeats):  # interleaved, so drifts in machine load hit all three alike
        hand.append(time_hand(ticks))
        plain.append(time_loaded(path, ticks, False, folder))
        traced.append(time_loaded(path, ticks, True, folder))
    gc.enable()
    hand_us, plain_us, traced_us = (min(x) * 1e6 for x in (hand, plain, traced))

    big_path = folder / "big.yaml"
    text = big_mission(500)
    big_path.write_text(text)
    parse, load = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        yaml.load(big_path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
        parse.append(time.perf_counter() - start)
        start = time.perf_counter()
        mission = load_mission(big_path)
        load.append(time.perf_counter() - start)
    loaded_nodes = sum(1 for _ in mission.tree.walk())
    load_ms, parse_ms = statistics.median(load) * 1e3, statistics.median(parse) * 1e3

    figures = {
        "tree_nodes": node_count,
        "hand_built_us_per_tick": round(hand_us, 1),
        "yaml_loaded_us_per_tick": round(plain_us, 1),
        "yaml_traced_us_per_tick": round(traced_us, 1),
        "tick_ratio_no_trace": round(plain_us / hand_us, 3),
        "tick_ratio_full_trace": round(traced_us / hand_us, 3),
        "target_ratio_no_trace": 1.05,
        "target_ratio_full_trace": 1.2,
        "big_mission_nodes": loaded_nodes,
        "load_validate_ms": round(load_ms, 1),
        "yaml_parse_only_ms": round(parse_ms, 1),
        "load_ratio_to_yaml_parse": round(load_ms / parse_ms, 2),
        "target_load_ms": 300,
        "ticks": ticks,
        "repeats": repeats,
    }
    print(f"tree of {node_count} nodes, {ticks} ticks, best of {repeats}")
    print(f"  hand-built py_trees     {hand_us:8.1f} us/tick   (baseline)")
    print(f"  loaded from YAML        {plain_us:8.1f} us/tick   ratio {plain_us / hand_us:.3f} (target <= 1.05)")
    print(f"  loaded + full trace     {traced_us:8.1f} us/tick   ratio {traced_us / hand_us:.3f} (target <= 1.2)")
    print(
        f"load + validate of a {loaded_nodes}-node mission: {load_ms:.1f} ms (target < 300 ms); "
        f"YAML parse alone {parse_ms:.1f} ms, ratio {load_ms / parse_ms:.1f}"
    )
    print(json.dumps(figures))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
