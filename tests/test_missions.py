"""The bundled missions end to end in the simulator."""

from pathlib import Path

from typer.testing import CliRunner

from shelterbot.engine.loader import load_mission
from shelterbot.engine.trace import read_trace
from shelterbot.tools.cli import app

ROOT = Path(__file__).parent.parent


def test_every_bundled_mission_validates():
    missions = sorted((ROOT / "missions").glob("*.yaml"))
    assert {p.stem for p in missions} == {"primary", "fallback", "drive_over"}
    for path in [*missions, *sorted((ROOT / "missions" / "examples").glob("*.yaml"))]:
        load_mission(path)


def test_the_primary_mission_explores_and_collects_for_a_whole_round(tmp_path):
    """The README's main command: the primary mission, the bundled arena, one 10-minute round. It
    explores, collects and releases what it holds near the site; a six-block tower within 0.3 m on
    every arena is issue 6's target, not yet reached on every seed."""
    import json

    result = CliRunner().invoke(app, ["sim", "--json", "-q", "--trace", str(tmp_path / "primary.mcap")])
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert result.exit_code in (0, 1), result.output
    assert summary["outcome"] == "round_end"  # it keeps collecting all round, as the document does
    assert summary["blocks_collected"] >= 3
    assert summary["success"] == any(t["blocks"] >= 6 and t["distance_to_site_m"] <= 0.3 for t in summary["towers"])
    # the log counts every block stored, the sixth too (it hands over to construction mid-stow)
    counts, expected = [], 1
    for _, m in read_trace(tmp_path / "primary.mcap").topic("/log"):
        if m["message"].startswith("tower"):
            expected = 1
        elif "block(s) stored" in m["message"]:
            counts.append(int(m["message"].split()[0]))
            assert counts[-1] == expected, counts
            expected += 1
    assert len(counts) == summary["blocks_collected"]


CONSTRUCT = """
mission: construct
round: {duration_s: DURATION, deploy_before_end_s: 0}
include: [shared/collect.yaml]
blackboard:
  pose_cov: {type: list}
  lost: {type: bool}
  localization_lost_s: {type: float}
  unmapped_obstacle: {type: bool}
tree:
  parallel:
    policy: selected
    selected: [build]
    children:
      - repeat: {child: {Localize: {particles: 600}}}
      - repeat: {child: {selector: {children: [DetectBlocks, succeed]}}}  # the camera, remembering blocks
      - sequence:
          name: build
          children:
            - set: {blocks_stored: 6, column_counts: [3, 3]}
            - wait: 2.0
            - subtree: shelter construction
"""


CAMERA_OF_ITS_OWN = (
    "      - repeat: {child: {selector: {children: [DetectBlocks, succeed]}}}  # the camera, remembering blocks\n"
)


def _construct(tmp_path, blocks: list, duration_s: float, camera: bool = True, engine_out: list | None = None):
    """The shared construction subtree from the bundled arena's start with a full hopper, and the
    loose `blocks` placed: the run's result and the towers standing at its end. Without `camera`
    the mission has no camera branch of its own, as the primary's construct task has none."""
    import shutil

    from shelterbot.engine.runner import Engine
    from shelterbot.hal.sim import make_sim_hal
    from shelterbot.maps.io import load_map
    from shelterbot.sim.scoring import score

    shutil.copytree(ROOT / "missions" / "shared", tmp_path / "shared")
    mission = tmp_path / "construct.yaml"
    text = CONSTRUCT if camera else CONSTRUCT.replace(CAMERA_OF_ITS_OWN, "")
    mission.write_text(text.replace("DURATION", f"{duration_s:g}"))
    arena, _ = load_map()
    arena = arena.model_copy(update={"blocks": blocks})
    loaded = load_mission(mission)
    hal = make_sim_hal(arena, loaded.robot, 0)
    hal.world.hopper.columns = [["red", "green", "blue"], ["yellow", "orange", "red"]]
    engine = Engine(loaded, hal, None, seed=0, prior_map=arena.prior())
    result = engine.run()
    if engine_out is not None:
        engine_out.append(engine)
    return result, score(hal.world).towers


def test_shelter_construction_leaves_a_standing_tower_at_the_site(tmp_path):
    """The shared construction subtree, from the start pose with a full hopper: drive to the site,
    release, drive on; a 3x2 tower stands within 0.3 m of the site."""
    result, towers = _construct(tmp_path, [], 120)
    assert result.outcome == "success", result
    assert [(t.blocks, t.columns) for t in towers] == [(6, 2)]
    assert towers[0].distance_to_site_m <= 0.3


def test_a_block_lying_where_the_release_would_stop_is_kept_clear_of(tmp_path):
    """Loose blocks the robot has seen round the site (one where the nearest stop would put the
    base, one in its drive-out): it stops where none is under the base, the hopper or the way out,
    and the tower stands (it used to push the block under the base and bump into it, release after
    release failing)."""
    from shelterbot.maps.io import load_map
    from shelterbot.maps.model import Block

    site = load_map()[0].sites[0]
    loose = [Block(x=site.x - 0.24, y=site.y + 0.02, colour="red"), Block(x=site.x - 0.55, y=site.y, colour="blue")]
    result, towers = _construct(tmp_path, loose, 150)
    assert result.outcome == "success", result
    assert [(t.blocks, t.columns) for t in towers] == [(6, 2)]
    assert towers[0].distance_to_site_m <= 0.3


def test_blocks_seen_on_the_way_to_the_site_are_remembered(tmp_path):
    """With a full hopper, the drive to the site looks out for loose blocks, so that a replan after
    a bump goes round the one it met. It did not look (the construct task has no camera of its own),
    and with six stored the primary pushed one block ahead of it for 330 s (s-corridor arena 1001)."""
    import math

    from shelterbot.maps.model import Block

    beside_the_way = [(3.0, 0.6), (2.6, 1.05), (2.9, 1.15)]
    engines: list = []
    blocks = [Block(x=x, y=y, colour="blue") for x, y in beside_the_way]
    result, towers = _construct(tmp_path, blocks, 150, camera=False, engine_out=engines)
    assert result.outcome == "success", result
    assert [(t.blocks, t.columns) for t in towers] == [(6, 2)]
    memory = engines[0].ctx.world.blocks
    remembered = [(b.x, b.y) for b in memory.blocks] if memory is not None else []
    for x, y in beside_the_way:
        assert any(math.dist((x, y), seen) < 0.1 for seen in remembered), ((x, y), remembered)


def test_sim_prints_the_summary_the_batch_tools_read():
    import json
    import time

    start = time.perf_counter()
    result = CliRunner().invoke(
        app, ["sim", "--duration", "3", "--realtime", "--no-trace", "--json", "-q", "--seed", "4"]
    )
    assert time.perf_counter() - start >= 2.5  # paced to the wall clock
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert result.exit_code == 1  # no tower in three seconds
    assert {
        "success",
        "blocks_collected",
        "towers",
        "time_s",
        "fallback_switch_s",
        "localization_rmse_m",
        "seed",
        "map",
        "mission",
    } <= set(summary)
    assert summary["seed"] == 4 and summary["time_s"] == 3.0 and summary["localization_rmse_m"] < 0.05
    bad = CliRunner().invoke(app, ["sim", "--faults", "sonar_dropuot=0.2"])
    assert bad.exit_code == 2 and "did you mean 'sonar_dropout'" in bad.stderr


def test_the_fallback_mission_follows_walls_without_errors(tmp_path):
    from shelterbot.engine.runner import Engine
    from shelterbot.engine.trace import Trace, read_trace
    from shelterbot.hal.sim import make_sim_hal
    from shelterbot.maps.io import load_map

    mission = load_mission(ROOT / "missions" / "fallback.yaml")
    arena, _ = load_map()
    hal = make_sim_hal(arena.model_copy(update={"blocks": []}), mission.robot, 0)
    engine = Engine(mission, hal, Trace(tmp_path / "fallback.mcap"), seed=0, prior_map=arena.prior(), duration_s=60)
    assert engine.run().outcome == "round_end"
    trace = read_trace(tmp_path / "fallback.mcap")
    states = {
        m["values"]["wall_state"] for _, m in trace.topic("/shelterbot/blackboard") if "wall_state" in m["values"]
    }
    assert "align with wall" in states
    assert not [m for _, m in trace.topic("/log") if m["level"] >= 4]  # no leaf raised


def sim_json(*args: str, trace: Path | None = None) -> dict:
    """`shelterbot sim ... --json` in a fresh process, as a user runs it (traced to `trace` if given)."""
    import json
    import subprocess
    import sys

    tracing = ["--trace", str(trace)] if trace is not None else ["--no-trace"]
    done = subprocess.run(
        [sys.executable, "-m", "shelterbot.tools.cli", "sim", *args, "--json", "-q", *tracing],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode in (0, 1), done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_kidnapped_the_primary_finds_itself_again_and_builds_its_tower():
    """Kidnapped a minute in, the primary's filter raises a doubt, its global check finds the robot
    again, and the primary builds its tower without the fallback, in two of three seeds (a robot
    kidnapped while it collects a block can move too little for the check to decide in time)."""
    found = 0
    for seed in ("1", "2", "3"):
        summary = sim_json("--faults", "kidnap_at_s=60", "--seed", seed)
        found += summary["final_mission"] == "primary" and summary["fallback_switch_s"] is None and summary["success"]
        if found == 2:
            break
    assert found == 2


def test_with_localization_sabotaged_the_primary_switches_to_the_fallback_which_finds_itself_and_builds(tmp_path):
    """The same kidnap with the primary's global check turned off: its filter is lost; after 15 s lost
    the engine switches to the fallback, which starts again from a global reset with its own settings
    (its global check on), re-localizes and goes on to collect. Most such rounds switch, not all (a
    kidnap can land the robot where its filter still tracks it: seeds 1-8 switched in 7, and 6 of
    those built), and a tower at the site follows in most that do: asked of seeds 2, 3, 6 in turn,
    at most one may keep the primary, and one that switched must build."""
    import shutil
    import statistics

    shutil.copytree(ROOT / "missions", tmp_path / "missions")
    primary = tmp_path / "missions" / "primary.yaml"
    text = primary.read_text()
    leaf = "- Localize: {particles: 800}"
    assert leaf in text
    primary.write_text(text.replace(leaf, "- Localize: {particles: 800, global_check: false}"))
    built, kept = [], []
    for seed in ("2", "3", "6"):
        trace = tmp_path / f"seed{seed}.mcap"
        summary = sim_json(str(primary), "--faults", "kidnap_at_s=60", "--seed", seed, trace=trace)
        if summary["final_mission"] == "primary":
            kept.append(seed)
            assert len(kept) <= 1, kept
            continue
        assert summary["final_mission"] == "fallback"
        # lost at 60 s, and 15 s of it; judged lost once the fit has degraded: 75-285 s by seed and host
        # (a wrong pose can fit a maze for minutes; rounds differ across CPUs, most likely in numpy's
        # SIMD transcendental functions), leaving the fallback at least its last 200 s
        switch = summary["fallback_switch_s"]
        assert 75 <= switch <= 400
        errors = [(t, m["error_m"]) for t, m in read_trace(trace).topic("/sim/localization_error") if t > switch]
        found = [t for t, e in errors if e < 0.05]
        # found again after the reset: within a minute on one host, 255 s on another (seed 2, both at 90f9f58)
        assert found and found[0] - switch <= 300
        assert statistics.median(e for t, e in errors if t >= found[0]) < 0.05  # and kept
        built.append(any(t["blocks"] >= 3 and t["distance_to_site_m"] <= 0.3 for t in summary["towers"]))
        if built[-1]:
            break
    assert any(built), built


def test_the_drive_over_robot_parks_once_its_wall_is_laid(tmp_path):
    """After the wall of six the drive-over robot stands still: collecting on beside it, it drove
    into its own wall (shoved 0.45 m off the site in one round, a block knocked out of line in another)."""
    import math

    from shelterbot.maps.arena_yaml import save_arena_yaml
    from shelterbot.maps.families import generate

    arena = tmp_path / "pillars41.yaml"
    save_arena_yaml(generate("pillars", 41), arena)
    trace = tmp_path / "wall.mcap"
    summary = sim_json(str(ROOT / "missions" / "drive_over.yaml"), "--map", str(arena), "--seed", "41", trace=trace)
    assert summary["success"]  # a wall of six within 0.3 m of the site when the round ends
    data = read_trace(trace)
    laid = [t for t, m in data.topic("/log") if m["message"].startswith("wall 1 laid")]
    assert laid and laid[0] < 500
    after = [m["pose"]["position"] for t, m in data.topic("/sim/pose") if t > laid[0] + 1]
    assert max(math.dist((p["x"], p["y"]), (after[0]["x"], after[0]["y"])) for p in after) < 0.05


def test_the_two_towers_example_builds_two_towers_side_by_side():
    """The authoring guide's example: two towers released at the site, the second beside the first,
    their columns in a line (the scoring counts adjacent columns as one tower)."""
    import math

    # A round repeats bit for bit on one machine, not across CPUs (most likely numpy's SIMD sin, cos and
    # exp, which take other paths with and without AVX-512): seed 2 builds both towers on one host and
    # collects 3 blocks on another, where seed 1 builds both. The example must build them in one of the two.
    for seed in ("2", "1"):
        summary = sim_json(str(ROOT / "missions" / "examples" / "two_towers.yaml"), "--seed", seed)
        at_site = [t for t in summary["towers"] if t["distance_to_site_m"] <= 0.3]
        if sum(t["columns"] for t in at_site) >= 3:
            break
    assert sum(t["columns"] for t in at_site) >= 3  # one release leaves at most two columns: two releases
    if len(at_site) == 2:  # not touching (the scoring would have merged them), but side by side
        a, b = at_site
        assert math.hypot(a["x"] - b["x"], a["y"] - b["y"]) <= 0.25


def test_the_primary_switches_to_the_fallback_when_lost_for_long():
    mission = load_mission(ROOT / "missions" / "primary.yaml")
    assert mission.fallback is not None and mission.fallback.mission.name == "fallback"
    assert mission.fallback.when({"localization_lost_s": 16.0}) and not mission.fallback.when(
        {"localization_lost_s": 3.0}
    )


def test_batch_runs_missions_over_arenas_and_maps_and_writes_csv_json_and_a_plot(tmp_path):
    import csv
    import json

    from shelterbot.maps.io import bundled_arena_path

    out = tmp_path / "results"
    args = ["batch", "--missions", "primary,drive_over", "--arenas", "1", "--seed", "7", "--duration", "20"]
    result = CliRunner().invoke(app, [*args, "--maps", str(bundled_arena_path()), "--workers", "2", "-o", str(out)])
    assert result.exit_code == 0, result.output
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert sorted((r["mission"], r["map"]) for r in rows) == [
        ("drive_over", str(bundled_arena_path())),
        ("drive_over", "generated:7"),
        ("primary", str(bundled_arena_path())),
        ("primary", "generated:7"),
    ]
    assert all(r["time_s"] == "20.0" and r["error"] == "none" for r in rows)  # a string column, never empty
    data = json.loads((out / "runs.json").read_text())
    assert data["missions"]["primary"]["runs"] == 2 and len(data["runs"]) == 4
    assert (out / "summary.png").read_bytes()[:4] == b"\x89PNG"
    assert "primary" in result.stdout and "drive_over" in result.stdout  # the results table


def test_batch_sends_the_same_runs_to_a_dask_cluster(tmp_path):
    import json

    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        args = ["batch", "--missions", "primary", "--arenas", "2", "--seed", "3", "--duration", "15"]
        result = CliRunner().invoke(app, [*args, "--dask", cluster.scheduler_address, "-o", str(tmp_path)])
    assert result.exit_code == 0, result.output
    data = json.loads((tmp_path / "runs.json").read_text())
    assert sorted(r["map"] for r in data["runs"]) == ["generated:3", "generated:4"]
    assert data["workers"].startswith("dask ")


def test_batch_rejects_a_bad_mission_before_running_anything(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("mission: bad\ntree: {Nope: {}}\n")
    result = CliRunner().invoke(app, ["batch", "--missions", str(bad), "--arenas", "1", "-o", str(tmp_path / "r")])
    assert result.exit_code == 2 and "bad.yaml:2" in result.stderr
    assert not (tmp_path / "r").exists()
