"""The `skills`, `schema`, `render` and `trace info` commands, as a user runs them."""

import json
import shutil
from pathlib import Path

import jsonschema
import pytest
import yaml
from typer.testing import CliRunner

from shelterbot.tools.cli import app

ROOT = Path(__file__).parent.parent
GOOD = Path(__file__).parent / "missions" / "good"
PATROL = ROOT / "missions" / "examples" / "patrol.yaml"
runner = CliRunner()


def test_skills_lists_arguments_units_keys_and_capabilities():
    result = runner.invoke(app, ["skills", "--format", "json"])
    assert result.exit_code == 0
    skills = {s["name"]: s for s in json.loads(result.stdout)}
    wait = skills["wait"]
    assert wait["args"][0] == {
        "name": "seconds",
        "type": "float",
        "default": None,
        "required": True,
        "unit": "s",
        "description": "how long to wait",
        "range": {"ge": 0},
    }
    assert skills["ToyGrasp"]["capabilities"] == ["arm", "gripper"]
    assert skills["ToyCount"]["writes"] == {"count": "int"}
    assert "Adds `step`" in skills["ToyCount"]["doc"]
    text = runner.invoke(app, ["skills"])
    assert text.exit_code == 0 and "seconds" in text.stdout and "needs arm, gripper" in text.stdout


def test_schema_is_valid_2020_12_and_checks_missions(tmp_path):
    out = tmp_path / "schema.json"
    assert runner.invoke(app, ["schema", "-o", str(out)]).exit_code == 0
    schema = json.loads(out.read_text())
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    for path in [PATROL, *GOOD.glob("*.yaml")]:
        errors = list(validator.iter_errors(yaml.safe_load(path.read_text())))
        assert not errors, f"{path.name}: {errors[0].message}"
    bad = yaml.safe_load(PATROL.read_text())
    bad["tree"]["sequence"]["children"].append({"wiat": 1})
    assert list(validator.iter_errors(bad))


def test_render_text_shows_the_tree():
    result = runner.invoke(app, ["render", str(PATROL)])
    assert result.exit_code == 0
    assert 'sequence "patrol" (reactive)' in result.stdout
    assert "timeout (30 s)" in result.stdout
    assert "└── " in result.stdout


def test_render_dot(tmp_path):
    out = tmp_path / "tree.dot"
    assert runner.invoke(app, ["render", str(PATROL), "-o", str(out)]).exit_code == 0
    text = out.read_text()
    assert text.startswith("digraph") and "visit checkpoint" in text


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz is not installed")
@pytest.mark.parametrize("ext,magic", [(".svg", b"<?xml"), (".png", b"\x89PNG")])
def test_render_svg_and_png(tmp_path, ext, magic):
    out = tmp_path / f"tree{ext}"
    result = runner.invoke(app, ["render", str(PATROL), "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes().startswith(magic)


def test_render_rejects_an_unknown_format(tmp_path):
    result = runner.invoke(app, ["render", str(PATROL), "-o", str(tmp_path / "tree.bmp")])
    assert result.exit_code == 2
    assert "cannot render to '.bmp'" in result.stderr


def test_run_the_bundled_example_and_read_its_trace(tmp_path):
    trace = tmp_path / "patrol.mcap"
    result = runner.invoke(app, ["run", str(PATROL), "--hal", "clock", "--trace", str(trace), "--json", "-q"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["success"] is True and summary["final_mission"] == "patrol"
    info = runner.invoke(app, ["trace", "info", str(trace)])
    assert info.exit_code == 0 and "/shelterbot/status" in info.stdout


def test_run_with_set_override_and_mission_option(tmp_path):
    result = runner.invoke(app, ["run", "--mission", str(PATROL), "--set", "laps=30", "--no-trace", "--json", "-q"])
    assert result.exit_code == 1  # 30 laps do not fit in the round: deploy time ends it
    assert json.loads(result.stdout.strip().splitlines()[-1])["outcome"] == "failure"


def test_run_rejects_bad_input_with_exit_2():
    result = runner.invoke(app, ["run", str(PATROL), "--set", "laps=zero", "--no-trace"])
    assert result.exit_code == 2
    assert "--set laps: expected int, got 'zero'" in result.stderr


def test_a_mission_whose_leaves_need_devices_the_hal_lacks_is_refused_before_it_starts(tmp_path):
    trace = tmp_path / "refused.mcap"
    result = runner.invoke(app, ["run", "--hal", "clock", "--trace", str(trace)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if "error:" in line]
    assert len(lines) == 1 and "[missing-device]" in lines[0] and "primary.yaml:" in lines[0]
    assert "drive" in lines[0] and "camera" in lines[0] and "Traceback" not in result.output
    assert not trace.exists()  # nothing ran


def test_a_serial_run_without_a_camera_is_told_to_give_one():
    from shelterbot.common.errors import UserError
    from shelterbot.engine.device_check import check_devices
    from shelterbot.engine.loader import load_mission

    mission = load_mission(ROOT / "missions" / "primary.yaml")
    board = {"drive", "encoders", "sonars", "bumpers", "arm", "hopper"}
    with pytest.raises(UserError) as refused:
        check_devices(mission, board, "serial:/dev/ttyACM0")
    text = str(refused.value)
    assert "needs the camera device" in text and "--camera" in text
    check_devices(mission, board | {"camera"}, "serial:/dev/ttyACM0")  # a full board is accepted


def test_a_call_builds_only_the_command_it_names():
    """typer builds every command's parser on each call: the entry point narrows the app to the
    command (or the group and its command) that the call names, runs it as before, and keeps every
    command for a name it does not know (click's own error) and for the bare app (the full help)."""
    import typer

    from shelterbot.tools.cli import _app_for

    argv = ["validate", str(PATROL)]
    assert list(typer.main.get_command(_app_for(argv, app)).commands) == ["validate"]
    assert runner.invoke(_app_for(argv, app), argv).exit_code == 0
    nested = typer.main.get_command(_app_for(["trace", "info", "run.mcap"], app))
    assert list(nested.commands) == ["trace"] and list(nested.commands["trace"].commands) == ["info"]
    everything = set(typer.main.get_command(app).commands)
    assert len(everything) > 10 and "validate" in everything and "trace" in everything
    assert set(typer.main.get_command(_app_for(["nosuch"], app)).commands) == everything
    assert set(typer.main.get_command(_app_for(["--help"], app)).commands) == everything
    assert set(typer.main.get_command(app).commands) == everything  # the app itself is left whole
