"""The viewer page as a person uses it, in a real browser at 1600x1000: branches not ticked are
collapsed and the running node stays in view, search scrolls to its match, labels are not clipped,
the map, tree and plots fit on one screen, and clicking a plot seeks to that time."""

from pathlib import Path

import pytest
from typer.testing import CliRunner

from shelterbot.engine.trace import read_trace
from shelterbot.tools.cli import app
from shelterbot.tools.trace_report import Timeline

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is needed")
runner = CliRunner()
WIDTH, HEIGHT = 1600, 1000


@pytest.fixture(scope="module")
def trace(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("page") / "run.mcap"
    args = ["sim", "--duration", "60", "--seed", "3", "--trace", str(path), "--quiet"]
    assert runner.invoke(app, args).exit_code in (0, 1)
    return path


@pytest.fixture(scope="module")
def page(trace):
    playwright = pytest.importorskip("playwright.sync_api")
    page_file = trace.with_suffix(".html")
    assert runner.invoke(app, ["trace", "view", str(trace), "-o", str(page_file)]).exit_code == 0
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": WIDTH, "height": HEIGHT})
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.resolve().as_uri())
        page.wait_for_selector("body[data-ready='1']", timeout=15000)
        yield page
        assert errors == []
        browser.close()


def _rect(page, selector: str) -> dict:
    return page.evaluate(f"(() => {{ const r = document.querySelector({selector!r}).getBoundingClientRect(); "
                         "return {left: r.left, right: r.right, top: r.top, bottom: r.bottom}; })()")  # fmt: skip


def _in_tree_view(page, node_id: int) -> bool:
    return page.evaluate(
        f"""(() => {{
        const row = document.querySelector('#tree .node[data-node-id="{node_id}"]');
        if (!row || row.offsetParent === null) return false;
        const r = row.getBoundingClientRect(), box = document.getElementById('tree').getBoundingClientRect();
        return r.top >= box.top - 1 && r.bottom <= box.bottom + 1;
    }})()"""
    )


def test_branches_not_ticked_are_collapsed_and_the_running_node_is_in_view(page, trace):
    timeline = Timeline.of(read_trace(trace))
    for target in (150, 420):
        page.evaluate("document.getElementById('search').value = ''")
        page.evaluate(f"window.viewer.seek({target})")
        state = timeline.at(target)
        nodes = state.tree["nodes"]
        parents = {n["parent"] for n in nodes}
        collapsed = set(
            page.evaluate("[...document.querySelectorAll('#tree li.collapsed > .node')].map((r) => +r.dataset.nodeId)")
        )
        for node in nodes:
            i = node["id"]
            if i not in parents or node["parent"] < 0:
                continue
            active = i in state.ticked or state.status[i] == "running"
            assert (i in collapsed) == (not active), (target, node["name"])
        running = [n["id"] for n in nodes if state.status[n["id"]] == "running" and n["id"] in state.ticked]
        assert running and _in_tree_view(page, running[-1])  # the deepest running node is on screen
        height = page.evaluate("document.querySelector('#tree > ul').getBoundingClientRect().height")
        assert height < 0.6 * len(nodes) * 15  # far shorter than the tree fully expanded


def test_search_scrolls_to_its_match(page, trace):
    data = read_trace(trace)
    page.evaluate("window.viewer.seek(100)")
    last = data.trees()[0]["nodes"][-1]  # the bottom of the tree, collapsed and off-screen
    page.fill("#search", last["name"])
    matches = page.evaluate("[...document.querySelectorAll('#tree .node.match')].map((r) => +r.dataset.nodeId)")
    assert last["id"] in matches and _in_tree_view(page, matches[0])
    page.fill("#search", "")


def test_labels_are_not_clipped(page, trace):
    page.evaluate("window.viewer.seek(300)")
    tree = _rect(page, "#tree")
    clipped = page.evaluate(
        f"""[...document.querySelectorAll('#tree .node .name')].filter((e) => e.offsetParent !== null)
            .filter((e) => e.scrollWidth > e.clientWidth + 1 || e.getBoundingClientRect().right > {tree["right"]} + 1)
            .map((e) => e.textContent)"""
    )
    assert clipped == []
    # a list numbered past 9: the node whose status changed most often lists every change
    timeline = Timeline.of(read_trace(trace))
    changes: dict[int, int] = {}
    for before, after in zip(timeline.states, timeline.states[1:], strict=False):
        if before.tree is after.tree:
            for i, (a, b) in enumerate(zip(before.status, after.status, strict=True)):
                changes[i] = changes.get(i, 0) + (a != b)
    busiest = max(changes, key=changes.get)
    page.locator(f'#tree .node[data-node-id="{busiest}"]').click()
    count = page.locator("#history li").count()
    assert count >= 10
    marker_inside = page.evaluate(
        """(() => { const ol = document.getElementById('history'), li = ol.children[9];
            return getComputedStyle(li).listStylePosition === 'inside'
                && li.getBoundingClientRect().left >= ol.getBoundingClientRect().left; })()"""
    )
    assert marker_inside


def test_the_map_the_tree_and_the_plots_fit_on_one_screen(page):
    assert page.evaluate("document.scrollingElement.scrollHeight") <= HEIGHT
    for selector in ("#tree-panel", "#map", "#camera", "#plots canvas:last-child"):
        box = _rect(page, selector)
        assert 0 <= box["top"] and box["bottom"] <= HEIGHT and box["right"] <= WIDTH, selector
    assert _rect(page, "#map")["bottom"] - _rect(page, "#map")["top"] > 300  # a map one can read


def test_clicking_a_plot_seeks_to_that_time(page):
    end = page.evaluate("window.viewer.data.meta.duration_s")
    canvas = page.locator("#plots canvas").first
    box = canvas.bounding_box()
    width = page.evaluate("document.querySelector('#plots canvas').width")
    pad = 28
    for seconds in (20.0, 45.0):
        x = (pad + seconds / end * (width - pad - 8)) * box["width"] / width
        canvas.click(position={"x": x, "y": box["height"] / 2})
        assert page.evaluate("window.viewer.tick") == pytest.approx(seconds * 10, abs=3)
