"""Smoke run of the benchmark suite (``benchmarks/run_all.py --smoke``): structure, not speed.

No timing assertion (CI machines vary); every reported number must be finite and positive and
every part must be present, in the printed table and in the JSON file.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

RUN_ALL = Path(__file__).resolve().parents[1] / "benchmarks" / "run_all.py"

#: part -> keys that must hold finite, positive numbers.
POSITIVE = {
    "plant": [
        "plant_steps_per_s",
        "bare_steps_per_s",
        "plant_realtime_factor",
        "bare_realtime_factor",
        "ratio_plant_over_bare",
    ],
    "closed_loop": ["duration_s", "timestep_s", "bare_realtime_factor"],
    "design": ["median_ms", "min_ms", "stability_radius", "spectral_radius"],
    "recording": ["sim_s", "record_s", "record_ratio", "record_every_sample_ratio", "rrd_bytes"],
    "sweep": ["serial_wall_s", "parallel_wall_s", "speedup", "ideal_speedup", "workers"],
    "timestep": ["duration_s", "reference_step_s"],
    "meta": ["wall_s"],
}
CONTROLLERS = ("direct-lqr", "nonlinear-thruster", "split-zoh")


def _positive(value) -> bool:
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and value > 0
    )


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "results.json"
    proc = subprocess.run(
        [sys.executable, str(RUN_ALL), "--smoke", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout, json.loads(out.read_text()), out


@pytest.mark.slow
def test_json_has_every_part_with_positive_numbers(smoke):
    _, results, _ = smoke
    # the peer simulator is timed only where its source is present (../shared/peer here)
    assert set(results) - {"peer"} == set(POSITIVE)
    if "peer" in results:
        ratios = results["peer"]["ratios"]
        assert ratios and all(_positive(v) for v in ratios.values()), ratios
    for part, keys in POSITIVE.items():
        for key in keys:
            assert _positive(results[part][key]), (part, key, results[part].get(key))
    assert results["meta"]["smoke"] is True


@pytest.mark.slow
def test_closed_loop_per_controller(smoke):
    _, results, _ = smoke
    speeds = results["closed_loop"]["realtime_factor"]
    assert set(speeds) == set(CONTROLLERS)
    assert all(_positive(v) for v in speeds.values())
    rows = results["closed_loop"]["results"]
    assert {(r["loop"], r["log_every"]) for r in rows} >= {(c, 1) for c in CONTROLLERS}
    assert all(_positive(r["wall_s"]) and _positive(r["realtime_factor"]) for r in rows)


@pytest.mark.slow
def test_sweep_serial_and_parallel_agree(smoke):
    _, results, _ = smoke
    sweep = results["sweep"]
    assert sweep["runs"] == len(sweep["cycles"]) >= 2
    assert sweep["identical_results"] is True
    assert sweep["speedup"] == pytest.approx(sweep["serial_wall_s"] / sweep["parallel_wall_s"])


@pytest.mark.slow
def test_table_names_every_part_and_json_is_strict(smoke):
    stdout, _, out = smoke
    for part in ("plant", "closed_loop", "design", "recording", "sweep"):
        assert part in stdout
    assert "speed-up over cores" in stdout and "ratio plant / bare" in stdout
    json.loads(out.read_text(), parse_constant=lambda name: pytest.fail(f"{name} in JSON"))
    assert [p.name for p in out.parent.iterdir()] == ["results.json"]  # no temp file left


def test_bad_json_path_fails_before_benchmarking(tmp_path):
    proc = subprocess.run(
        [sys.executable, str(RUN_ALL), "--smoke", "--json", str(tmp_path / "no" / "r.json")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode != 0 and "does not exist" in proc.stderr
    assert list(tmp_path.iterdir()) == []
