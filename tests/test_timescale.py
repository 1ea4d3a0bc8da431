"""The time-scale study (issue 11): the slowed vehicle, the ratio, the crossover rule, the CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.studies.timescale import (
    bandwidth_ratio,
    check_factors,
    crossovers,
    slowed,
    timescale_study,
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


@pytest.mark.parametrize("bad", [[], [0.0], [-1.0], [1.0, 1.0], [math.nan], [2e3]])
def test_bad_factors_are_refused(bad: list[float]) -> None:
    with pytest.raises(InputError):
        check_factors(bad)


def test_study_rows_are_complete_and_consistent() -> None:
    study = timescale_study(["odyssey4-twin"], [1.0], duration=2.0, workers=1)
    rows = study["rows"]
    assert [r["controller"] for r in rows] == ["dp-allocation", "split-zoh"]
    for r in rows:
        assert set(r["settling_time_s"]) == {"X", "Z", "theta"}
        assert r["ratio"] == pytest.approx(
            r["thruster_bandwidth_rad_s"] / r["vessel_bandwidth_rad_s"]
        )
        assert r["thrust_effort_Ns"] > 0
    # split-zoh turns one revolution per cycle: >= 2 pi per unit per second of a 1 s cycle
    sz = rows[1]
    assert sz["cycle_s"] == 1.0
    assert sz["azimuth_travel_rad"] >= 2 * 2 * math.pi * 1.9


def _cli(*args: str, cwd) -> subprocess.CompletedProcess:  # type: ignore[no-untyped-def]
    return subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "timescale", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_cli_writes_json_and_figure(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = _cli(
        "--vehicles", "odyssey4-twin", "--factors", "1", "--duration", "1", "--workers", "2",
        "--json", "t.json", "--figure", "t.png", cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    study = json.loads((tmp_path / "t.json").read_text())
    assert len(study["rows"]) == 2 and "crossover" in study
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "crossover odyssey4-twin" in out.stdout


@pytest.mark.parametrize(
    ("args", "flag"),
    [
        (["--vehicles", "odyssey4"], "--vehicles"),
        (["--vehicles", "csad,csad"], "--vehicles"),
        (["--factors", "1,x"], "--factors"),
        (["--factors", "0"], "--factors"),
        (["--duration", "-1"], "--duration"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_cli_bad_input(tmp_path, args: list[str], flag: str) -> None:  # type: ignore[no-untyped-def]
    out = _cli(*args, "--json", "t.json", cwd=tmp_path)
    assert out.returncode == 2
    assert flag in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())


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
