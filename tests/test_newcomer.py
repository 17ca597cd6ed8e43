"""What a newcomer met (issue: progress, hints, exit codes, trace views, batch files): each a
behaviour a user relies on, checked as they would meet it."""

import csv
import io
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from shelterbot.tools.batch import NO_ERROR, per_mission, write_results
from shelterbot.tools.cli import app

ROOT = Path(__file__).parent.parent
runner = CliRunner()
CLI = [sys.executable, "-m", "shelterbot.tools.cli"]


def _row(mission: str, seed: int, tower_time: float | None, wall: float, error: str = NO_ERROR) -> dict:
    return {
        "mission": mission,
        "map": "generated:1",
        "seed": seed,
        "success": tower_time is not None,
        "tower_time_s": tower_time,
        "blocks_collected": 6 if tower_time else 2,
        "wall_s": wall,
        "error": error,
    }


def test_batch_medians_of_an_even_count_are_the_mean_of_the_middle_two():
    figures = [(100.0, 10.0), (300.0, 20.0), (200.0, 30.0), (400.0, 40.0)]
    rows = [_row("primary", i, t, w) for i, (t, w) in enumerate(figures)]
    stats = per_mission(rows)["primary"]
    assert stats["median_tower_time_s"] == 250.0 and stats["median_wall_s"] == 25.0


def test_runs_csv_error_column_is_a_string_in_every_row(tmp_path):
    rows = [_row("primary", 1, 100.0, 10.0), _row("primary", 2, None, 5.0, "ValueError: bad map")]
    paths = write_results(rows, tmp_path, {})
    read = list(csv.DictReader(io.StringIO(paths["csv"].read_text())))
    assert [r["error"] for r in read] == ["none", "ValueError: bad map"]  # no empty cell to read as NaN
    assert per_mission(rows)["primary"]["errors"] == 1


def test_batch_with_an_unknown_mission_lists_the_bundled_ones(tmp_path):
    result = runner.invoke(app, ["batch", "--missions", "nosuch", "--arenas", "1", "-o", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "site-packages" not in result.output and "primary" in result.output and "fallback" in result.output


def test_validate_with_an_unknown_robot_or_parameter_is_a_usage_error():
    mission = str(ROOT / "missions" / "primary.yaml")
    for extra in (["--robot", "nosuch"], ["--set", "foo=1"]):
        result = runner.invoke(app, ["validate", mission, *extra])
        assert result.exit_code == 2, (extra, result.output)
    assert runner.invoke(app, ["validate", mission]).exit_code == 0


def test_a_fault_named_without_its_value_says_it_needs_one():
    from shelterbot.common.errors import UserError
    from shelterbot.sim.faults import Faults

    try:
        Faults.parse("sonar_dropout")
    except UserError as exc:
        text = str(exc)
    assert "needs a value: sonar_dropout=VALUE" in text and "did you mean" not in text
    assert Faults.parse("extra_wall").extra_wall is True  # a switch named alone is on


def test_the_end_of_a_run_says_how_to_look_at_its_trace(tmp_path):
    trace = tmp_path / "run.mcap"
    result = runner.invoke(app, ["sim", "--duration", "2", "--trace", str(trace), "-q"])
    assert f"shelterbot trace view {trace} --open" in result.output


def test_trace_view_open_without_a_browser_says_so(tmp_path, monkeypatch):
    trace = tmp_path / "run.mcap"
    runner.invoke(app, ["sim", "--duration", "2", "--trace", str(trace), "-q"])
    monkeypatch.setenv("BROWSER", "")
    monkeypatch.setattr("webbrowser._browsers", {}, raising=False)
    monkeypatch.setattr("webbrowser._tryorder", [], raising=False)
    result = runner.invoke(app, ["trace", "view", str(trace), "--open"])
    assert result.exit_code == 0 and "no web browser found" in result.output


@pytest.fixture(scope="module")
def short_trace(tmp_path_factory) -> Path:
    trace = tmp_path_factory.mktemp("short") / "run.mcap"
    assert runner.invoke(app, ["sim", "--duration", "20", "--seed", "3", "--trace", str(trace), "-q"]).exit_code in (
        0,
        1,
    )
    return trace


def test_trace_show_gives_the_clock_keys_of_the_tick_shown(short_trace):
    result = runner.invoke(app, ["trace", "show", str(short_trace), "--tick", "150"])
    rows = {line.split("│")[1].strip(): line.split("│")[2].strip() for line in result.output.splitlines()
            if line.count("│") >= 3}  # fmt: skip
    assert rows["tick"] == "150" and float(rows["round_elapsed_s"]) == pytest.approx(15.0)
    assert float(rows["round_remaining_s"]) == pytest.approx(5.0)  # of a 20 s round


def test_trace_show_with_no_tick_shows_the_last_tick_the_tree_ran(short_trace):
    result = runner.invoke(app, ["trace", "show", str(short_trace)])
    assert "at tick 199 " in result.output and "· running ·" in result.output


def test_trace_stats_piped_is_not_cut_and_names_each_never_ticked_node_with_its_file(short_trace):
    from shelterbot.engine.trace import read_trace

    result = runner.invoke(app, ["trace", "stats", str(short_trace)])
    assert result.exit_code == 0
    names = {n["name"] for n in read_trace(short_trace).trees()[0]["nodes"]}
    longest = max(names, key=len)
    assert len(longest) > 40 and longest in result.output  # one line, not cut or wrapped
    never = result.output.split("never ticked:")[1].strip().splitlines()
    assert never and all(".yaml:" in line for line in never)


def test_trace_export_puts_the_time_clear_of_the_map(short_trace):
    import numpy as np

    from shelterbot.engine.trace import read_trace
    from shelterbot.tools.trace_export import LABEL_BAND_PX, _Streams, draw_frame
    from shelterbot.tools.viewer import view_data

    view = view_data(read_trace(short_trace))
    frame = draw_frame(view, _Streams(view), 0.0, 480)
    black = np.all(frame == 0, axis=2)  # the label's ink (walls and robot are other colours)
    wall = np.all(frame == (56, 50, 38), axis=2)
    assert black[:LABEL_BAND_PX].any() and not black[LABEL_BAND_PX:].any()
    assert wall[LABEL_BAND_PX:].any() and not wall[:LABEL_BAND_PX].any()


def test_skills_shows_each_leafs_whole_description():
    from shelterbot.engine.registry import leaves

    result = runner.invoke(app, ["skills"], terminal_width=400)
    doc = leaves()["ApproachBlock"].__doc__
    paragraph = " ".join(line.strip() for line in doc.strip().split("\n\n")[0].splitlines())
    assert " ".join(result.output.split()).count(paragraph) == 1


def test_calibrate_sonar_refuses_a_fit_of_sonars_not_facing_a_wall(tmp_path):
    profile = tmp_path / "robot.yaml"
    profile.write_text((ROOT / "hal" / "robots" / "rss2015.yaml").read_text())
    before = profile.read_bytes()
    done = subprocess.run(  # the simulated robot at its start, sonars not square to any wall; it never moves
        [*CLI, "calibrate", "sonar", "--profile", str(profile), "--hal", "sim"],
        input="0.3\n0.6\n\n",
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2 and "bad-fit" in done.stderr and "Traceback" not in done.stderr
    assert profile.read_bytes() == before and not list(tmp_path.glob("*.part*"))


def test_a_second_laptop_session_on_the_board_is_not_counted_as_lost_frames():
    from shelterbot.hal import protocol as P

    first, second, dec = P.Encoder(), P.Encoder(), P.Decoder()
    stream = [first.encode(P.Msg.HELLO, P.Hello())] + [first.encode(P.Msg.HEARTBEAT) for _ in range(40)]
    stream += [second.encode(P.Msg.HELLO, P.Hello())] + [second.encode(P.Msg.HEARTBEAT) for _ in range(5)]
    got = dec.feed(b"".join(stream))
    assert len(got) == 47 and dec.stats.lost == 0  # the second run's sequence starts at 0 again
    gap = second.encode(P.Msg.HEARTBEAT)  # a frame of the second session never sent
    assert gap and dec.feed(second.encode(P.Msg.HEARTBEAT)) and dec.stats.lost == 1


def test_the_dot_render_labels_nodes_as_the_mission_names_them(tmp_path):
    import re

    from shelterbot.engine.loader import load_mission
    from shelterbot.tools.render import label

    mission = load_mission(ROOT / "missions" / "primary.yaml")
    out = tmp_path / "tree.dot"
    assert runner.invoke(app, ["render", str(ROOT / "missions" / "primary.yaml"), "-o", str(out)]).exit_code == 0
    text = out.read_text()
    assert text.startswith('digraph "primary"') and "pastafarianism" not in text
    labels = [m.replace('\\"', '"') for m in re.findall(r'label="((?:[^"\\]|\\.)*)"', text)]
    expected = []

    def walk(spec):
        expected.append(label(spec))
        for child in spec.children:
            walk(child)

    walk(mission.tree)
    assert labels == expected  # no py_trees suffixes (log*, sequence*****), no glyph a PNG font lacks
    assert not any(re.search(r"\*+$", t) or "Ⓜ" in t for t in labels)


_KEYWORDS = set(
    "$schema $id $ref $defs $anchor $dynamicRef $dynamicAnchor $vocabulary $comment title description default "
    "examples deprecated readOnly writeOnly type enum const multipleOf maximum exclusiveMaximum minimum "
    "exclusiveMinimum maxLength minLength pattern maxItems minItems uniqueItems maxContains minContains "
    "maxProperties minProperties required dependentRequired properties patternProperties additionalProperties "
    "propertyNames items prefixItems contains unevaluatedItems unevaluatedProperties allOf anyOf oneOf not if "
    "then else dependentSchemas format contentEncoding contentMediaType contentSchema".split()
)


def _unknown_keywords(node, names=False, found=None) -> set:
    """Keys used where a JSON Schema keyword belongs that draft 2020-12 does not define (ajv's strict mode)."""
    found = set() if found is None else found
    if isinstance(node, dict):
        for key, value in node.items():
            if not names and key not in _KEYWORDS:
                found.add(key)
            if not names and key in ("default", "examples", "const", "enum"):
                continue  # values, not schemas
            _unknown_keywords(value, not names and key in ("properties", "$defs", "patternProperties"), found)
    elif isinstance(node, list):
        for value in node:
            _unknown_keywords(value, False, found)
    return found


def test_the_schema_in_an_editor_offers_a_missions_fields_and_titles_each_node_kind(tmp_path):
    import json

    import jsonschema
    import yaml

    out = tmp_path / "mission.schema.json"
    result = runner.invoke(app, ["schema", "-o", str(out), "--modeline"])
    assert result.exit_code == 0 and f"# yaml-language-server: $schema={out.resolve()}" in result.stdout
    schema = json.loads(out.read_text())
    root = schema["$defs"][schema["$ref"].split("/")[-1]]  # what an empty file completes from
    assert {"mission", "tree", "robot", "round", "params", "fallback"} <= set(root["properties"])
    titles = [v["title"] for v in schema["$defs"]["Node"]["oneOf"] if "title" in v]
    assert len(titles) == len(set(titles)) >= 40 and {"sequence", "ApproachBlock", "wait"} <= set(titles)
    assert _unknown_keywords(schema) == set()  # ajv's strict mode compiles it
    include = json.loads(runner.invoke(app, ["schema", "--include"]).stdout)
    assert _unknown_keywords(include) == set()
    shared = yaml.safe_load((ROOT / "missions" / "shared" / "collect.yaml").read_text())
    assert not list(jsonschema.Draft202012Validator(include).iter_errors(shared))
    primary = yaml.safe_load((ROOT / "missions" / "primary.yaml").read_text())
    assert not list(jsonschema.Draft202012Validator(schema).iter_errors(primary))


def test_teleop_on_a_robot_whose_pose_is_not_given_does_not_assume_the_maps_start():
    from shelterbot.hal.profiles import load_profile
    from shelterbot.hal.sim import make_sim_hal
    from shelterbot.maps.io import load_map
    from shelterbot.tools.teleop import Teleop

    arena, _ = load_map(None)
    profile = load_profile("rss2015")
    hal = make_sim_hal(arena, profile, seed=1)
    try:
        unknown = Teleop(hal, profile, arena.prior(), seed=1)
        _pose, cov = unknown.filter.estimate()
        assert unknown.odometry == [0.0, 0.0, 0.0]  # counted from where it stands
        assert cov[0][0] + cov[1][1] > 0.5  # the estimate spread over the map, not a guess at its start
        told = Teleop(hal, profile, arena.prior(), seed=1, start=(2.77, 0.84, 1.0))
        assert told.odometry == [2.77, 0.84, 1.0]
    finally:
        hal.close()


def _in_a_terminal(*args: str) -> tuple[int, str]:
    """Run a shelterbot command with a pseudo-terminal as its stdout and stderr, as a user's shell."""
    import os
    import pty
    import select
    import time

    master, slave = pty.openpty()
    proc = subprocess.Popen([*CLI, *args], stdin=slave, stdout=slave, stderr=slave, close_fds=True)
    os.close(slave)
    out, end = b"", time.monotonic() + 120
    while time.monotonic() < end:
        if select.select([master], [], [], 0.1)[0]:
            try:
                chunk = os.read(master, 65536)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
        elif proc.poll() is not None:
            break
    os.close(master)
    return proc.wait(timeout=30), out.decode(errors="replace")


def test_a_round_in_a_terminal_shows_its_progress_and_json_does_not():
    code, shown = _in_a_terminal("sim", "--duration", "10", "--no-trace", "-q")
    assert code in (0, 1) and "/ 10 s · blocks 0 · towers 0" in shown and "wall left" in shown
    code, shown = _in_a_terminal("sim", "--duration", "10", "--no-trace", "-q", "--json")
    assert code in (0, 1) and "wall left" not in shown and '"outcome"' in shown
