"""`shelterbot trace view`: one self-contained HTML page of a run (data embedded, no network).

The page (`viewer_page.html`, plain JavaScript on canvases) shows the tree at the selected tick,
the map with the true and estimated pose, particles, the planned path and sonar rays, the camera
frame, the blackboard, and plots over time. This module turns a trace into the compact JSON the page
reads: streams of `[t, ...]` rows, rounded to what can be seen.
"""

from __future__ import annotations

import bisect
import html
import itertools
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

from ..engine.trace import TOPIC_BLACKBOARD, TOPIC_EVENTS, TOPIC_LOG, TOPIC_STATUS, TOPIC_TREE, TraceData
from .trace_report import Timeline

_LEVELS = {1: "debug", 2: "info", 3: "warning", 4: "error", 5: "fatal"}


def _r(v: float | None, digits: int = 3) -> float | None:
    return None if v is None or not math.isfinite(v) else round(v, digits)


def _yaw(orientation: dict) -> float:
    return 2 * math.atan2(orientation.get("z", 0.0), orientation.get("w", 1.0))


def _poses(data: TraceData, topic: str) -> list[list]:
    rows = []
    for t, m in data.topic(topic):
        p = m["pose"]
        rows.append([_r(t), _r(p["position"]["x"]), _r(p["position"]["y"]), _r(_yaw(p["orientation"]))])
    return rows


def _scene(data: TraceData) -> tuple[dict, list[list]]:
    """The arena (walls as segments, prior and hidden apart) and the blocks over time."""
    arena: dict[str, Any] = {"prior": [], "hidden": [], "sites": [], "fiducials": []}
    blocks: list[list] = []
    for t, msg in data.topic("/sim/scene"):
        for entity in msg.get("entities", []):
            eid = entity.get("id")
            if eid in ("walls/prior", "walls/hidden"):
                segs = []
                for line in entity.get("lines", []):
                    pts = line["points"]
                    pairs = zip(pts[::2], pts[1::2], strict=False)
                    segs += [[_r(a["x"]), _r(a["y"]), _r(b["x"]), _r(b["y"])] for a, b in pairs]
                arena["prior" if eid == "walls/prior" else "hidden"] = segs
            elif eid == "sites":
                arena["sites"] = [[c["pose"]["position"]["x"], c["pose"]["position"]["y"]] for c in entity["cubes"]]
            elif eid == "fiducials":
                arena["fiducials"] = [
                    [s["pose"]["position"]["x"], s["pose"]["position"]["y"], _rgb(s["color"])]
                    for s in entity.get("spheres", [])
                ]
            elif eid == "blocks":
                kinds = {int(m["key"]): m["value"].split(":")[0] for m in entity.get("metadata", [])}
                rows = []
                for i, c in enumerate(entity.get("cubes", [])):
                    pos = c["pose"]["position"]
                    height = round(c["size"]["z"] / 0.05)
                    rows.append([kinds.get(i, "block"), _rgb(c["color"]), _r(pos["x"]), _r(pos["y"]),
                                 _r(_yaw(c["pose"]["orientation"]), 2), height])  # fmt: skip
                blocks.append([_r(t), rows])
    return arena, blocks


def _finite(obj: Any) -> Any:
    """JSON without NaN or infinity (the page's JSON.parse refuses them): they become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def _rgb(color: dict) -> str:
    return "#{:02x}{:02x}{:02x}".format(*(round(255 * color[k]) for k in "rgb"))


def bounds(arena: dict, poses: list[list]) -> list[float]:
    xs = [v for s in arena["prior"] for v in (s[0], s[2])] + [p[1] for p in poses if p[1] is not None]
    ys = [v for s in arena["prior"] for v in (s[1], s[3])] + [p[2] for p in poses if p[2] is not None]
    if not xs:
        return [-1.0, -1.0, 1.0, 1.0]
    return [min(xs), min(ys), max(xs), max(ys)]


def plots(truth: list[list], estimate: list[list], board: list[list]) -> dict[str, dict]:
    error = []
    if truth and estimate:
        times = [r[0] for r in truth]
        for t, x, y, _ in estimate:
            i = bisect.bisect_left(times, t - 1e-6)
            if i < len(truth) and x is not None:
                error.append([t, _r(math.hypot(x - truth[i][1], y - truth[i][2]))])
    source = truth or estimate
    speed = []
    for a, b in itertools.pairwise(source):
        dt = b[0] - a[0]
        if dt > 0 and None not in (a[1], b[1]):
            speed.append([b[0], _r(math.hypot(b[1] - a[1], b[2] - a[2]) / dt, 3)])
    stored = [[t, v["blocks_stored"]] for t, v in board if "blocks_stored" in v]
    return {
        "localization error (m)": {"rows": error, "step": False},
        "speed (m/s)": {"rows": speed, "step": False},
        "blocks stored": {"rows": stored, "step": True},
    }


def view_data(data: TraceData) -> dict[str, Any]:
    """The trace as the page reads it."""
    trees = [m for _, m in data.topic(TOPIC_TREE)]
    status = []
    tick_time: list[list] = []
    for t, m in data.topic(TOPIC_STATUS):
        status.append([m["tick"], m["tree"], m["status"], m.get("ticked"), bool(m.get("full"))])
        tick_time.append([m["tick"], _r(t)])
    board, timed_board = [], []
    for t, m in data.topic(TOPIC_BLACKBOARD):
        values = _finite(m["values"])
        board.append([m["tick"], values])
        timed_board.append([_r(t), values])
        tick_time.append([m["tick"], _r(t)])
    tick_time.sort()
    events = [_finite(m) for _, m in data.topic(TOPIC_EVENTS)]
    timeline = Timeline.of(data)
    last_tick, period = timeline.last_tick, timeline.period_s
    truth = _poses(data, "/sim/pose")
    estimate = _poses(data, "/localization/pose")
    arena, blocks = _scene(data)
    particles = [
        [_r(t), [_r(v, 3) for p in m["particles"] for v in p[:2]]] for t, m in data.topic("/localization/particles")
    ]
    paths = [
        [_r(t), m.get("ok", True), m.get("planner", ""), [[_r(p[0]), _r(p[1])] for p in m.get("path", [])]]
        for t, m in data.topic("/planning/path")
    ]
    sonar = [[_r(t), [_r(v) for v in m["ranges"]]] for t, m in data.topic("/hal/sonars")]
    images = [[_r(t), m["data"]] for t, m in data.topic("/camera/image") if m.get("format") == "jpeg"]
    profiles = [m for _, m in data.topic("/robot/profile")]
    robot = profiles[0] if profiles else {}
    logs = [
        [_r(t), _LEVELS.get(m.get("level", 2), "info"), m.get("message", ""), m.get("name", "")]
        for t, m in data.topic(TOPIC_LOG)
    ]
    return {
        "meta": {
            "file": data.path.name,
            "complete": data.complete,
            "period_s": period,
            "last_tick": last_tick,
            "duration_s": _r(last_tick * period, 2),
        },
        "trees": trees,
        "status": status,
        "board": board,
        "tick_time": tick_time,
        "events": events,
        "logs": logs,
        "arena": arena,
        "bounds": bounds(arena, truth or estimate),
        "blocks": blocks,
        "truth": truth,
        "estimate": estimate,
        "particles": particles,
        "paths": paths,
        "sonar": sonar,
        "images": images,
        "robot": {
            "footprint_side": robot.get("footprint_side", 0.378),
            "sonars": robot.get("sonars", []),
        },
        "plots": plots(truth, estimate, timed_board),
    }


def page_html(data: TraceData) -> str:
    """The self-contained page for a trace."""
    return page_html_of(view_data(data), data.path.name)


def page_html_of(rows: dict[str, Any], title: str) -> str:
    """The page with `rows` (what `view_data` gives) embedded."""
    template = resources.files("shelterbot.tools").joinpath("viewer_page.html").read_text(encoding="utf-8")
    body = json.dumps(rows, separators=(",", ":"), allow_nan=False)
    body = body.replace("</", "<\\/")  # never ends the <script> element early
    # the title first: the data may hold any text, "{{TITLE}}" too, and must reach the page as it is
    return template.replace("{{TITLE}}", html.escape(title)).replace("/*TRACE_DATA*/null", body, 1)


def write_page(data: TraceData, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    tmp.write_text(page_html(data), encoding="utf-8")
    tmp.replace(out)  # a reader never sees half a page
    return out
