"""The bundled missions end to end in the simulator."""

from pathlib import Path

from typer.testing import CliRunner

from shelterbot.engine.loader import load_mission
from shelterbot.tools.cli import app

ROOT = Path(__file__).parent.parent


def test_every_bundled_mission_validates():
    for path in [ROOT / "missions" / "primary.yaml", *sorted((ROOT / "missions" / "examples").glob("*.yaml"))]:
        load_mission(path)


def test_the_primary_mission_collects_blocks_and_releases_them_standing(tmp_path):
    """The README's main command: the primary mission, the bundled arena, one 10-minute round. It
    explores, collects and releases what it holds near the site; a six-block tower within 0.3 m on
    every arena is issue 6's target, not yet reached on every seed."""
    import json

    result = CliRunner().invoke(app, ["run", "--json", "-q", "--trace", str(tmp_path / "primary.mcap")])
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert result.exit_code in (0, 1), result.output
    assert summary["outcome"] == "round_end"  # it keeps collecting all round, as the document does
    assert summary["blocks_collected"] >= 3
    assert summary["towers"] and max(t["blocks"] for t in summary["towers"]) >= 3
    assert min(t["distance_to_site_m"] for t in summary["towers"]) < 0.6
    assert summary["success"] == any(t["blocks"] >= 6 and t["distance_to_site_m"] <= 0.3 for t in summary["towers"])
