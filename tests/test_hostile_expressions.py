"""Hostile conditions and `set` values: bounded values and nesting, errors at the right line and column
in quoted, block and folded scalars; YAML merge overrides; serial options; a bug exits 3 with a report."""

import subprocess
import sys
from pathlib import Path

import pytest

from shelterbot.common.errors import UserError
from shelterbot.engine.loader import load_mission
from shelterbot.hal.serial_backend import parse_address
from shelterbot.tools import cli as cli_module

CLI = [sys.executable, "-m", "shelterbot.tools.cli"]
HEAD = """\
mission: hostile
robot: rss2015
round: {duration_s: 5, deploy_before_end_s: 1}
blackboard:
  s: {type: str, default: "x"}
  n: {type: int, default: 1}
tree:
  sequence:
    children:
"""


def shelterbot(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def mission(tmp_path: Path, children: str, name: str = "m.yaml") -> Path:
    path = tmp_path / name
    path.write_text(HEAD + children)
    return path


def errors_of(path: Path) -> list[str]:
    with pytest.raises(UserError) as caught:
        load_mission(path)
    return [f"{d.location.line}:{d.location.col} {d.message}" for d in caught.value.diagnostics]


def test_a_huge_constant_value_is_refused_at_load_where_it_is_made(tmp_path):
    path = mission(tmp_path, "      - condition: \"'a' * 4000000000 == s\"\n      - condition: n * 10 ** 3 > 1\n")
    found = errors_of(path)
    assert found[0].startswith("10:21 the expression repeats a value to 4000000000 items")
    assert found[1].startswith("11:27 the ** operator")


@pytest.mark.parametrize(
    "expr, growth",
    [("s + s", "a value of 16384 items"), ("n * n * n + 7", "an integer of over 256 bits")],
)
def test_a_set_that_grows_every_tick_stops_at_the_bound_with_an_error(tmp_path, expr, growth):
    key = expr.split()[0]
    body = f"      - repeat:\n          times: 100\n          child:\n            set: {{{key}: {{expr: {expr}}}}}\n"
    done = shelterbot("run", str(mission(tmp_path, body)), "--hal", "clock", "--no-trace", timeout=60)
    said = " ".join((done.stdout + done.stderr).split())
    assert "no success" in said and growth in said, said
    assert "Traceback" not in done.stderr


def test_string_formatting_with_percent_is_refused(tmp_path):
    body = "      - condition: \"('%0999999999d' % n) == s\"\n"
    assert errors_of(mission(tmp_path, body)) == ["10:22 % on a string (formatting) is not allowed in a condition"]


@pytest.mark.parametrize(
    "expr",
    ["not " * 495 + "n", "+".join(["n"] * 990) + " > 1", "-" * 1990 + "n"],
    ids=["not-chain", "sum-chain", "minus-chain"],
)
def test_long_operator_chains_are_a_located_error_not_a_recursion_error(tmp_path, expr):
    path = mission(tmp_path, f"      - condition: {expr}\n")
    done = shelterbot("validate", str(path), timeout=20)
    assert done.returncode == 1 and "nests operators more than 60 deep" in done.stdout, done.stdout
    assert "Traceback" not in done.stderr and done.stdout.startswith(f"{path}:10:")


def test_errors_in_quoted_block_and_folded_conditions_point_at_the_name(tmp_path):
    body = r"""      - condition: '''it''''s'' == s and bad1 > 1'
      - condition: |
          n > 1 and
            bad2 > 2
      - condition: >-
          n > 1 and
          bad3 > 2
      - condition: n > 1 and
          bad4 > 2
      - condition: "n > 1 and
          bad5 > 2"
      - condition: "'\u00e9\x41\t' == s and bad6"
      - {condition: "n > 1 and \
            bad7 > 2"}
"""
    found = [e.split(" ", 1)[0] for e in errors_of(mission(tmp_path, body))]
    assert found == ["10:42", "13:13", "16:11", "18:11", "20:11", "21:45", "23:13"]


def test_a_condition_over_several_lines_runs(tmp_path):
    body = "      - condition: |\n          n == 1 and\n          s == 'x'\n"
    done = shelterbot("run", str(mission(tmp_path, body)), "--hal", "clock", "--no-trace")
    assert done.returncode == 0 and "success (success" in done.stdout, done.stdout + done.stderr


def test_a_key_after_a_yaml_merge_overrides_it_and_a_real_duplicate_is_still_refused(tmp_path):
    text = HEAD.replace(
        "  n: {type: int, default: 1}\n",
        "  n: &d {type: int, default: 1}\n"
        "  m:\n    <<: *d\n    default: 2\n"
        "  k:\n    <<: [{type: int, default: 5}, *d]\n",
    )
    path = tmp_path / "merge.yaml"
    path.write_text(text + "      - condition: m == 2 and k == 5 and n == 1\n")
    done = shelterbot("run", str(path), "--hal", "clock", "--no-trace")
    assert done.returncode == 0 and "success (success" in done.stdout, done.stdout + done.stderr
    path.write_text(
        text.replace("    default: 2\n", "    default: 2\n    default: 3\n") + "      - condition: m == 2\n"
    )
    assert any("appears twice" in e for e in errors_of(path))


@pytest.mark.parametrize("option", ["baud=-5", "baud=0", "baud=nan", "reconnect_s=nan", "hello_s=-1"])
def test_serial_options_out_of_range_are_one_error(option):
    with pytest.raises(UserError) as caught:
        parse_address(f"serial:/dev/ttyUSB0?{option}")
    assert caught.value.diagnostics[0].kind == "bad-hal"


def test_an_internal_error_exits_3_with_a_crash_report(monkeypatch, capsys, tmp_path):
    def broken() -> None:
        raise RuntimeError("a bug")

    monkeypatch.setattr(cli_module, "app", broken)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    with pytest.raises(SystemExit) as done:
        cli_module.main()
    assert done.value.code == 3
    err = capsys.readouterr().err
    assert "internal error (RuntimeError: a bug)" in err and "Traceback" not in err
    (report,) = tmp_path.glob("shelterbot-crash-*.txt")
    assert str(report) in err and "RuntimeError: a bug" in report.read_text()


def test_render_never_replaces_its_input_or_a_users_file_but_redraws_its_own(tmp_path):
    from shutil import copy

    from typer.testing import CliRunner

    from shelterbot.tools.cli import app

    runner = CliRunner()
    own = tmp_path / "m.txt"
    copy(Path(__file__).parent.parent / "missions" / "examples" / "patrol.yaml", own)
    before = own.read_bytes()
    assert runner.invoke(app, ["render", str(own), "-o", str(own)]).exit_code == 2 and own.read_bytes() == before
    notes = tmp_path / "notes.dot"
    notes.write_text("my graph")
    refused = runner.invoke(app, ["render", str(own), "-o", str(notes)])
    assert refused.exit_code == 2 and "--force" in refused.stderr and notes.read_text() == "my graph"
    for name in ("tree.txt", "tree.dot"):
        for _ in range(2):  # its own drawing may be drawn again
            assert runner.invoke(app, ["render", str(own), "-o", str(tmp_path / name)]).exit_code == 0


def test_an_output_in_a_folder_that_refuses_files_is_refused_up_front(tmp_path):
    done = shelterbot("sim", "--duration", "1", "--trace", "/proc/run.mcap")
    assert done.returncode == 2 and "cannot create a file in /proc" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr


SMALL_CHALLENGE_MAP = """#Comment line
map {
  bottom_left { 0 0 }
  top_right { 3 3 }
  robot_start { 0.5 0.5 }
  robot_goal { 2.5 2.5 }
  obstacles {
    num_obstacles 1
    0 {
      num_points 3
      0 { 1 1 }
      1 { 2 1 }
      2 { 2 2 }
    }
  }
}
"""


def test_form_feed_vertical_tab_and_line_separator_end_no_line_in_a_legacy_map(tmp_path):
    from shelterbot.maps.legacy import load_challenge_map

    lines = SMALL_CHALLENGE_MAP.split("\n")
    lines[1:1] = ["# a note \x0b with a vertical tab, \x0c a form feed and \u2028 a line separator", "", "stray"]
    path = tmp_path / "odd.txt"
    path.write_text("\n".join(lines))
    with pytest.raises(UserError) as caught:
        load_challenge_map(path)
    where = caught.value.diagnostics[0].location
    assert (where.line, where.col) == (4, 1) and "stray" in caught.value.diagnostics[0].message
