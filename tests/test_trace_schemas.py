"""Traces written through foxglove-sdk: every channel carries a full schema, every message is one
its schema describes, and traces written before the change still read as they did."""

import base64
import json
from pathlib import Path

import jsonschema
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from typer.testing import CliRunner

from helpers import write_json_trace
from shelterbot.engine.trace import read_trace
from shelterbot.tools.cli import app

ROOT = Path(__file__).parent.parent
runner = CliRunner()


@pytest.fixture(scope="module")
def trace(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("schemas") / "run.mcap"
    args = ["sim", "--duration", "12", "--seed", "1", "--trace", str(path), "--quiet"]
    result = runner.invoke(app, args)
    assert result.exit_code in (0, 1), result.output
    return path


@pytest.fixture(scope="module")
def old_trace(trace, tmp_path_factory) -> Path:
    """The same round as the writer before foxglove-sdk wrote it: every channel JSON, the Foxglove
    types as plain values under bare schemas (as read back, which is what that writer wrote)."""
    data = read_trace(trace)
    path = tmp_path_factory.mktemp("old") / "old.mcap"
    return write_json_trace(path, data.messages, data.schemas, data.metadata)


def _raw(path: Path):
    with open(path, "rb") as f:
        yield from make_reader(f).iter_messages()


def test_every_channel_has_a_schema_with_its_fields(trace):
    seen = {}
    for schema, channel, _message in _raw(trace):
        seen[channel.topic] = (schema, channel)
    assert {"/shelterbot/status", "/shelterbot/tree", "/localization/pose", "/sim/scene", "/camera/image"} <= set(seen)
    for topic, (schema, channel) in seen.items():
        if channel.message_encoding == "json":
            body = json.loads(schema.data)
            assert schema.encoding == "jsonschema" and body["title"] == schema.name, topic
            assert body.get("properties"), f"{topic}: {schema.name} lists no fields"
        else:
            assert (schema.encoding, channel.message_encoding) == ("protobuf", "protobuf"), topic
            files = descriptor_pb2.FileDescriptorSet.FromString(schema.data).file
            names = {f"{f.package}.{m.name}": m for f in files for m in f.message_type}
            assert schema.name.startswith("foxglove.") and names[schema.name].field, topic


def test_a_sample_of_every_channel_validates_against_its_schema(trace):
    checked: dict[str, int] = {}
    for schema, channel, message in _raw(trace):
        if channel.message_encoding != "json" or checked.get(channel.topic, 0) >= 20:
            continue
        jsonschema.validate(json.loads(message.data), json.loads(schema.data))
        checked[channel.topic] = checked.get(channel.topic, 0) + 1
    assert {"/shelterbot/status", "/shelterbot/blackboard", "/hal/sonars", "/robot/profile"} <= set(checked)
    data = read_trace(trace)
    pose = data.topic("/localization/pose")[0][1]
    assert pose["frame_id"] == "map" and set(pose["pose"]) == {"position", "orientation"}
    log = data.topic("/log")
    assert all(1 <= m["level"] <= 5 and m["message"] for _, m in log)
    image = data.topic("/camera/image")[0][1]
    assert image["format"] == "jpeg" and base64.b64decode(image["data"])[:2] == b"\xff\xd8"


def test_an_old_trace_reads_as_a_new_one(trace, old_trace):
    old, new = read_trace(old_trace), read_trace(trace)
    assert old.complete and new.complete
    assert old.encodings["/sim/pose"] == "json" and new.encodings["/sim/pose"] == "protobuf"
    for topic in ("/sim/pose", "/localization/pose", "/sim/scene", "/camera/image", "/shelterbot/status"):
        assert old.topic(topic) and new.topic(topic), topic
        assert _shape(old.topic(topic)[0][1]) == _shape(new.topic(topic)[0][1]), topic
    # trace diff reads an old trace beside a new one (whether they agree depends on the missions
    # since; when the writer changed, the same seed agreed at every tick), and an old one with itself
    result = runner.invoke(app, ["trace", "diff", "--behaviour", str(old_trace), str(trace)])
    assert result.exit_code in (0, 1), result.output
    assert "behave the same" in result.output or "diverge at tick" in result.output, result.output
    result = runner.invoke(app, ["trace", "diff", str(old_trace), str(old_trace)])
    assert result.exit_code == 0 and "agree at every tick" in result.output, result.output


@pytest.mark.parametrize("command", [["trace", "stats"], ["trace", "view", "-o", "{tmp}/page.html"], ["replay"]])
def test_the_trace_tools_read_an_old_trace(tmp_path, old_trace, command):
    args = [part.replace("{tmp}", str(tmp_path)) for part in command]
    at = 2 if args[0] == "trace" else 1
    result = runner.invoke(app, [*args[:at], str(old_trace), *args[at:]])
    if args[0] == "replay":  # open loop on JPEG frames a second apart: it parts from the recording, and says where
        assert result.exit_code == 1 and "the replay diverges at tick" in result.output, result.output
        assert "each line: the recording against the replay" in result.output
    else:
        assert result.exit_code == 0, result.output


def _shape(value):
    if isinstance(value, dict):
        return {k: _shape(v) for k, v in value.items() if k not in ("status", "ticked")}
    if isinstance(value, list):
        return [_shape(value[0])] if value else []
    return type(value).__name__


def test_the_shipped_foxglove_layout_shows_channels_a_round_writes(trace):
    from shelterbot.tools.foxglove_layout import layout_json

    shipped = (ROOT / "docs" / "foxglove-layout.json").read_text()
    assert shipped == layout_json(), "docs/foxglove-layout.json is stale: run `shelterbot trace layout -o` it"
    named = set()

    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ("imageTopic", "topicToRender"):
                    named.add(value)
                elif key == "topics":
                    named.update(value)
                elif key == "value" and isinstance(value, str) and value.startswith("/"):
                    named.add(value.split(".")[0])
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(json.loads(shipped))
    written = set(read_trace(trace).messages)
    assert {"/sim/scene", "/camera/image", "/sim/localization_error", "/log"} <= named
    assert named <= written, f"the layout names channels a round does not write: {named - written}"
