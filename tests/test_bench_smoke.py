"""The benchmarks still run and end with their JSON line (figures are read, never asserted)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent


def quick_figures(bench: str, timeout: int = 300) -> dict:
    """Run bench/BENCH.py --quick and return the JSON object its last line prints."""
    done = subprocess.run(
        [sys.executable, str(ROOT / "bench" / f"{bench}.py"), "--quick"],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_engine_bench_quick_prints_its_figures():
    figures = quick_figures("engine", timeout=300)
    assert {"tick_ratio_no_trace", "tick_ratio_full_trace", "load_validate_ms"} <= set(figures)
    assert 90 <= figures["tree_nodes"] <= 110 and figures["big_mission_nodes"] >= 500


def test_sim_bench_quick_prints_its_figures():
    figures = quick_figures("sim", timeout=300)
    assert {"rtf_with_camera_and_sonars", "grid_rays_per_s", "grid_median_error_m"} <= set(figures)
    assert figures["grid_median_error_m"] < 0.02


def test_mission_bench_quick_prints_its_figures():
    figures = quick_figures("mission", timeout=600)
    for mission in ("primary", "fallback"):
        assert {"generated_success_rate", "real_time_factor", "median_oracle_ratio"} <= set(figures[mission])


@pytest.mark.skipif(not Path("/usr/bin/chromium").exists(), reason="Debian's chromium is needed")
def test_viewer_bench_quick_prints_its_figures():
    figures = quick_figures("viewer", timeout=300)
    assert {"open_s", "html_mb", "open_ratio_to_baseline"} <= set(figures)
    assert figures["html_mb"] > 0.1


def test_fault_matrix_bench_quick_prints_its_figures():
    figures = quick_figures("faults", timeout=600)
    assert set(figures["faults"]) >= {"none", "kidnap at 300 s", "extra wall in a corridor"}
    assert all(cell["errors"] == 0 for row in figures["faults"].values() for cell in row.values())


def test_soak_bench_quick_prints_its_figures():
    figures = quick_figures("soak", timeout=600)
    assert figures["rounds"] == 5 and figures["rss_after_first_mb"] > 0


def test_live_bench_quick_prints_its_figures():
    figures = quick_figures("live", timeout=300)
    assert {"latency_median_ms", "live_cost_ratio", "reload_median_ms"} <= set(figures)
    assert figures["received"] > 0 and figures["reloads"] == figures["edits"]
