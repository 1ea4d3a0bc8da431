"""Fossen's REMUS 100: the open-loop plant under stepped rudder, stern-plane and propeller
commands against an independent integration of the published equations at CO
(``tests/fossen_reference.py``), the terms' teeth, and every command with it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fossen_reference import point_pose_from_mujoco, remus100_reference

from odyssey_sim.interfaces import PlantCommand
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.remus100 import DEFAULT_REMUS100_PARAMS as RP
from odyssey_sim.vehicles.spec import VehicleSpec

TIMES = np.arange(1.0, 61.0, 1.0)
DOFS = ("X", "Y", "Z", "phi", "theta", "psi")


class StepCommands:
    """From rest: the propeller at 1525 rpm (Fossen's cruise) stepped down to 1000 rpm at 40 s;
    the stern planes at -5 deg (the source's step) back to 0 at 20 s; the rudder at +5 deg
    from 10 s to 50 s."""

    breaks = (10.0, 20.0, 40.0, 50.0)

    def __call__(self, t: float) -> tuple[float, float, float]:
        rudder = np.radians(5.0) if 10.0 <= t < 50.0 else 0.0
        stern = np.radians(-5.0) if t < 20.0 else 0.0
        return rudder, stern, 1525.0 if t < 40.0 else 1000.0


def _remus_with(**hull_changes) -> VehicleSpec:
    v = get_vehicle("remus100")
    return dataclasses.replace(v, hull=dataclasses.replace(v.hull, **hull_changes))


def remus_open_loop_errors(vehicle: VehicleSpec | str = "remus100") -> np.ndarray:
    """Per second and DOF of CO's pose: |plant - reference| over the DOF's largest |reference|
    in 60 s (yaw unwrapped)."""
    commands = StepCommands()
    _, y = remus100_reference(RP, commands, 60.0, t_eval=TIMES)
    ref = y[:6].T.copy()
    sim = Simulator(vehicle)
    out, t = [], 0.0
    for t_end in sorted({*TIMES, *commands.breaks}):
        rudder, stern, rpm = commands(t)
        sim.apply_command(
            PlantCommand(controls={"rudder": rudder, "stern_plane": stern, "propeller": rpm})
        )
        sim.step(int(round((t_end - t) / sim.dt)))
        t = t_end
        if t_end in TIMES:
            out.append(point_pose_from_mujoco(sim.data.qpos, -np.array(RP.cg)))
    plant = np.array(out)
    plant[:, 5] = np.unwrap(plant[:, 5])
    ref[:, 5] = np.unwrap(ref[:, 5])
    return np.abs(plant - ref) / np.abs(ref).max(axis=0)


def test_remus_open_loop_reproduces_the_published_model():
    """Stepped rudder, stern planes and shaft speed from rest: all six DOFs of CO within 1 %
    of their 60 s range at every second (MuJoCo semi-implicit Euler at 2 ms: ~3e-4)."""
    err = remus_open_loop_errors()
    assert err.max() < 1e-2, dict(zip(DOFS, err.max(axis=0), strict=True))
    assert err[9].max() < 1e-3, err[9]


@pytest.mark.slow
@pytest.mark.parametrize(
    "changes",
    [
        {"munk_mask": None},
        {"lift_drag": None},
        {"speed_damping_decay": 0.0},
        {"cross_flow": None},
    ],
)
def test_the_remus_terms_have_teeth(changes):
    """With the full C_A instead of the masked one, without the lift and drag, with the surge
    and sway damping not fading with speed, or without the cross-flow drag the plant leaves
    the published response by far more than 1 %. (Leaving ``D_U`` out altogether changes
    little: at 2.5 m/s ``exp(-3 U)`` is 5.5e-4, the point of the published form.)"""
    assert remus_open_loop_errors(_remus_with(**changes)).max() > 0.05


def test_cruise_speed_is_the_published_one():
    """At 1525 rpm with the fins at zero REMUS 100 cruises at about 2.5 m/s (remus100.py: "the
    maximum speed of 2.5 m/s is obtained when the propeller runs at 1525 rpm")."""
    sim = Simulator("remus100")
    sim.reset(velocity=(2.0, 0, 0, 0, 0, 0))
    sim.apply_command(PlantCommand(controls={"propeller": 1525.0}))
    sim.data.act[sim.model.actuator_actadr[sim.model.actuator("propeller").id]] = 1525.0
    sim.step(30000)
    assert sim.body_velocity()[0] == pytest.approx(2.5, abs=0.1)


# ---- the transit controller and every command with it ------------------------------------------
def test_transit_lqr_holds_depth_and_heading_in_transit():
    """transit-lqr (fins about the cruise trim, 1525 rpm): from 1 m deep and 10 deg off, depth
    and heading settle within the 60 s transit, the fins within their limits."""
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    ctrl = make_controller("transit-lqr", vehicle="remus100")
    assert ctrl.cruise_speed == pytest.approx(2.55, abs=0.05)  # about the published 2.5 m/s
    assert np.all(np.asarray(ctrl.lqr.poles).real < 0)
    result = run_closed_loop(ctrl, "transit")
    m = result.metrics
    assert not m["diverged"] and m["settling_time_s"]["Z"] < 40 and m["settling_time_s"]["psi"] < 20
    assert abs(m["final_error"]["Z"]) < 0.01 and abs(m["final_error"]["psi"]) < 1e-3


def test_transit_lqr_refuses_a_vehicle_without_fins():
    from odyssey_sim.errors import InputError
    from odyssey_sim.registry import make_controller

    with pytest.raises(InputError, match="needs a vehicle with control fins and propellers"):
        make_controller("transit-lqr", vehicle="otter")


def test_run_cli_with_remus(tmp_path, capsys):
    """`run --vehicle remus100 --controller transit-lqr` works; split-zoh is refused in one
    line (REMUS 100 has no azimuth unit), exit 2."""
    from odyssey_sim.cli import app as cli

    cmd = ["run", "--vehicle", "remus100", "--no-rrd", "--duration", "2"]
    metrics = str(tmp_path / "m.json")
    assert cli.main([*cmd, "--controller", "transit-lqr", "--metrics", metrics]) == 0
    capsys.readouterr()
    assert cli.main([*cmd, "--controller", "split-zoh"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "azimuth unit" in err


@pytest.mark.slow
def test_view_loop_and_recording_scene(tmp_path):
    from rerun.chunk import RrdReader
    from test_fossen_vehicles import _FakeViewer

    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.io.recording.writer import save_recording
    from odyssey_sim.registry import make_controller
    from odyssey_sim.viewer import live

    def ctrl():
        return make_controller("transit-lqr", vehicle="remus100")

    res = live.view(
        ctrl(),
        speed=live.MAX_SPEED,
        duration=1.0,
        launch=lambda m, d, **kw: _FakeViewer(m, d, **kw),
    )
    ref = run_closed_loop(ctrl(), "transit", duration=1.0)
    np.testing.assert_array_equal(res.qpos[0:3], ref.trajectory.pos_mj[-1])
    result = run_closed_loop(ctrl(), "transit", duration=2.0)
    path = save_recording(result.trajectory, tmp_path / "run.rrd", model=result.model)
    entities = {ch.entity_path for ch in RrdReader(path).store().stream().to_chunks()}
    assert "/world/hull/geom/hull" in entities
    assert "/world/hull/geom/fin_rudder" in entities


def test_gymnasium_env_runs_remus():
    """The env's action is the fin angles and the shaft speed; at cruise rpm with the fins at
    zero REMUS 100 keeps going."""
    import gymnasium as gym

    from odyssey_sim import envs

    env = gym.make(envs.env_id("remus100"), duration=2.0, control_period=0.5)
    env.reset(seed=0)
    assert env.unwrapped.scenario.name == "transit"
    assert env.action_space.shape == (3,)
    obs, reward, terminated, _, _ = env.step(np.array([0.0, 0.0, 1525.0]))
    assert np.all(np.isfinite(obs)) and np.isfinite(reward) and not terminated
    assert env.unwrapped.sim.control_states()["propeller"] > 0


def test_check_case_exists():
    from odyssey_sim.resources import baseline_dir
    from odyssey_sim.studies.regression import CASES

    assert "transit-lqr-remus100" in {c.name for c in CASES}
    assert (baseline_dir() / "transit-lqr-remus100.json").is_file()
