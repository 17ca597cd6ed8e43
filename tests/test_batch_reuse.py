"""A batch worker runs round after round: each round is a pure function of its job, so a round run
in a worker that already ran others writes the same trace as the same round in a fresh process."""

import json
import subprocess
import sys
from dataclasses import asdict

from shelterbot.engine.trace import read_trace
from shelterbot.tools.batch import Job, run_job

WALL_CLOCK_FIELDS = {"seconds"}  # the planner's own time, and any field named for wall time


def messages(path) -> dict:
    """Every channel's decoded messages, without the fields that measure wall-clock time or name files."""
    trace = read_trace(path)
    return {topic: [_without_wall_time(m) for _t, m in items] for topic, items in trace.messages.items()}


def _without_wall_time(value):
    if isinstance(value, dict):
        return {k: _without_wall_time(v) for k, v in value.items() if "wall" not in k and k not in WALL_CLOCK_FIELDS}
    if isinstance(value, list):
        return [_without_wall_time(v) for v in value]
    return value


def test_a_round_in_a_reused_worker_writes_the_trace_a_fresh_process_writes(tmp_path):
    reused, fresh = tmp_path / "reused", tmp_path / "fresh"
    reused.mkdir()
    fresh.mkdir()
    first = Job("primary", seed=8, arena_seed=8, duration=20.0, family="rooms")
    second = Job("primary", seed=5, arena_seed=5, duration=30.0, trace_dir=str(reused))
    assert run_job(first)["error"] == "none"  # this process has run a round (and the tests before)
    row = run_job(second)
    assert row["error"] == "none", row
    job = json.dumps({**asdict(second), "trace_dir": str(fresh)})
    code = (
        "import json; from shelterbot.tools.batch import Job, run_job; "
        f"print(run_job(Job(**json.loads({job!r})))['error'])"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.stdout.strip().endswith("none"), done.stdout + done.stderr
    (a,) = reused.glob("*.mcap")
    (b,) = fresh.glob("*.mcap")
    diff = subprocess.run(
        [sys.executable, "-m", "shelterbot.tools.cli", "trace", "diff", str(a), str(b)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "agree at every tick" in diff.stdout, diff.stdout + diff.stderr
    ours, theirs = messages(a), messages(b)
    assert ours.keys() == theirs.keys()
    different = [topic for topic in ours if ours[topic] != theirs[topic]]
    assert different == [], [(t, _first_difference(ours[t], theirs[t])) for t in different]


def _first_difference(a: list, b: list):
    for k, (x, y) in enumerate(zip(a, b, strict=False)):
        if x != y:
            return k, str(x)[:300], str(y)[:300]
    return len(a), len(b)


def test_a_batch_of_more_rounds_than_a_worker_runs_finishes():
    """Regression (CPython gh-115634): with max_tasks_per_child, ProcessPoolExecutor stopped once a
    worker retired with rounds still queued, and a 100-arena bench hung at its 50th round."""
    code = (
        "from shelterbot.tools import batch\n"
        "batch.ROUNDS_PER_WORKER = 2\n"
        "if __name__ == '__main__':\n"
        "    jobs = [batch.Job('primary', seed=k, arena_seed=k, duration=1.0) for k in range(5)]\n"
        "    rows = batch.run_local(jobs, 1, lambda row: None)\n"
        "    print(sorted(r['seed'] for r in rows), {r['error'] for r in rows})\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.stdout.strip() == "[0, 1, 2, 3, 4] {'none'}", done.stdout + done.stderr
