"""The trace viewer and the trace reports, on a short simulated run of the primary mission.

The page is driven in a real browser (Debian's chromium through Playwright): the scrubber is moved
and what the page shows is checked against the trace itself."""

import json
import math
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from shelterbot.engine.trace import read_trace
from shelterbot.tools.cli import app
from shelterbot.tools.trace_report import Timeline, first_divergence, node_stats

ROOT = Path(__file__).parent.parent
PRIMARY = ROOT / "missions" / "primary.yaml"
CHROMIUM = Path("/usr/bin/chromium")
runner = CliRunner()


def _sim(tmp: Path, name: str, seed: int, duration: float = 40) -> Path:
    trace = tmp / f"{name}.mcap"
    args = ["sim", str(PRIMARY), "--duration", str(duration), "--seed", str(seed), "--trace", str(trace), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code in (0, 1), result.output
    return trace


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    return _sim(tmp_path_factory.mktemp("viewer"), "run", seed=3)


def test_the_trace_uses_foxglove_schemas_where_one_fits(run):
    data = read_trace(run)
    assert data.schemas["/sim/pose"] == "foxglove.PoseInFrame"
    assert data.schemas["/localization/pose"] == "foxglove.PoseInFrame"
    assert data.schemas["/sim/scene"] == "foxglove.SceneUpdate"
    assert data.schemas["/camera/image"] == "foxglove.CompressedImage"
    assert data.schemas["/log"] == "foxglove.Log"
    scene = data.topic("/sim/scene")[0][1]
    ids = {e["id"] for e in scene["entities"]}
    assert {"walls/prior", "walls/hidden", "sites"} <= ids
    image = data.topic("/camera/image")[0][1]
    assert image["format"] == "jpeg" and image["data"]


def test_show_prints_the_tree_at_a_tick_with_untouched_branches_marked(run):
    result = runner.invoke(app, ["trace", "show", str(run), "--tick", "200"])
    assert result.exit_code == 0, result.output
    assert "primary at tick 200" in result.output
    assert "not ticked" in result.output and "running" in result.output
    bad = runner.invoke(app, ["trace", "show", str(run), "--tick", "99999"])
    assert bad.exit_code != 0 and "ticks 0 to" in bad.output


def test_stats_count_results_per_node_and_list_the_nodes_never_ticked(run):
    timeline = Timeline.of(read_trace(run))
    rows = node_stats(timeline)
    root = next(r for r in rows if r.node["parent"] < 0)
    # the root parallel runs every tick of the 40 s round
    assert root.ticks["running"] >= timeline.last_tick - 2
    assert math.isclose(root.running_s, root.ticks["running"] * 0.1, rel_tol=0.02)
    result = runner.invoke(app, ["trace", "stats", str(run), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    never = set(report["never_ticked"])
    assert "DeployTower" in never  # no tower is released in the first 40 s
    assert "Localize" not in never
    assert 0 < report["coverage"] < 1


def test_diff_finds_no_divergence_between_runs_of_one_seed_and_one_between_seeds(run, tmp_path):
    again = _sim(tmp_path, "again", seed=3)
    assert first_divergence(read_trace(run), read_trace(again)) is None
    ok = runner.invoke(app, ["trace", "diff", str(run), str(again)])
    assert ok.exit_code == 0 and "agree" in ok.output
    other = _sim(tmp_path, "other", seed=5)
    found = first_divergence(read_trace(run), read_trace(other), blackboard=False)
    assert found is not None and found.what == "status" and found.details
    result = runner.invoke(app, ["trace", "diff", str(run), str(other), "--no-blackboard"])
    assert result.exit_code == 1 and f"diverge at tick {found.tick}" in result.output


def test_export_writes_an_animation_of_the_map(run, tmp_path):
    from PIL import Image

    gif = tmp_path / "run.gif"
    result = runner.invoke(app, ["trace", "export", str(run), "-o", str(gif), "--speed", "10"])
    assert result.exit_code == 0, result.output
    with Image.open(gif) as image:
        assert image.n_frames == 41  # 40 s at 10 s of run per second, 10 frames per second, and the first
        assert image.size[0] == 480
    bad = runner.invoke(app, ["trace", "export", str(run), "-o", str(tmp_path / "run.avi")])
    assert bad.exit_code != 0 and ".gif or .mp4" in bad.output


def test_a_file_that_is_not_a_trace_is_refused_in_one_line(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file")
    result = runner.invoke(app, ["trace", "view", str(junk)])
    assert result.exit_code == 2
    assert "no shelterbot tree" in result.output and "Traceback" not in result.output


@pytest.mark.skipif(not CHROMIUM.exists() or shutil.which("chromium") is None, reason="Debian's chromium is needed")
def test_the_page_shows_the_statuses_and_the_pose_of_the_tick_under_the_scrubber(run, tmp_path):
    playwright = pytest.importorskip("playwright.sync_api")
    page_file = tmp_path / "run.html"
    result = runner.invoke(app, ["trace", "view", str(run), "-o", str(page_file)])
    assert result.exit_code == 0, result.output
    assert "http://" not in page_file.read_text() and "https://" not in page_file.read_text()
    data = read_trace(run)
    timeline = Timeline.of(data)
    truth = data.topic("/sim/pose")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=str(CHROMIUM),
            headless=True,
            args=["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update"],
        )
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(page_file.resolve().as_uri())
            page.wait_for_selector("body[data-ready='1']", timeout=15000)
            for target in (0, 137, 311):
                page.locator("#scrubber").fill(str(target))  # as a user drags it: an input event
                assert page.evaluate("window.viewer.tick") == target
                state = timeline.at(target)
                shown = {
                    int(el.get_attribute("data-node-id")): el.get_attribute("data-status")
                    for el in page.locator("#tree .node").all()
                }
                for node in state.tree["nodes"]:
                    i = node["id"]
                    status = state.status[i]
                    expected = "invalid" if status == "invalid" else status if i in state.ticked else "not-ticked"
                    assert shown[i] == expected, (target, node["name"])
                _, msg = [m for m in truth if m[0] <= target * 0.1 + 1e-6][-1]
                pose = page.locator("#pose-true")
                assert float(pose.get_attribute("data-x")) == pytest.approx(msg["pose"]["position"]["x"], abs=2e-3)
                assert float(pose.get_attribute("data-y")) == pytest.approx(msg["pose"]["position"]["y"], abs=2e-3)
                assert f"tick {target} /" in page.locator("#clock").inner_text()
            # clicking a node lists the ticks where its status changed; clicking one jumps there
            page.locator("#tree .node[data-name='Localize']").first.click()
            first = page.locator("#history li").first
            assert "tick" in first.inner_text()
            second = page.locator("#history li").nth(1)
            second.click()
            assert page.evaluate("window.viewer.tick") == int(second.get_attribute("data-tick"))
            page.fill("#search", "FollowPath")
            assert page.locator("#tree .node.match").count() >= 1
            page.screenshot(path=str(tmp_path / "viewer.png"), full_page=True)
            assert (tmp_path / "viewer.png").stat().st_size > 10_000
            assert errors == []
        finally:
            browser.close()


@pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is needed")
def test_the_page_follows_a_mission_switch_and_a_trace_without_a_map(tmp_path):
    """A clock-only run (no map, no sensors) that switches to its fallback: the page still opens,
    shows the primary's tree before the switch and the fallback's after it."""
    playwright = pytest.importorskip("playwright.sync_api")
    from shelterbot.engine.loader import load_mission
    from shelterbot.engine.runner import Engine
    from shelterbot.engine.trace import Trace
    from shelterbot.hal.base import Hal
    from shelterbot.hal.clock import SimClock
    from shelterbot.tools.viewer import write_page

    mission = load_mission(Path(__file__).parent / "missions" / "good" / "primary.yaml")
    Engine(mission, Hal(SimClock()), Trace(tmp_path / "switch.mcap")).run()
    data = read_trace(tmp_path / "switch.mcap")
    switch = next(e["tick"] for e in data.events() if e["event"] == "switch")
    page_file = write_page(data, tmp_path / "switch.html")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=["--no-sandbox"])
        try:
            page = browser.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(page_file.resolve().as_uri())
            page.wait_for_selector("body[data-ready='1']", timeout=15000)
            page.evaluate(f"window.viewer.seek({switch - 1})")
            assert page.evaluate("window.viewer.state().tree") == 0
            assert page.locator("#tree .node[data-name='ToyRunFor']").count() == 1  # the primary's leaf
            page.evaluate(f"window.viewer.seek({switch + 2})")
            assert page.evaluate("window.viewer.state().tree") == 1
            assert page.locator("#tree .node[data-name='ToyRunFor']").count() == 0  # the fallback's tree
            assert errors == []
        finally:
            browser.close()


def test_diff_behaviour_proves_a_refactor_that_reshaped_the_tree(run, tmp_path):
    """The explore branch written out by hand instead of through the plan-and-follow subtree: the
    trees differ (a subtree node fewer), what the robot did does not."""
    import shutil

    folder = tmp_path / "missions"
    shutil.copytree(PRIMARY.parent, folder)
    inlined = folder / "primary.yaml"
    text = inlined.read_text()
    assert "child: {subtree: plan and follow}" in text
    inlined.write_text(
        text.replace(
            "child: {subtree: plan and follow}",
            "child: {sequence: {name: plan and follow, memory: false, children: [{inverter: {child: DetectCollision}},"
            " {sequence: {children: [{PlanPath: {planner: rrt, avoid_blocks: true}},"
            " {FollowPath: {max_speed: 0.4}}]}}]}}",
        )
    )
    trace = tmp_path / "inlined.mcap"
    args = ["sim", str(inlined), "--duration", "40", "--seed", "3", "--trace", str(trace), "--quiet"]
    assert runner.invoke(app, args).exit_code in (0, 1)
    shaped = runner.invoke(app, ["trace", "diff", str(run), str(trace)])
    assert shaped.exit_code == 1 and "different trees" in shaped.output
    same = runner.invoke(app, ["trace", "diff", "--behaviour", str(run), str(trace)])
    assert same.exit_code == 0 and "behave the same" in same.output
    other = _sim(tmp_path, "other", seed=5)
    differs = runner.invoke(app, ["trace", "diff", "--behaviour", str(run), str(other)])
    assert differs.exit_code == 1 and "behaviour" in differs.output


def test_the_page_keeps_text_that_looks_like_its_template_as_it_is(tmp_path):
    from shelterbot.engine.trace import TraceData
    from shelterbot.tools.viewer import page_html, view_data

    data = TraceData(tmp_path / "odd {{TITLE}} back\\slash.mcap")
    data.messages["/log"] = [(0.0, {"level": 2, "message": "{{TITLE}} and </script> and \\\\", "name": "x"})]
    page = page_html(data)
    embedded = page.split('<script id="trace-data" type="application/json">', 1)[1].split("</script>", 1)[0]
    assert json.loads(embedded.replace("<\\/", "</")) == json.loads(json.dumps(view_data(data)))
