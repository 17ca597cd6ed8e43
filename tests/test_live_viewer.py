"""`trace view --live`: the viewer's page, in a real browser, fed by a running sim; it keeps working
and says so when the run ends or its connection drops."""

import signal
import subprocess
from pathlib import Path

import pytest

from helpers import spawn_until_printed

CHROMIUM = Path("/usr/bin/chromium")
pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is needed")


def _watch(page_url: str, check) -> None:
    playwright = pytest.importorskip("playwright.sync_api")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(page_url)
            page.wait_for_function("document.body.dataset.ready === '1'")
            check(page)
            assert not errors, errors
        finally:
            browser.close()


def _live_state(page, state: str, timeout_s: float = 60) -> str:
    page.wait_for_function(f"document.getElementById('complete').dataset.state === '{state}'", timeout=timeout_s * 1000)
    return page.evaluate("document.getElementById('complete').textContent")


def _stopped_or_stacks(proc, timeout_s: float = 20) -> None:
    """Wait for a process sent SIGINT to end; if it hangs, fail with its threads' stacks (SIGABRT)."""
    try:
        proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        out, _ = proc.communicate(timeout=10)
        pytest.fail(f"still running {timeout_s:.0f} s after SIGINT; its threads:\n{out[-6000:]}")


@pytest.mark.parametrize("ending", ["stopped", "killed"])
def test_the_live_page_follows_the_round_and_says_how_it_ended(ending):
    sim, ws = spawn_until_printed(["sim", "--no-trace", "-q", "--seed", "3", "--live", "0"], r"ws://127\.0\.0\.1:\d+")
    view, http = spawn_until_printed(["trace", "view", "--live", ws, "--port", "0"], r"http://127\.0\.0\.1:\d+/")
    try:

        def check(page):
            _live_state(page, "connected")
            page.wait_for_function("window.viewer.tick > 0", timeout=60_000)
            first = page.evaluate("window.viewer.tick")
            page.wait_for_function(f"window.viewer.tick > {first} + 20", timeout=60_000)  # it advances
            state = page.evaluate("window.viewer.state()")
            assert state["statuses"] and state["truth"] is not None  # the tree and the map are drawn
            if ending == "stopped":
                sim.send_signal(signal.SIGINT)
                text = _live_state(page, "ended")
                assert "SIGINT" in text
            else:
                sim.kill()
                text = _live_state(page, "lost")
                assert "lost" in text
            reached = page.evaluate("window.viewer.tick")
            page.evaluate("window.viewer.seek(10)")  # the page still works: scrub back to tick 10
            assert page.evaluate("window.viewer.tick") == 10 and reached > 10

        _watch(http, check)
    finally:
        sim.kill()
        view.send_signal(signal.SIGINT)
        _stopped_or_stacks(view)
        sim.communicate(timeout=20)
    assert view.returncode == 0
