"""Valid missions that use every node kind, ticked on simulated time to a known outcome."""

import pytest

from helpers import run_text, write
from shelterbot.engine.trace import read_trace

HEAD = """
mission: t
round: {duration_s: 60, deploy_before_end_s: 10}
blackboard:
  count: {type: int, default: 0}
  halts: {type: int, default: 0}
  pose: {type: pose}
  done: {type: bool, default: false}
  note: {type: str, default: ""}
"""


def run(tmp_path, tree: str, extra: str = "", **kw):
    return run_text(tmp_path, HEAD + extra + "tree:\n" + tree, **kw)


def test_sequence_with_memory_resumes_the_running_child(tmp_path):
    result, engine = run(
        tmp_path,
        """
  sequence:
    memory: true
    children:
      - ToyCount: {step: 1}
      - ToyRunFor: {ticks: 3}
""",
    )
    assert result.outcome == "success"
    assert engine.board.get("count") == 1  # the first child is not ticked again
    assert result.ticks == 4


def test_reactive_sequence_reticks_earlier_children(tmp_path):
    result, engine = run(
        tmp_path,
        """
  sequence:
    memory: false
    children:
      - ToyCount: {step: 1}
      - ToyRunFor: {ticks: 3}
""",
    )
    assert result.outcome == "success"
    assert engine.board.get("count") == 4


def test_reactive_selector_preempts_a_running_lower_priority(tmp_path):
    result, engine = run(
        tmp_path,
        """
  selector:
    children:
      - sequence:
          children:
            - condition: count >= 3
            - set: {note: preempted}
      - sequence:
          memory: false
          children:
            - ToyCount
            - ToyRunFor: {ticks: 100}
""",
    )
    assert result.outcome == "success"
    assert engine.board.get("note") == "preempted"
    assert engine.board.get("halts") == 1  # the running leaf was halted


def test_parallel_policies(tmp_path):
    one, _ = run(
        tmp_path,
        """
  parallel:
    policy: one
    children:
      - ToyRunFor: {ticks: 2}
      - ToyRunFor: {ticks: 50}
""",
    )
    assert (one.outcome, one.ticks) == ("success", 3)
    every, _ = run(
        tmp_path,
        """
  parallel:
    policy: all
    children:
      - ToyRunFor: {ticks: 2}
      - ToyRunFor: {ticks: 5}
""",
    )
    assert (every.outcome, every.ticks) == ("success", 6)
    chosen, _ = run(
        tmp_path,
        """
  parallel:
    policy: selected
    selected: [short]
    children:
      - ToyRunFor: {name: short, ticks: 1}
      - ToyRunFor: {name: long, ticks: 50}
""",
    )
    assert (chosen.outcome, chosen.ticks) == ("success", 2)


def test_timeout_fails_and_halts_its_child_on_hal_time(tmp_path):
    result, engine = run(tmp_path, "  timeout:\n    seconds: 1.5\n    child: {ToyRunFor: {ticks: 1000}}\n")
    assert result.outcome == "failure"
    assert result.time_s == pytest.approx(1.5, abs=0.11)
    assert engine.board.get("halts") == 1


def test_retry_and_repeat(tmp_path):
    retried, engine = run(
        tmp_path,
        """
  retry:
    attempts: 3
    child:
      sequence:
        children:
          - ToyCount
          - condition: count >= 3
""",
    )
    assert retried.outcome == "success" and engine.board.get("count") == 3
    short, engine = run(
        tmp_path,
        """
  retry:
    attempts: 2
    child:
      sequence: {children: [ToyCount, {condition: count >= 3}]}
""",
    )
    assert short.outcome == "failure" and engine.board.get("count") == 2
    repeated, engine = run(tmp_path, "  repeat: {times: 4, child: {ToyCount: {step: 2}}}\n")
    assert repeated.outcome == "success" and engine.board.get("count") == 8


def test_inverter_one_shot_succeed_fail(tmp_path):
    inverted, _ = run(tmp_path, "  inverter: {child: fail}\n")
    assert inverted.outcome == "success"
    inverted, _ = run(tmp_path, "  inverter: {child: succeed}\n")
    assert inverted.outcome == "failure"
    once, engine = run(
        tmp_path,
        """
  repeat:
    times: 5
    child:
      one_shot: {child: ToyCount}
""",
    )
    assert once.outcome == "success" and engine.board.get("count") == 1


def test_guard_halts_its_child_when_the_condition_stops_holding(tmp_path):
    result, engine = run(
        tmp_path,
        """
  guard:
    condition: count < 5
    child:
      parallel:
        policy: all
        children:
          - repeat: {child: ToyCount}
          - ToyRunFor: {ticks: 1000}
""",
    )
    assert result.outcome == "failure"
    assert engine.board.get("count") == 5
    assert engine.board.get("halts") == 1


def test_rate_limits_how_often_the_child_is_ticked(tmp_path):
    result, engine = run(
        tmp_path,
        """
  parallel:
    policy: selected
    selected: [clock]
    children:
      - ToyRunFor: {name: clock, ticks: 30}
      - repeat: {child: {rate: {hz: 2, child: ToyCount}}}
""",
    )
    assert result.outcome == "success"
    assert result.ticks == 31  # 3.1 s at 10 Hz
    assert engine.board.get("count") in (6, 7)  # twice a second, not every tick


def test_wait_log_and_set_with_expressions(tmp_path):
    result, engine = run(
        tmp_path,
        """
  sequence:
    children:
      - wait: 2.0
      - set: {count: 41, note: "x"}
      - set: {count: {expr: count + 1}, done: {expr: count >= 41}}
      - log: {message: "count is {count}", level: warning}
""",
    )
    assert result.outcome == "success"
    assert result.time_s == pytest.approx(2.0, abs=0.11)
    assert engine.board.get("count") == 42 and engine.board.get("done") is True
    logs = [m["message"] for _, m in read_trace(tmp_path / "run.mcap").topic("/log")]
    assert "count is 42" in logs


def test_subtrees_bind_params_and_remap_keys(tmp_path):
    extra = """
params:
  step: {type: int, default: 5}
subtrees:
  bump:
    params:
      by: {type: int, default: 1}
    tree:
      sequence:
        children:
          - ToyCount: {step: "${args.by}"}
          - set: {tally: {expr: tally + args.by}}
"""
    result, engine = run(
        tmp_path,
        """
  sequence:
    children:
      - subtree: {use: bump, params: {by: "${params.step}"}, remap: {tally: halts}}
      - subtree: {use: bump, remap: {tally: halts, count: halts}}
""",
        extra=extra,
    )
    assert result.outcome == "success"
    assert engine.board.get("count") == 5
    assert engine.board.get("halts") == 5 + 1 + 1  # remapped: both ToyCount and set wrote 'halts'


def test_params_can_be_overridden(tmp_path):
    extra = "params:\n  n: {type: int, default: 2, min: 1}\n"
    tree = "  repeat: {times: '${params.n}', child: ToyCount}\n"
    _, engine = run(tmp_path, tree, extra=extra)
    assert engine.board.get("count") == 2
    _, engine = run(tmp_path, tree, extra=extra, overrides={"n": "7"})
    assert engine.board.get("count") == 7


def test_includes_anchors_and_merge_keys(tmp_path):
    write(
        tmp_path,
        "shared/count.yaml",
        """
        blackboard:
          extra: {type: int, default: 0}
        subtrees:
          count_twice:
            tree:
              repeat: {times: 2, child: {ToyCount: &big {step: 10}}}
        """,
    )
    result, engine = run(
        tmp_path,
        """
  sequence:
    children:
      - subtree: count_twice
      - ToyCount: &small {step: 1}
      - ToyCount: {<<: *small, name: merged}
""",
        extra="include: [shared/count.yaml]\n",
    )
    assert result.outcome == "success"
    assert engine.board.get("count") == 22
    names = [n.name for n in engine.built.nodes]
    assert "merged" in names


def test_deploy_due_turns_true_before_the_round_ends(tmp_path):
    result, _engine = run(
        tmp_path,
        """
  sequence:
    children:
      - condition: not deploy_due
      - ToyRunFor: {ticks: 10000}
""",
    )
    assert result.outcome == "round_end"
    assert result.time_s == pytest.approx(60.0, abs=0.11)
    result, _ = run(
        tmp_path,
        """
  sequence:
    memory: false
    children:
      - condition: not deploy_due
      - ToyRunFor: {ticks: 10000}
""",
    )
    assert result.outcome == "failure"
    assert result.time_s == pytest.approx(50.0, abs=0.11)


def test_a_leaf_that_raises_fails_and_the_tree_carries_on(tmp_path):
    result, engine = run(
        tmp_path,
        """
  selector:
    children:
      - ToyRaise
      - set: {note: recovered}
""",
    )
    assert result.outcome == "success"
    assert engine.board.get("note") == "recovered"
    logs = read_trace(tmp_path / "run.mcap").topic("/log")
    assert any(m["level"] == 4 and "RuntimeError: toy failure" in m["message"] for _, m in logs)


def test_same_mission_same_trace(tmp_path):
    tree = "  repeat: {times: 20, child: {sequence: {children: [ToyCount, {wait: 0.3}]}}}\n"
    a = tmp_path / "a"
    b = tmp_path / "b"
    run(a, tree)
    run(b, tree)
    ta, tb = read_trace(a / "run.mcap"), read_trace(b / "run.mcap")
    for topic in ("/shelterbot/status", "/shelterbot/blackboard", "/log"):
        assert ta.topic(topic) == tb.topic(topic)
    assert len(ta.topic("/shelterbot/status")) > 20


@pytest.mark.parametrize(("retries", "outcome", "recovered"), [(3, "success", 1), (1, "failure", 1)])
def test_recovery_runs_the_recovery_after_a_failure_and_tries_the_child_again(tmp_path, retries, outcome, recovered):
    result, engine = run(
        tmp_path,
        f"""
  recovery:
    retries: {retries}
    child: {{condition: done}}
    recover: {{set: {{done: true, count: {{expr: count + 1}}}}}}
""",
    )
    assert result.outcome == outcome and engine.board.get("count") == recovered
    assert [n.kind for n in engine.built.specs] == ["retry", "selector", "condition", "sequence", "set", "fail"]


def test_recovery_gives_up_after_its_retries_when_the_recovery_does_not_help(tmp_path):
    result, engine = run(
        tmp_path,
        """
  recovery:
    retries: 3
    child: {condition: done}
    recover: {set: {count: {expr: count + 1}}}
""",
    )
    assert result.outcome == "failure" and engine.board.get("count") == 3
