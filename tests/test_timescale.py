"""The time-scale study: the slowed vehicle, the ratios under each normalisation, the verdicts,
the crossover rule and its spread, the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.studies.timescale import (
    NORMALISATIONS,
    bandwidth_ratio,
    check_factors,
    crossover_spread,
    crossovers,
    judge_rotating,
    ratios,
    slowed,
    study_scenarios,
    timescale_study,
    vessel_rates,
)
from odyssey_sim.vehicles.catalog import get_vehicle


def test_slowed_scales_only_the_rate_limits() -> None:
    base = get_vehicle("csad")
    half = slowed("csad", 0.5)
    for u0, u1 in zip(base.azimuth_units, half.azimuth_units, strict=True):
        assert u1.rate_limit == pytest.approx(0.5 * u0.rate_limit)
        assert u1.thrusters == u0.thrusters and u1.axis_point == u0.axis_point
    assert half.hull == base.hull


def test_ratio_is_proportional_to_the_rate_limit() -> None:
    # the vessel LQR does not see the drive: rho scales with the rate limit, omega_v does not
    rho1, w_th1, w_v1 = bandwidth_ratio(slowed("odyssey4-twin", 1.0))
    rho2, w_th2, w_v2 = bandwidth_ratio(slowed("odyssey4-twin", 0.25))
    assert w_v1 == pytest.approx(w_v2, rel=1e-12)
    assert rho2 == pytest.approx(0.25 * rho1, rel=1e-12)
    # a quarter turn of odyssey4-twin's 4 pi rad/s drive takes 1/8 s: omega_th = 8 rad/s
    assert w_th1 == pytest.approx(4 * math.pi / (math.pi / 2))


def test_crossover_is_the_start_of_the_acceptable_tail() -> None:
    rows = [
        {"vehicle": "v", "controller": "c", "ratio": r, "acceptable": ok}
        for r, ok in [(0.1, False), (0.3, True), (0.5, False), (1.0, True), (2.0, True)]
    ]
    assert crossovers(rows) == {"v": {"c": 1.0}}
    rows[-1]["acceptable"] = False
    assert crossovers(rows) == {"v": {"c": None}}


def test_normalisations_scale_with_the_rate_limit() -> None:
    rates = vessel_rates("odyssey4")
    assert set(rates) == set(NORMALISATIONS)
    # the slowest pole of the odyssey4 vessel LQR is 4.8x slower than its fastest
    assert rates["fastest-pole"] / rates["slowest-pole"] == pytest.approx(4.83, abs=0.01)
    r1 = ratios(slowed("odyssey4", 1.0), rates)
    r2 = ratios(slowed("odyssey4", 0.1), rates)
    for name in NORMALISATIONS:
        assert r2[name] == pytest.approx(0.1 * r1[name], rel=1e-12)
    # demand rotation: the 4 pi rad/s drive over the 0.75 rad/s disturbance
    assert r1["demand-rotation"] == pytest.approx(4 * math.pi / 0.75)
    assert r1["slowest-pole"] == pytest.approx(r1["fastest-pole"] * 4.83, rel=1e-3)


def test_study_scenarios_turn_in_the_vehicle_plane() -> None:
    rot, off = study_scenarios("odyssey4", 3, 4)
    assert [s.disturbance_phase_rad for s in rot] == pytest.approx(
        [0, 2 * math.pi / 3, 4 * math.pi / 3]
    )
    assert [s.name for s in off] == [
        "offset-xz-000",
        "offset-xz-090",
        "offset-xz-180",
        "offset-xz-270",
    ]
    rot, off = study_scenarios("csad", 1, 4)
    assert off[1].initial_pose[:2] == pytest.approx((0.0, 0.3), abs=1e-15)
    assert off[0].duration_s == 60.0


def test_rotating_rule_uses_effort_and_error_ratios() -> None:
    ref = {"thrust_effort_Ns": 100.0, "iae": {"X": 0.01, "Z": 0.01}, "diverged": False}
    ok = {"thrust_effort_Ns": 150.0, "iae": {"X": 0.015, "Z": 0.01}, "diverged": False}
    out = judge_rotating(ok, ref)
    assert out["acceptable"] and out["effort_ratio"] == pytest.approx(1.5)
    assert out["error_ratio"] == pytest.approx(1.25)
    costly = dict(ok, thrust_effort_Ns=201.0)
    assert not judge_rotating(costly, ref)["acceptable"]
    sloppy = dict(ok, iae={"X": 0.04, "Z": 0.01})
    assert not judge_rotating(sloppy, ref)["acceptable"]
    assert not judge_rotating(dict(ok, diverged=True), ref)["acceptable"]
    assert not judge_rotating(ok, None)["acceptable"]  # nothing to judge against


def test_crossover_spread_over_seeds() -> None:
    rows = [
        {"vehicle": "v", "controller": "c", "ratio": r, "ratios": {"n": 2 * r},
         "acceptable": all(seeds), "acceptable_by_seed": seeds}
        for r, seeds in [(0.1, [False, False]), (0.3, [True, False]), (1.0, [True, True])]
    ]  # fmt: skip
    out = crossover_spread(rows, "n", 2)["v"]["c"]
    assert out["per_seed"] == [0.6, 2.0]
    assert out["all_seeds"] == 2.0
    assert (out["min"], out["median"], out["max"]) == (0.6, 1.3, 2.0)
    assert crossovers(rows, "n") == {"v": {"c": 2.0}}


@pytest.mark.parametrize("bad", [[], [0.0], [-1.0], [1.0, 1.0], [math.nan], [2e3]])
def test_bad_factors_are_refused(bad: list[float]) -> None:
    with pytest.raises(InputError):
        check_factors(bad)


@pytest.mark.slow
def test_study_rows_are_complete_and_consistent() -> None:
    study = timescale_study(
        ["odyssey4"], [1.0], n_phases=2, n_directions=1, duration=2.0, workers=1
    )
    rows = study["rows"]
    assert [r["controller"] for r in rows] == ["dp-allocation", "split-zoh"]
    assert set(study["normalisations"]) == set(NORMALISATIONS)
    for r in rows:
        assert set(r["ratios"]) == set(NORMALISATIONS)
        assert (
            r["ratio"]
            == r["ratios"]["fastest-pole"]
            == pytest.approx(r["thruster_bandwidth_rad_s"] / r["vessel_bandwidth_rad_s"])
        )
        assert len(r["rotating"]) == len(r["acceptable_by_seed"]) == 2
        assert set(r["setpoints"]) == {"offset-xz-000"}
        assert set(r["setpoints"]["offset-xz-000"]["settling_time_s"]) == {"X", "Z", "theta"}
        assert r["reference"] == ["ideal actuator (direct-lqr on the ideal wrench)"]
        assert r["thrust_effort_Ns"] > 0
        # 2 s from rest under the disturbance: the reference's task, at a comparable cost
        assert 0.2 < r["rotating"][0]["effort_ratio"] < 5
        # nothing settles in 2 s from a 0.3 m offset: the verdict says so
        assert not r["acceptable"]
    assert rows[1]["cycle_s"] == 1.0
    for name, norm in study["normalisations"].items():
        assert norm["crossover"]["odyssey4"]["dp-allocation"]["per_seed"] == [None, None], name
        assert norm["vessel_rate_rad_s"]["odyssey4"] > 0
    assert study["crossover"] == {"odyssey4": {"dp-allocation": None, "split-zoh": None}}


def _cli(*args: str, cwd) -> subprocess.CompletedProcess:  # type: ignore[no-untyped-def]
    return subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "timescale", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.slow
def test_cli_writes_json_and_figure(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = _cli(
        "--vehicles", "odyssey4", "--factors", "1", "--duration", "1", "--workers", "2",
        "--phases", "1", "--directions", "1", "--json", "t.json", "--figure", "t.png",
        cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    study = json.loads((tmp_path / "t.json").read_text())
    assert len(study["rows"]) == 2 and "crossover" in study
    assert set(study["normalisations"]) == {"fastest-pole", "slowest-pole", "demand-rotation"}
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "crossover [slowest-pole] odyssey4 dp-allocation" in out.stdout


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["--vehicles", "remus100"], "--vehicles"),
        (["--phases", "0"], "--phases"),
        (["--directions", "x"], "--directions"),
        (["--vehicles", "csad,csad"], "--vehicles"),
        (["--factors", "1,x"], "--factors"),
        (["--factors", "0"], "--factors"),
        (["--duration", "-1"], "--duration"),
        (["--workers", "0"], "--workers"),
    ],
)
@pytest.mark.slow
def test_cli_bad_input(tmp_path, args: list[str], flag: str) -> None:  # type: ignore[no-untyped-def]
    out = _cli(*args, "--json", "t.json", cwd=tmp_path)
    assert out.returncode == 2
    assert flag in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_cli_interrupt_leaves_nothing(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import signal
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "odyssey_sim.cli", "timescale", "--vehicles", "csad",
         "--workers", "2", "--json", "t.json"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    time.sleep(4.0)  # the workers are running by now
    proc.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    proc.wait(timeout=10)
    assert time.monotonic() - t0 < 2.5
    assert proc.returncode == 130
    assert not (tmp_path / "t.json").exists()
    left = subprocess.run(["pgrep", "-g", str(proc.pid)], capture_output=True, text=True)
    assert left.stdout.strip() == ""
