"""What a trace says, tick by tick: the tree at a tick, per-node statistics, and where two runs part.

Statuses are recorded as changes, so the state at any tick is the last record at or before it.
A node counts as *ticked* at a tick only when the tree visited it then; a node keeps its last
status while not ticked, and the viewer and `trace show` draw it as "not ticked".
"""

from __future__ import annotations

import bisect
import itertools
import json
from dataclasses import dataclass, field
from typing import Any

from ..engine.trace import TOPIC_BLACKBOARD, TraceData


@dataclass
class TickState:
    tick: int
    tree: dict  # the /shelterbot/tree message current at this tick
    status: list[str]
    ticked: set[int]


@dataclass
class Timeline:
    """Every status record of a trace, indexed for lookup by tick."""

    data: TraceData
    trees: dict[int, dict]
    ticks: list[int] = field(default_factory=list)  # recorded ticks, ascending
    states: list[TickState] = field(default_factory=list)
    last_tick: int = 0
    period_s: float = 0.1
    times: list[float] = field(default_factory=list)  # the time of each recorded tick

    @classmethod
    def of(cls, data: TraceData) -> Timeline:
        trees = {m["tree"]: m for m in data.trees()}
        timeline = cls(data, trees)
        times: list[tuple[int, float]] = []
        for t, msg, status, ticked in data.status_records():
            tree = trees.get(msg["tree"], {"nodes": [], "mission": "?"})
            state = TickState(msg["tick"], tree, status, ticked)
            if timeline.ticks and timeline.ticks[-1] == msg["tick"]:
                timeline.states[-1] = state  # a halt record after the tick's own
            else:
                timeline.ticks.append(msg["tick"])
                timeline.states.append(state)
                timeline.times.append(t)
            times.append((msg["tick"], t))
        ends = [m["tick"] for m in data.events() if m.get("event") == "stop"]
        timeline.last_tick = max(ends + timeline.ticks[-1:] + [0])
        spans = [(b[1] - a[1]) / (b[0] - a[0]) for a, b in itertools.pairwise(times) if b[0] > a[0]]
        if spans:
            timeline.period_s = sorted(spans)[len(spans) // 2]
        return timeline

    def at(self, tick: int) -> TickState | None:
        i = bisect.bisect_right(self.ticks, tick) - 1
        return self.states[i] if i >= 0 else None

    def blackboard_at(self, tick: int) -> dict[str, Any]:
        """Every key's value at `tick`, the clock keys (not recorded) as they were then."""
        values = self.data.blackboard_at(tick)
        t = self.time_of(tick)
        start = self.data.blackboard_at(0).get("round_remaining_s")
        if "tick" in values:
            values["tick"] = tick
        if "round_elapsed_s" in values:
            values["round_elapsed_s"] = round(t, 3)
        if isinstance(start, int | float) and "round_remaining_s" in values:
            values["round_remaining_s"] = round(start - t, 3)
        return values

    def time_of(self, tick: int) -> float:
        """The round's time at `tick`, from the recorded tick nearest before it."""
        i = bisect.bisect_right(self.ticks, tick) - 1
        if i < 0:
            return tick * self.period_s
        return self.times[i] + (tick - self.ticks[i]) * self.period_s

    def last_ticked(self) -> int:
        """The last tick the tree was ticked: the final record is the halt after it, if the run ended."""
        last = self.states[-1] if self.states else None
        if last is not None and not last.ticked and set(last.status) <= {"invalid"} and last.tick > 0:
            return last.tick - 1
        return self.last_tick

    def spans(self) -> list[tuple[TickState, int]]:
        """Each recorded state with the number of ticks it lasted (up to the next record)."""
        if not self.states:
            return []
        ends = [*self.ticks[1:], self.last_tick + 1]
        return [(s, max(end - s.tick, 0)) for s, end in zip(self.states, ends, strict=True)]


def node_label(node: dict) -> str:
    return f"{node['name']} ({node['kind']})"


@dataclass
class NodeStats:
    tree: int
    node: dict
    ticks: dict[str, int] = field(default_factory=lambda: {"success": 0, "failure": 0, "running": 0})
    running_s: float = 0.0

    @property
    def ticked(self) -> int:
        return sum(self.ticks.values())


def node_stats(timeline: Timeline) -> list[NodeStats]:
    """Per node of every tree: the ticks it returned each result and the time it spent running."""
    rows: dict[tuple[int, int], NodeStats] = {}
    for index, tree in timeline.trees.items():
        for node in tree["nodes"]:
            rows[(index, node["id"])] = NodeStats(index, node)
    for state, length in timeline.spans():
        index = state.tree.get("tree", 0)
        for node_id in state.ticked:
            row = rows.get((index, node_id))
            if row is None or node_id >= len(state.status):
                continue
            result = state.status[node_id]
            if result in row.ticks:
                row.ticks[result] += length
                if result == "running":
                    row.running_s += length * timeline.period_s
    return list(rows.values())


@dataclass
class Divergence:
    tick: int
    what: str  # "tree", "status" or "blackboard"
    details: list[str]


def _by_tick(data: TraceData, topic: str) -> dict[int, dict]:
    out: dict[int, dict] = {}
    for _, msg in data.topic(topic):
        out.setdefault(msg["tick"], {}).update(msg.get("values", {}))
    return out


BEHAVIOUR_TOPICS = (TOPIC_BLACKBOARD, "/sim/pose", "/hal/drive/command", "/hal/arm/command", "/hal/hopper/command")


def first_behaviour_difference(a: TraceData, b: TraceData) -> Divergence | None:
    """The first message where two runs did something different, whatever their trees' shapes: the
    blackboard's values, the simulator's true pose, the commands to the drive, arm and hopper."""
    rate = float(a.metadata.get("rate_hz", 10.0))
    for topic in BEHAVIOUR_TOPICS:
        ma, mb = a.topic(topic), b.topic(topic)
        if topic == TOPIC_BLACKBOARD:
            ma = [(t, m.get("values")) for t, m in ma]
            mb = [(t, m.get("values")) for t, m in mb]
        for i, (x, y) in enumerate(zip(ma, mb, strict=False)):
            if x != y:
                return Divergence(round(x[0] * rate), "behaviour", [f"{topic}: message {i} at {x[0]:.2f} s differs"])
        if len(ma) != len(mb):
            end = round(min(ma[-1][0] if ma else 0.0, mb[-1][0] if mb else 0.0) * rate)
            return Divergence(end, "length", [f"{topic}: {len(ma)} messages against {len(mb)}"])
    return None


def first_divergence(a: TraceData, b: TraceData, blackboard: bool = True, names: bool = True) -> Divergence | None:
    """The first tick where two runs' trees did something different (statuses or which nodes were
    ticked) or, with `blackboard`, wrote different values; None when they agree to the shorter's end.
    The trees must have the same shape: kinds and parents, and with `names` the nodes' names."""
    ta, tb = Timeline.of(a), Timeline.of(b)

    def shape(n: dict) -> tuple:
        return (n["name"] if names else "", n["kind"], n["parent"])

    shape_a = [[shape(n) for n in t["nodes"]] for t in a.trees()]
    shape_b = [[shape(n) for n in t["nodes"]] for t in b.trees()]
    if shape_a[:1] != shape_b[:1]:
        return Divergence(0, "tree", ["the two runs ran different trees"])
    boards_a = _by_tick(a, TOPIC_BLACKBOARD) if blackboard else {}
    boards_b = _by_tick(b, TOPIC_BLACKBOARD) if blackboard else {}
    candidates = sorted(set(ta.ticks) | set(tb.ticks) | set(boards_a) | set(boards_b))
    end = min(ta.last_tick, tb.last_tick)
    for tick in candidates:
        if tick > end:
            break
        sa, sb = ta.at(tick), tb.at(tick)
        if sa is None or sb is None:
            continue
        if sa.tree.get("mission") != sb.tree.get("mission"):
            return Divergence(tick, "tree", [f"mission {sa.tree.get('mission')} against {sb.tree.get('mission')}"])
        details = []
        for node in sa.tree["nodes"]:
            i = node["id"]
            if i >= len(sb.status):
                continue
            status_a = sa.status[i] if i in sa.ticked else "not ticked"
            status_b = sb.status[i] if i in sb.ticked else "not ticked"
            if status_a != status_b:
                details.append(f"{node_label(node)} line {node['line']}: {status_a} against {status_b}")
        if details:
            return Divergence(tick, "status", details)
        va, vb = boards_a.get(tick, {}), boards_b.get(tick, {})
        if va != vb:
            keys = sorted(k for k in set(va) | set(vb) if va.get(k, "<unchanged>") != vb.get(k, "<unchanged>"))
            lines = [f"{k}: {_short(va.get(k, '-'))} against {_short(vb.get(k, '-'))}" for k in keys]
            return Divergence(tick, "blackboard", lines)
    if ta.last_tick != tb.last_tick:
        return Divergence(end, "length", [f"one run stopped at tick {ta.last_tick}, the other at {tb.last_tick}"])
    return None


def _short(value: Any, limit: int = 60) -> str:
    text = json.dumps(value) if not isinstance(value, str) else value
    return text if len(text) <= limit else text[: limit - 1] + "…"
