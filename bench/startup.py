"""Start-up: wall time of `shelterbot --help` and `shelterbot validate missions/primary.yaml`, each a
fresh process, against the bare interpreter (`python -c pass`) as the baseline, measured in the same
run with the three interleaved (the machine is shared: each figure is the median of its runs).

The commands run as a user's Python runs them, writing and reusing bytecode caches: with
PYTHONDONTWRITEBYTECODE set (as in some shells and containers) every start compiles shelterbot's
sources again, 60-100 ms more here. Targets (issue 25): `--help` at most 0.3 s, `validate` at most
0.6 s. The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMANDS = {
    "bare_interpreter": ["-c", "pass"],
    "help": ["-m", "shelterbot.tools.cli", "--help"],
    "validate": ["-m", "shelterbot.tools.cli", "validate", str(ROOT / "missions" / "primary.yaml")],
}
TARGETS = {"help": 0.3, "validate": 0.6}
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall_s(args: list[str]) -> float:
    start = time.perf_counter()
    done = subprocess.run([sys.executable, *args], capture_output=True, env=ENV)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed: {done.stderr.decode()[-500:]}")
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="7 runs of each (31 without)")
    opts = parser.parse_args()
    runs = 7 if opts.quick else 31
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    wall_s(COMMANDS["validate"])  # a first run writes the bytecode caches (validate imports what --help does)
    for _ in range(runs):
        for name, args in COMMANDS.items():
            times[name].append(wall_s(args))
    figures: dict = {"runs": runs, "bytecode_caches": True}
    bare = statistics.median(times["bare_interpreter"])
    figures["bare_interpreter_s"] = round(bare, 3)
    for name, target in TARGETS.items():
        median = statistics.median(times[name])
        figures[name] = {
            "median_s": round(median, 3),
            "best_s": round(min(times[name]), 3),
            "target_s": target,
            "ratio_to_bare_interpreter": round(median / bare, 2),
        }
        print(f"{name:9s} {median:.3f} s median, {min(times[name]):.3f} s best (target {target} s); bare {bare:.3f} s")
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
