"""The malformed-mission corpus: each file under missions/bad/ lists, in `# expect:` comments, the
exact file:line:col and kind of every error the loader must report for it, and no others."""

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from shelterbot.common.errors import UserError
from shelterbot.engine.loader import load_mission
from shelterbot.tools.cli import app

BAD = Path(__file__).parent / "missions" / "bad"
CASES = sorted(BAD.glob("*.yaml"))
EXPECT = re.compile(r"^# expect: (?:(?P<file>[^\s:]+):)?(?P<line>\d+):(?P<col>\d+) (?P<kind>[a-z-]+)$", re.M)


def expected(path: Path) -> list[tuple[str, int, int, str]]:
    out = []
    for m in EXPECT.finditer(path.read_text()):
        file = str(path.parent / m["file"]) if m["file"] else str(path)
        out.append((file, int(m["line"]), int(m["col"]), m["kind"]))
    return out


def test_corpus_is_large_enough():
    assert len(CASES) >= 30


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
def test_malformed_mission_is_rejected_at_the_right_place(path):
    want = expected(path)
    assert want, f"{path.name} has no '# expect:' line"
    with pytest.raises(UserError) as info:
        load_mission(path)
    got = [(d.location.file, d.location.line, d.location.col, d.kind) for d in info.value.diagnostics]
    assert sorted(got) == sorted(want)
    for d in info.value.diagnostics:
        assert d.message
        assert d.format().startswith(f"{d.location.file}:{d.location.line}:{d.location.col}: error: ")


def test_misspelt_names_get_a_did_you_mean():
    with pytest.raises(UserError) as info:
        load_mission(BAD / "unknown_leaf.yaml")
    assert info.value.diagnostics[0].hint == "did you mean 'ToyCount'?"


def test_validate_command_reports_in_compiler_style_and_exits_1():
    result = CliRunner().invoke(app, ["validate", str(BAD / "leaf_unknown_arg.yaml")])
    assert result.exit_code == 1
    assert f"{BAD / 'leaf_unknown_arg.yaml'}:5:5: error: leaf 'wait' has no argument 'secs'" in result.stdout


def test_validate_json_output_lists_every_error():
    result = CliRunner().invoke(app, ["validate", "--format", "json", str(BAD / "many_errors.yaml")])
    assert result.exit_code == 1
    data = json.loads(result.stdout)
    assert data["valid"] is False
    kinds = [d["kind"] for d in data["files"][0]["diagnostics"]]
    assert kinds == ["bad-value", "bad-value", "unknown-node", "bad-expression", "key-type"]
    first = data["files"][0]["diagnostics"][0]
    assert (first["line"], first["col"]) == (2, 21)


def test_validate_exits_2_on_usage_errors():
    assert CliRunner().invoke(app, ["validate"]).exit_code == 2
    assert CliRunner().invoke(app, ["validate", "--format", "xml", "x.yaml"]).exit_code == 2


def test_robot_option_checks_capabilities(tmp_path):
    mission = tmp_path / "grasp.yaml"
    mission.write_text("mission: grasp\ntree:\n  ToyGrasp: {force: 1}\n")
    assert CliRunner().invoke(app, ["validate", str(mission)]).exit_code == 0
    result = CliRunner().invoke(app, ["validate", "--robot", "drive_over", str(mission)])
    assert result.exit_code == 1
    assert "needs arm, gripper" in result.stdout


def test_a_missing_file_is_one_clear_error(tmp_path):
    with pytest.raises(UserError) as info:
        load_mission(tmp_path / "nope.yaml")
    assert [d.kind for d in info.value.diagnostics] == ["file"]


def test_oversized_file_is_refused_quickly(tmp_path):
    import time

    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:
        f.seek(1024**3 - 1)  # a sparse 1 GB file
        f.write(b"\0")
    start = time.perf_counter()
    with pytest.raises(UserError) as info:
        load_mission(big)
    assert time.perf_counter() - start < 0.5
    assert info.value.diagnostics[0].kind == "too-large"


def test_billion_laughs_is_refused(tmp_path):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    lines += ["mission: laughs", "tree: succeed"]
    path = tmp_path / "laughs.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(UserError) as info:
        load_mission(path)
    assert "too-large" in [d.kind for d in info.value.diagnostics]


def test_a_mistake_inside_a_recovery_is_reported_where_it_was_written(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(
        "mission: m\ntree:\n  recovery:\n    retries: 2\n"
        "    child: {condition: nosuch}\n    recover: {Nosuchleaf: {}}\n"
    )
    with pytest.raises(UserError) as info:
        load_mission(path)
    where = {(d.location.line, d.kind) for d in info.value.diagnostics}
    assert (5, "bad-expression") in where and (6, "unknown-node") in where
