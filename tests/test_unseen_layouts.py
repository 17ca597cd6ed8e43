"""Arenas unlike the classic generator's: in an S-shaped corridor the primary's exploration reaches
every leg of the S (it must not spend the round round its start)."""

import subprocess
import sys

import pytest

from shelterbot.engine.trace import read_trace
from shelterbot.maps.arena_yaml import save_arena_yaml
from shelterbot.maps.families import generate


@pytest.mark.parametrize("seed", [77])  # 77: before the fix the robot never left the first two legs
def test_exploration_reaches_every_leg_of_an_s_corridor(tmp_path, seed):
    arena = generate("s-corridor", seed)
    walls = sorted(arena.obstacles, key=lambda p: min(x for x, _ in p))[-2:]  # the two long walls, by x
    x1, x2 = (sum(x for x, _ in wall) / len(wall) for wall in walls)
    path = tmp_path / "s.yaml"
    save_arena_yaml(arena, path)
    trace = tmp_path / "s.mcap"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "shelterbot.tools.cli",
            "sim",
            "--map",
            str(path),
            "--seed",
            "1",
            "--duration",
            "300",
            "--trace",
            str(trace),
            "-q",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode in (0, 1), done.stderr
    xs = [m["pose"]["position"]["x"] for _t, m in read_trace(trace).topic("/sim/pose")]
    legs = {
        "before the first wall": min(xs) < x1 - 0.2,
        "between": any(x1 + 0.2 < x < x2 - 0.2 for x in xs),
        "past the second wall": max(xs) > x2 + 0.2,
    }
    assert all(legs.values()), (legs, x1, x2, min(xs), max(xs))
