"""Hot reload: a saved edit of the mission replaces the running tree at the next tick boundary; an
invalid edit is reported with its location and the old tree keeps ticking. The edits are written
to disk during the run, as an editor saves them."""

import re
import subprocess
import sys
import textwrap
from pathlib import Path

from shelterbot.engine.loader import load_mission
from shelterbot.engine.reload import MissionWatcher
from shelterbot.engine.runner import Engine
from shelterbot.engine.trace import Trace, read_trace
from shelterbot.hal.base import Hal
from shelterbot.hal.clock import SimClock

MISSION = """\
mission: reload demo
round: {duration_s: 8}
blackboard:
  count: {type: int, default: 0}
  spare: {type: str, default: "kept"}
tree:
  repeat:
    child:
      sequence:
        children:
          - set: {count: {expr: count + 1}}
          - log: "hello one {count}"
          - wait: 0.2
"""


def _run(tmp_path: Path, edits: dict[int, str]) -> tuple:
    """Run MISSION on simulated time, writing `edits[tick]` over the file at those ticks."""
    path = tmp_path / "mission.yaml"
    path.write_text(MISSION)
    mission = load_mission(path)
    trace_path = tmp_path / "run.mcap"
    watcher = MissionWatcher(path, mission)

    def edit(engine):
        text = edits.get(engine.ctx.tick)
        if text is not None:
            path.write_text(text)

    engine = Engine(mission, Hal(SimClock()), Trace(trace_path), watcher=watcher, on_tick=edit)
    result = engine.run()
    return result, read_trace(trace_path)


def _logs(data) -> list[tuple[float, str]]:
    return [(t, m["message"]) for t, m in data.topic("/log")]


def test_an_edited_log_message_shows_within_a_second_of_mission_time(tmp_path):
    result, data = _run(tmp_path, {20: MISSION.replace("hello one", "hello two")})
    assert result.outcome == "round_end"
    edited_at = 2.0  # tick 20 at 10 Hz
    seen = [t for t, text in _logs(data) if text.startswith("hello two")]
    assert seen and seen[0] - edited_at <= 1.0
    assert not [t for t, text in _logs(data) if text.startswith("hello one") and t > seen[0]]
    reloads = [e for e in data.events() if e["event"] == "reload"]
    assert len(reloads) == 1 and len(reloads[0]["sha256"]) == 64
    # the blackboard kept its values: the count goes on from where it was
    counts = [int(text.split()[-1]) for _, text in _logs(data) if text.startswith("hello")]
    assert counts == sorted(counts) and len(set(counts)) == len(counts)
    # the trace says which tree ran when: two trees, the records after the reload on the second
    assert [tree["tree"] for tree in data.trees()] == [0, 1]
    after = [m for t, m in data.topic("/shelterbot/status") if t > reloads[0]["tick"] / 10 + 0.05]
    assert after and {m["tree"] for m in after} == {1}


def test_a_syntax_error_is_reported_and_the_old_tree_keeps_ticking(tmp_path):
    broken = MISSION.replace("          - wait: 0.2", "          - wait: [0.2")
    result, data = _run(tmp_path, {20: broken})
    refused = [e for e in data.events() if e["event"] == "reload_refused"]
    assert len(refused) == 1  # reported once, not every tick
    assert re.match(rf"{re.escape(str(tmp_path / 'mission.yaml'))}:1[34]:\d+: ", refused[0]["errors"][0])
    assert [tree["tree"] for tree in data.trees()] == [0]
    late = [t for t, text in _logs(data) if text.startswith("hello one") and t > 5.0]
    assert late and result.outcome == "round_end"  # the old tree ran to the end of the round
    errors = [text for _, text in _logs(data) if text.startswith("reload refused")]
    assert errors and re.search(r"mission\.yaml:1[34]:\d+: ", errors[0])


def test_a_fixed_edit_after_a_broken_one_is_taken(tmp_path):
    broken = MISSION.replace("          - wait: 0.2", "          - wait: [0.2")
    fixed = MISSION.replace("hello one", "hello fixed")
    _result, data = _run(tmp_path, {15: broken, 30: fixed})
    kinds = [e["event"] for e in data.events() if e["event"].startswith("reload")]
    assert kinds == ["reload_refused", "reload"]
    assert any(text.startswith("hello fixed") for _, text in _logs(data))


def test_a_removed_blackboard_key_is_reported_and_a_new_one_takes_its_default(tmp_path):
    edited = MISSION.replace('  spare: {type: str, default: "kept"}', "  fresh: {type: float, default: 2.5}")
    _result, data = _run(tmp_path, {20: edited})
    reload = next(e for e in data.events() if e["event"] == "reload")
    assert reload["removed_keys"] == ["spare"] and reload["added_keys"] == ["fresh"]
    said = [text for _, text in _logs(data) if text.startswith("reloaded")]
    assert said and "dropped: spare" in said[0] and "fresh" in said[0]
    board = data.blackboard_at(reload["tick"] + 1)
    assert board["fresh"] == 2.5


def test_sim_watch_says_what_it_watches(tmp_path):
    path = tmp_path / "mission.yaml"
    path.write_text(textwrap.dedent(MISSION))
    done = subprocess.run(
        [sys.executable, "-m", "shelterbot.tools.cli", "run", str(path), "--hal", "clock", "--watch", "--no-trace"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0 or done.returncode == 1, done.stderr
    assert "watching 1 mission file(s)" in done.stderr


def test_a_save_caught_half_written_is_not_taken_for_an_edit(tmp_path):
    """A poll between a save's truncation and its write (a busy machine in CI: 6 reloads for 5
    saves) saw a file of another size: the watcher reads a changed file only once it holds still,
    so the half-written one is never loaded and the finished save is, once."""
    path = tmp_path / "mission.yaml"
    path.write_text(MISSION)
    watcher = MissionWatcher(path, load_mission(path))
    edited = MISSION.replace("hello one", "hello two")
    with path.open("w") as f:  # the save, stopped half-way
        f.write(edited[: len(edited) // 2])
        f.flush()
        assert watcher.poll() is None  # just changed: wait for it to hold still
        f.write(edited[len(edited) // 2 :])
    assert watcher.poll() is None  # changed again: still waiting
    change = watcher.poll()
    assert change is not None and change.error is None and change.mission is not None
    assert watcher.poll() is None
