"""Viewer budgets: a full 10-minute round of the primary mission, its trace turned into the HTML
page, then opened in headless Chromium. Budgets: the page opens in at most 2 s, and weighs at most
20 MB.

Opening time is from navigation to the page's `ready` mark (the data parsed, the tree, map, plots
and blackboard drawn at tick 0). Its baseline, measured in the same run and the same browser, is a
page that only parses the same embedded JSON: the ratio says what the viewer adds to the bare cost
of the data. The last line is one JSON object with every figure. `--quick` plays a 2-minute round.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from shelterbot.engine.loader import load_mission
from shelterbot.engine.trace import read_trace
from shelterbot.hal.sim import make_sim_hal
from shelterbot.maps.io import load_map
from shelterbot.tools.rounds import play_round
from shelterbot.tools.viewer import page_html, view_data

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update"]
BASELINE = """<!DOCTYPE html><html><body><script id="d" type="application/json">{data}</script>
<script>const D = JSON.parse(document.getElementById("d").textContent);
window.viewerReady = performance.now(); document.body.dataset.ready = "1";</script></body></html>"""


def record_round(folder: Path, duration: float, seed: int) -> Path:
    mission = load_mission(ROOT / "missions" / "primary.yaml")
    arena, _ = load_map(None, True)
    hal = make_sim_hal(arena, mission.robot, seed=seed)
    trace = folder / "round.mcap"
    play_round(mission, hal, seed, "default", duration, trace_path=trace, handle_signals=False)
    return trace


def open_times(pages: list[Path], repeats: int) -> list[list[float]]:
    """Seconds from navigation to the ready mark, per page, `repeats` times each (a fresh tab each)."""
    from playwright.sync_api import sync_playwright

    times: list[list[float]] = [[] for _ in pages]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        try:
            for _ in range(repeats):
                for i, page_file in enumerate(pages):
                    page = browser.new_page(viewport={"width": 1400, "height": 1000})
                    page.goto(page_file.as_uri(), wait_until="commit")
                    page.wait_for_selector("body[data-ready='1']", state="attached", timeout=60000)
                    times[i].append(page.evaluate("window.viewerReady") / 1000)
                    page.close()
        finally:
            browser.close()
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a 2-minute round, 3 openings")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    duration = 120.0 if args.quick else 600.0
    repeats = 3 if args.quick else 5
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t0 = time.perf_counter()
        trace = record_round(folder, duration, args.seed)
        round_s = time.perf_counter() - t0
        data = read_trace(trace)
        t0 = time.perf_counter()
        html = page_html(data)
        build_s = time.perf_counter() - t0
        page = folder / "round.html"
        page.write_text(html, encoding="utf-8")
        body = json.dumps(view_data(data), separators=(",", ":")).replace("</", "<\\/")
        baseline = folder / "baseline.html"
        baseline.write_text(BASELINE.format(data=body), encoding="utf-8")
        viewer_s, baseline_s = (statistics.median(t) for t in open_times([page, baseline], repeats))
        figures = {
            "round_s": duration,
            "trace_mb": round(trace.stat().st_size / 1e6, 2),
            "html_mb": round(page.stat().st_size / 1e6, 2),
            "html_budget_mb": 20,
            "page_build_s": round(build_s, 2),
            "open_s": round(viewer_s, 3),
            "open_budget_s": 2.0,
            "baseline_parse_only_open_s": round(baseline_s, 3),
            "open_ratio_to_baseline": round(viewer_s / max(baseline_s, 1e-6), 2),
            "record_round_wall_s": round(round_s, 1),
        }
    print(f"round of {duration:.0f} s recorded in {figures['record_round_wall_s']} s; trace {figures['trace_mb']} MB")
    print(f"page {figures['html_mb']} MB (budget 20 MB), built in {figures['page_build_s']} s")
    print(
        f"opens in {figures['open_s']} s (budget 2 s); parsing the data alone"
        f" {figures['baseline_parse_only_open_s']} s, ratio {figures['open_ratio_to_baseline']}"
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    sys.exit(main())
