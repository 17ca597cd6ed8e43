"""Hostile inputs: nothing a user has is overwritten, every read is bounded, numbers are finite, and
each problem is one located error (exit 2), never a traceback or a hang."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.writer import Writer
from typer.testing import CliRunner

from helpers import write_json_trace
from shelterbot.engine.trace import read_trace
from shelterbot.tools.cli import app

ROOT = Path(__file__).parent.parent
PATROL = ROOT / "missions" / "examples" / "patrol.yaml"
CLI = [sys.executable, "-m", "shelterbot.tools.cli"]
runner = CliRunner()


def cli(*args: str, timeout: float = 60):
    """Run shelterbot in a subprocess (a hang fails the test by its timeout)."""
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def patrol_trace(tmp_path):
    trace = tmp_path / "run.mcap"
    done = runner.invoke(app, ["run", str(PATROL), "--hal", "clock", "--trace", str(trace), "-q", "--json"])
    assert done.exit_code == 0, done.output
    return trace


def test_no_command_replaces_its_own_input(tmp_path, patrol_trace):
    mission = tmp_path / "m.yaml"
    shutil.copy(PATROL, mission)
    before = {p: p.read_bytes() for p in (mission, patrol_trace)}
    cases = [
        ["trace", "view", str(patrol_trace), "-o", str(patrol_trace)],
        ["replay", str(patrol_trace), str(mission), "-o", str(patrol_trace)],
        ["run", str(mission), "--hal", "clock", "--trace", str(mission)],
        ["map", "convert", str(ROOT / "maps" / "arenas" / "default.yaml"), "-o", str(mission)],
    ]
    for args in cases:
        done = runner.invoke(app, args)
        assert done.exit_code == 2, (args, done.output)
        assert "[output-is-input]" in done.stderr or "[output-exists]" in done.stderr, done.stderr
    assert {p: p.read_bytes() for p in before} == before


def test_an_existing_file_shelterbot_did_not_write_needs_force(tmp_path, patrol_trace):
    notes = tmp_path / "notes.html"
    notes.write_text("my notes")
    refused = runner.invoke(app, ["trace", "view", str(patrol_trace), "-o", str(notes)])
    assert refused.exit_code == 2 and "--force" in refused.stderr and notes.read_text() == "my notes"
    again = runner.invoke(app, ["trace", "view", str(patrol_trace), "-o", str(tmp_path / "page.html")])
    assert again.exit_code == 0
    twice = runner.invoke(app, ["trace", "view", str(patrol_trace), "-o", str(tmp_path / "page.html")])
    assert twice.exit_code == 0  # its own page may be written again
    forced = runner.invoke(app, ["trace", "view", str(patrol_trace), "-o", str(notes), "--force"])
    assert forced.exit_code == 0 and "my notes" not in notes.read_text()


def test_batch_into_a_file_is_refused_before_any_round_runs(tmp_path):
    target = tmp_path / "results"
    target.write_text("not a folder")
    done = runner.invoke(app, ["batch", "--arenas", "1", "--missions", "primary", "-o", str(target)])
    assert done.exit_code == 2 and "is a file, not a folder" in done.stderr
    assert target.read_text() == "not a folder"


@pytest.mark.parametrize("where", ["mission", "map", "robot", "trace"])
def test_fifos_and_devices_are_refused_not_read(tmp_path, where):
    fifo = tmp_path / ("x.mcap" if where == "trace" else "x.yaml")
    os.mkfifo(fifo)
    args = {
        "mission": ["validate", str(fifo)],
        "map": ["map", "show", str(fifo)],
        "robot": ["validate", str(PATROL), "--robot", str(fifo)],
        "trace": ["trace", "info", str(fifo)],
    }[where]
    done = cli(*args, timeout=30)  # a read of a FIFO with no writer would block for ever
    said = done.stdout + done.stderr  # validate reports on stdout, the other commands on stderr
    assert done.returncode in (1, 2) and "not a regular file" in said, said
    assert "Traceback" not in said
    zero = cli("validate", "/dev/zero", timeout=30)
    assert zero.returncode in (1, 2) and "not a regular file" in zero.stdout


def test_non_utf8_bytes_and_nul_are_located(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_bytes(b"mission: x\ntree:\n  wait: 1\n# caf\xe9\n")
    done = cli("validate", str(bad))
    assert f"{bad}:4:6: error: the file is not UTF-8 text" in done.stdout
    nul = tmp_path / "nul.yaml"
    nul.write_bytes(b"mission: x\ntree:\n  wait: 1\n  \x00\n")
    assert f"{nul}:4:3: error: the file holds a NUL" in cli("validate", str(nul)).stdout


@pytest.mark.parametrize(
    "text",
    [
        "mission: x\nround:\n  duration_s: .inf\ntree:\n  wait: 1\n",
        "mission: x\ntree:\n  wait: .nan\n",
        "mission: x\nround:\n  duration_s: 1e400\ntree:\n  wait: 1\n",
    ],
)
def test_non_finite_numbers_in_a_mission_are_refused_where_they_are(tmp_path, text):
    path = tmp_path / "m.yaml"
    path.write_text(text)
    done = cli("validate", str(path))
    assert done.returncode == 1 and "finite number" in done.stdout and f"{path}:3:" in done.stdout


def test_bad_numbers_on_the_command_line_are_usage_errors():
    for args in (["--duration", "-5"], ["--duration", "nan"], ["--duration", "inf"], ["--seed", "-1"]):
        done = runner.invoke(app, ["run", str(PATROL), "--hal", "clock", "--no-trace", *args])
        assert done.exit_code == 2 and "[bad-option]" in done.stderr, (args, done.output)
    nan = runner.invoke(app, ["validate", str(ROOT / "missions" / "primary.yaml"), "--set", "rest_after_failure_s=nan"])
    assert "not a finite number" in nan.stdout


def test_a_world_too_big_to_be_metres_is_refused(tmp_path):
    path = tmp_path / "big.yaml"
    path.write_text("name: big\nbounds: {xmin: 0, ymin: 0, xmax: 300, ymax: 3}\nstart: {x: 1, y: 1}\n")
    done = cli("map", "show", str(path))
    assert done.returncode == 2 and f"{path}:2:" in done.stderr and "at most 50 m" in done.stderr


def test_a_foreign_binary_message_does_not_stop_the_trace_reader(tmp_path, patrol_trace):
    mixed = tmp_path / "mixed.mcap"
    original = read_trace(patrol_trace)
    with open(mixed, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="another tool")
        foreign = writer.register_channel("/camera/raw", "cdr", writer.register_schema("x", "ros2msg", b""))
        writer.add_message(foreign, 0, b"\x00\x01\xff binary", 0)
        schema = writer.register_schema("shelterbot.Tree", "jsonschema", b"{}")
        tree = writer.register_channel("/shelterbot/tree", "json", schema)
        for t, message in original.topic("/shelterbot/tree"):
            writer.add_message(tree, int(t * 1e9), json.dumps(message).encode(), int(t * 1e9))
        writer.finish()
    data = read_trace(mixed)
    assert data.skipped == 1 and len(data.trees()) == len(original.trees()) >= 1


def test_subtrees_that_multiply_are_refused_quickly_with_their_chain(tmp_path):
    """Each subtree uses the next twice: 17 levels make 131,072 leaves (it took 33 s and 573 MB)."""
    lines = ["mission: bomb", "subtrees:", "  s0:", "    tree:", "      wait: 0.1"]
    for k in range(1, 17):
        lines += [f"  s{k}:", "    tree:", "      sequence:", "        children:"]
        lines += [f"          - subtree: s{k - 1}"] * 2
    lines += ["tree:", "  subtree: s16"]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n")
    done = cli("validate", str(path), timeout=20)
    assert done.returncode == 1 and "[too-many-nodes]" in done.stdout and "s16 -> s15" in done.stdout


def test_nesting_past_the_limit_is_a_located_error_not_a_recursion_error(tmp_path):
    lines, indent = ["mission: deep", "tree:"], "  "
    for _ in range(300):
        lines += [indent + "inverter:", indent + "  child:"]
        indent += "    "
    path = tmp_path / "deep.yaml"
    path.write_text("\n".join([*lines, indent + "wait: 1"]) + "\n")
    done = cli("validate", str(path), timeout=20)
    assert done.returncode == 1 and "[too-deep]" in done.stdout and "Traceback" not in done.stderr
    lists = tmp_path / "lists.yaml"
    lists.write_text("mission: lists\ntree:\n  wait: 1\ndescription: " + "[" * 600 + "]" * 600 + "\n")
    nested = cli("validate", str(lists), timeout=20)
    assert "[too-deep]" in nested.stdout and "Traceback" not in nested.stderr


CORNER_START = """\
name: corner-start
bounds: {xmin: 0.0, ymin: 0.0, xmax: 3.0, ymax: 3.0}
start: {x: 0.05, y: 0.05, theta: 0.0}
sites:
- {x: 2.0, y: 2.0}
obstacles:
- [[1.9, 1.9], [2.1, 1.9], [2.1, 2.1], [1.9, 2.1]]
- [[2.4, 0.4], [2.9, 1.0], [2.9, 0.5], [2.4, 0.7]]
- [[2.8, 2.8], [3.4, 2.8], [3.4, 3.4], [2.8, 3.4]]
blocks:
- {x: 1.0, y: 1.0, colour: red}
"""


def test_a_map_that_cannot_be_right_is_said_so_and_the_robot_stays_in_the_world(tmp_path):
    path = tmp_path / "corner.yaml"
    path.write_text(CORNER_START)
    shown = cli("map", "show", str(path), "-o", str(tmp_path / "corner.png"))
    notes = " ".join(shown.stderr.split())
    assert shown.returncode == 0
    assert "the start (0.05, 0.05) is 0.06 m from a wall" in notes and "overlaps it" in notes  # in the corner
    assert "construction site 0 (2, 2) lies inside an obstacle" in notes
    assert "obstacle 1 crosses itself" in notes and "obstacle 2 reaches outside the world" in notes
    trace = tmp_path / "run.mcap"
    done = cli("sim", "--map", str(path), "--duration", "20", "--trace", str(trace), "-q")
    assert done.returncode in (0, 1), done.stderr
    poses = [m["pose"]["position"] for _, m in read_trace(trace).topic("/sim/pose")]
    assert all(0.0 < p["x"] < 3.0 and 0.0 < p["y"] < 3.0 for p in poses)  # never outside the world
    assert poses[0]["x"] > 0.2 and poses[0]["y"] > 0.2  # started where its base is clear


def test_a_start_outside_the_world_is_refused(tmp_path):
    path = tmp_path / "off.yaml"
    path.write_text(CORNER_START.replace("start: {x: 0.05, y: 0.05", "start: {x: -1.0, y: 0.5"))
    done = cli("sim", "--map", str(path), "--duration", "5", "--no-trace")
    assert done.returncode == 2 and "lies outside the world" in done.stderr and "Traceback" not in done.stderr


def test_a_challenge_map_with_a_stray_closing_brace_is_read_with_a_note(tmp_path):
    folder = tmp_path / ("a folder with a long name, " * 3)  # the note's location is longer than 80 columns
    folder.mkdir()
    path = folder / "final.txt"
    path.write_text(CHALLENGE_WITH_STRAY_BRACE)
    shown = cli("map", "show", str(path), "-o", str(tmp_path / "final.png"))
    assert shown.returncode == 0, shown.stderr
    assert f"{path}:10:1: a stray '}}' after the end of the map was ignored" in shown.stderr  # on one line
    path.write_text(CHALLENGE_WITH_STRAY_BRACE.replace("}\n}\n", "}\nobstacles\n", 1))
    assert cli("map", "show", str(path)).returncode == 2  # anything else after the map is still an error


CHALLENGE_WITH_STRAY_BRACE = """\
map {
    bottom_left { 0.0 0.0 }
    top_right { 3.0 3.0 }
    robot_start { 0.6 0.6 }
    robot_goal { 2.2 2.2 }
    obstacles {
        num_obstacles 0
    }
}
}
"""


def test_another_tools_messages_on_our_channel_names_are_skipped_not_a_traceback(tmp_path, patrol_trace):
    original = read_trace(patrol_trace)
    theirs = [(0.1 * k, {"foo": k}) for k in range(5)]
    channels = {"/shelterbot/tree": original.topic("/shelterbot/tree")}
    channels.update({topic: theirs for topic in ("/shelterbot/status", "/shelterbot/blackboard", "/sim/pose", "/log")})
    foreign = write_json_trace(tmp_path / "foreign.mcap", channels)
    assert read_trace(foreign).skipped == 20
    for command in (["stats"], ["show"], ["view", "-o", str(tmp_path / "page.html")], ["diff", str(patrol_trace)]):
        done = cli("trace", command[0], str(foreign), *command[1:])
        assert done.returncode in (0, 1) and "Traceback" not in done.stderr, (command, done.stderr[-500:])


@pytest.mark.parametrize(
    "change,message",
    [
        (("num_points 4", ""), "expected 'num_points'"),
        (("top_radius 0.055", "top_radius -0.055"), "top_radius"),
    ],
)
def test_a_challenge_map_with_a_bad_field_is_one_located_error(tmp_path, change, message):
    path = tmp_path / "bad.txt"
    path.write_text(CHALLENGE_WITH_AN_OBSTACLE.replace(*change, 1))
    done = cli("map", "show", str(path))
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr
    assert re.search(rf"{re.escape(str(path))}:\d+:\d+: error", done.stderr)


def test_a_block_of_three_cubes_in_a_challenge_map_is_one_located_error(tmp_path):
    path = tmp_path / "three.txt"
    objects = "    construction_objects {\n        num_construction_objects 1\n        0 {\n"
    objects += "            position { 1.0 1.0 }\n            size 3\n        }\n    }\n    obstacles {"
    path.write_text(CHALLENGE_WITH_STRAY_BRACE.replace("    obstacles {", objects))
    done = cli("map", "show", str(path))
    assert done.returncode == 2 and "size is 1 or 2 cubes, not 3" in done.stderr and "Traceback" not in done.stderr


def test_the_extra_wall_fault_on_a_map_without_a_site_runs(tmp_path):
    path = tmp_path / "nosite.yaml"
    path.write_text("name: nosite\nbounds: {xmin: 0, ymin: 0, xmax: 3, ymax: 3}\nstart: {x: 1, y: 1}\n")
    done = cli("sim", "--map", str(path), "--faults", "extra_wall=true", "--duration", "3", "--no-trace")
    assert done.returncode in (0, 1) and "Traceback" not in done.stderr, done.stderr[-500:]


CHALLENGE_WITH_AN_OBSTACLE = """\
map {
    bottom_left { 0.0 0.0 }
    top_right { 3.0 3.0 }
    robot_start { 0.6 0.6 }
    robot_goal { 2.2 2.2 }
    fiducials {
        num_fiducials 1
        0 {
            position { 0.05 1.5 }
            top_color red
            bottom_color blue
            top_radius 0.055
            bottom_radius 0.055
        }
    }
    obstacles {
        num_obstacles 1
        0 {
            num_points 4
            0 { 1.0 1.0 }
            1 { 1.2 1.0 }
            2 { 1.2 1.2 }
            3 { 1.0 1.2 }
        }
    }
}
"""
