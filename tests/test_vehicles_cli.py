"""``odyssey-sim vehicles`` (JSON contract of docs/design.md §11, table, --help), the
station-keeping scenario's 6-DOF start and the controller-held DOFs the runner scores."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.errors import InputError
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.plant.state import poses
from odyssey_sim.registry import make_controller


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", *args], capture_output=True, text=True
    )


def test_vehicles_json_lists_every_vehicle_with_its_units_and_fixed_thrusters():
    out = cli("vehicles", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    by_name = {v["name"]: v for v in data}
    assert set(by_name) >= {"odyssey4", "odyssey4-twin", "csad"}
    assert data[0]["name"] == "odyssey4"  # the default first
    for v in data:
        for u in v["azimuth_units"]:
            assert {"name", "thrusters", "rate_limit_rad_s", "angle_range_rad"} <= set(u)
            assert all("name" in t for t in u["thrusters"])
        assert all("name" in t for t in v["fixed_thrusters"])
    assert len(by_name["odyssey4-twin"]["azimuth_units"]) == 2
    csad = by_name["csad"]
    assert len(csad["azimuth_units"]) == 6 and csad["fixed_thrusters"] == []
    assert {u["rate_limit_rad_s"] for u in csad["azimuth_units"]} == {2.0}
    assert [t["name"] for t in by_name["odyssey4"]["fixed_thrusters"]] == [
        "cross_bow",
        "cross_stern",
    ]


@pytest.mark.slow
def test_vehicles_table_and_help():
    out = cli("vehicles")
    assert out.returncode == 0 and "csad:" in out.stdout and "azimuth6" in out.stdout
    helped = cli("vehicles", "--help")
    assert helped.returncode == 0 and "--json" in helped.stdout


def test_station_keeping_starts_at_its_6dof_pose_in_a_3d_current():
    sc = get_scenario("station-keeping")
    assert len(sc.current) == 3 and all(c != 0 for c in sc.current)
    assert all(abs(c) > 0 for c in sc.initial_pose)  # an offset in every DOF, roll included
    sim = Simulator("odyssey4", current=sc.current)
    sim.reset(pose=sc.initial_pose)
    np.testing.assert_allclose(poses(sim.data.qpos[None, :])[0], sc.initial_pose, atol=1e-12)
    # the paper-state part agrees with the pose
    assert sc.initial_state[:3] == (sc.initial_pose[0], sc.initial_pose[2], sc.initial_pose[4])
    assert sc.describe()["current"] == {"X": 0.05, "Y": 0.03, "Z": 0.01}


def test_reset_velocity_is_body_frame():
    """nu = (u, 0, 0) at heading 90 deg moves the vehicle along +Y (starboard): R(psi) nu."""
    sim = Simulator("csad")
    sim.reset(pose=[0, 0, 0, 0, 0, math.pi / 2], velocity=[0.1, 0, 0, 0, 0, 0])
    sim.step(50)
    x, y = poses(sim.data.qpos[None, :])[0][:2]
    assert y > 0.009 and abs(x) < 1e-6


def test_reset_refuses_state_and_pose_together():
    sim = Simulator("csad")
    with pytest.raises(InputError):
        sim.reset(np.zeros(6), pose=np.zeros(6))
    with pytest.raises(InputError):
        sim.reset(pose=[0.0] * 5)


def test_runner_scores_the_controllers_held_dofs():
    """A controller that holds other DOFs is scored on those keys; the default is the
    vehicle's (the paper's controllers on odyssey4 keep X, Z, theta)."""
    ctrl = make_controller("direct-lqr")
    assert ctrl.held_dofs == ("X", "Z", "theta")
    ctrl.held_dofs = ("X", "Z", "theta", "phi")
    result = run_closed_loop(ctrl, "station-keeping", duration=0.5)
    assert set(result.metrics["settling_time_s"]) == {"X", "Z", "theta", "phi"}


@pytest.mark.slow
def test_every_command_defaults_to_the_vehicles_own_scenario(tmp_path):
    """run, sweep and view pick the vehicle's default scenario when --scenario is not given (a
    surface vessel's is surface-dp: Odyssey's 'default' offsets Z and theta of a ship that
    floats at its waterline); an explicit one is checked and kept."""
    from odyssey_sim.cli import common

    assert common.scenario_or_vehicle_default(None, "csad") == "surface-dp"
    assert common.scenario_or_vehicle_default(None, "odyssey4") == "default"
    assert common.scenario_or_vehicle_default("current", "csad") == "current"
    with pytest.raises(InputError, match="--scenario"):
        common.scenario_or_vehicle_default("nope", "csad")
    # the sweep on csad without --scenario runs surface-dp: its held DOFs are X, Y, psi
    out = tmp_path / "sweep.json"
    cmd = [sys.executable, "-m", "odyssey_sim.cli", "sweep", "--controller", "split-zoh"]
    cmd += ["--vehicle", "csad", "--cycle", "4", "--duration", "8", "--workers", "1"]
    proc = subprocess.run([*cmd, "--metrics", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    runs = json.loads(out.read_text())
    assert set(runs[0]["settling_time_s"]) == {"X", "Y", "psi"}
    assert "every held DOF settles" in proc.stdout
