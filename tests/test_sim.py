"""Simulator core: physics-step convergence, divergence detection, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from odyssey_plant import odyssey_command, odyssey_simulator, vectored_thrust

from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP

COMMAND_PERIOD = 0.04  # s: a multiple of every timestep tried below


def _driven_trajectory(dt: float, duration: float = 20.0) -> np.ndarray:
    """20 s with a spinning assembly, varying vectored thrust and ideal forces (lag on)."""
    sim = odyssey_simulator(timestep=dt)
    sim.reset(np.array([0.3, 0.3, np.deg2rad(5.0), 0.0, 0.0, 0.0]))
    steps = round(COMMAND_PERIOD / dt)
    assert abs(steps * dt - COMMAND_PERIOD) < 1e-12
    rows = []
    for k in range(round(duration / COMMAND_PERIOD)):
        t = k * COMMAND_PERIOD
        sim.apply_command(
            odyssey_command(
                vectored_thrust=60.0 * np.sin(0.7 * t) + 20.0,
                assembly_rate=2 * np.pi / 1.3,
                ideal_force=(10.0 * np.cos(0.3 * t), 5.0),
            )
        )
        sim.step(steps)
        rows.append(np.r_[sim.paper_state(), sim.assembly_angle])
    return np.array(rows)


def test_timestep_convergence():
    """Halving the default physics step changes a 20 s trajectory by < 0.1 % of each signal's
    range (measured: 0.067 % at 2 ms -> 1 ms, first order: 0.13 % at 4 ms -> 2 ms)."""
    coarse = _driven_trajectory(DEFAULT_TIMESTEP)
    fine = _driven_trajectory(DEFAULT_TIMESTEP / 2)
    rel = np.abs(coarse - fine).max(axis=0) / np.ptp(fine, axis=0)
    assert rel.max() < 1e-3, rel


def test_hover_is_an_equilibrium():
    sim = odyssey_simulator()
    sim.step(5000)
    np.testing.assert_allclose(sim.paper_state(), 0.0, atol=1e-9)


def test_divergence_is_detected_not_silent(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    sim = odyssey_simulator()
    sim.data.qvel[0] = np.nan
    with pytest.raises(DivergenceError, match="t ="):
        sim.step(1)


def test_divergence_from_unstable_timestep(tmp_path, monkeypatch):
    """A timestep far above the servo's stability limit (dt < 2 I/kv = 20 ms) blows up."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    sim = odyssey_simulator(timestep=0.2)
    sim.apply_command(odyssey_command(assembly_rate=10.0, vectored_thrust=100.0))
    with pytest.raises(DivergenceError):
        sim.step(2000)


def test_non_finite_command_rejected():
    sim = odyssey_simulator()
    with pytest.raises(DivergenceError, match="non-finite"):
        sim.apply_command(odyssey_command(vectored_thrust=float("nan")))


@pytest.mark.parametrize("dt", [0.0, -0.001, float("nan")])
def test_bad_timestep(dt):
    with pytest.raises(InputError, match="timestep"):
        odyssey_simulator(timestep=dt)


def test_bad_initial_state():
    sim = odyssey_simulator()
    with pytest.raises(InputError):
        sim.reset(np.array([0.0, np.inf, 0, 0, 0, 0]))
    with pytest.raises(InputError):
        sim.reset(np.zeros(5))


def test_bad_current():
    with pytest.raises(InputError, match="current"):
        odyssey_simulator(current=(0.1,))


def test_unreadable_mjcf(tmp_path):
    with pytest.raises(InputError, match="not found"):
        odyssey_simulator(mjcf_path=tmp_path / "missing.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body></mujoco>")
    with pytest.raises(InputError, match="cannot load"):
        odyssey_simulator(mjcf_path=bad)


def test_mjcf_file_must_match_params(tmp_path):
    from odyssey_sim.plant.mjcf import DEFAULT_MJCF
    from odyssey_sim.vehicles.params import DEFAULT_PARAMS

    odyssey_simulator(mjcf_path=DEFAULT_MJCF, ideal_wrench=False)  # the committed file matches
    with pytest.raises(InputError, match="mass"):
        odyssey_simulator(
            DEFAULT_PARAMS.replace(mass=500.0), mjcf_path=DEFAULT_MJCF, ideal_wrench=False
        )


def test_state_roundtrip():
    """reset() writes the paper state and paper_state() reads back the same numbers."""
    x0 = np.array([0.3, -0.2, np.deg2rad(7.0), 0.05, -0.04, 0.1])
    sim = odyssey_simulator()
    sim.reset(x0, assembly_angle=1.0, assembly_rate=0.5)
    np.testing.assert_allclose(sim.paper_state(), x0, atol=1e-12)
    assert sim.assembly_angle == pytest.approx(1.0)
    assert sim.assembly_rate == pytest.approx(0.5)
    nu = sim.body_velocity()
    # body velocity at pitch theta: u = Xdot cos(theta) - Zdot sin(theta), q = thetadot
    th = x0[2]
    assert nu[0] == pytest.approx(x0[3] * np.cos(th) - x0[4] * np.sin(th))
    assert nu[2] == pytest.approx(x0[3] * np.sin(th) + x0[4] * np.cos(th))
    assert nu[4] == pytest.approx(x0[5])


def test_thrust_lag_is_first_order():
    """Step command: delivered thrust follows 1 - exp(-t/tau) (filterexact is exact)."""
    from odyssey_sim.vehicles.params import DEFAULT_PARAMS

    tau = DEFAULT_PARAMS.thrust_time_constant
    sim = odyssey_simulator()
    sim.apply_command(odyssey_command(vectored_thrust=100.0))
    steps = 50
    sim.step(steps)
    t = steps * sim.dt
    np.testing.assert_allclose(vectored_thrust(sim), 50.0 * (1 - np.exp(-t / tau)), rtol=1e-9)
    no_lag = odyssey_simulator(thrust_lag=False)
    no_lag.apply_command(odyssey_command(vectored_thrust=100.0))
    no_lag.step(1)
    np.testing.assert_allclose(vectored_thrust(no_lag), 50.0)


def test_thrust_limit_per_thruster():
    from odyssey_sim.vehicles.params import DEFAULT_PARAMS

    sim = odyssey_simulator(thrust_lag=False)
    sim.apply_command(odyssey_command(vectored_thrust=1e4))
    sim.step(1)
    np.testing.assert_allclose(vectored_thrust(sim), DEFAULT_PARAMS.max_thrust_per_thruster)


def test_thrust_gain_scales_delivered_thrust():
    from odyssey_sim.vehicles.params import DEFAULT_PARAMS

    sim = odyssey_simulator(DEFAULT_PARAMS.replace(thrust_gain=0.8), thrust_lag=False)
    sim.apply_command(odyssey_command(vectored_thrust=100.0))
    sim.step(1)
    np.testing.assert_allclose(vectored_thrust(sim), 0.8 * 50.0)


def test_step_log_drops_rows_after_mujoco_reset():
    """MuJoCo resets the data (time -> 0) on a bad state; rows after that are not the run."""
    from odyssey_sim.plant.simulator import StepLog

    sim = odyssey_simulator()
    log = StepLog(sim.model, 10)
    for t in (0.0, 0.002, 0.004, 0.006):
        sim.data.time = t
        log.record(sim.data)
    first = log.rows
    for t in (0.008, 0.0, 0.002):  # reset after 0.008
        sim.data.time = t
        log.record(sim.data)
    log.drop_after_reset(first)
    np.testing.assert_allclose(log.t[: log.rows], [0.0, 0.002, 0.004, 0.006, 0.008])


def test_step_log_every_n_steps():
    from odyssey_sim.plant.simulator import StepLog

    sim = odyssey_simulator()
    log = StepLog(sim.model, 20, every=3)
    sim.step(4, log)
    sim.step(5, log)  # 9 steps: rows after steps 3, 6, 9
    assert log.rows == 3
    np.testing.assert_allclose(log.t[:3], np.array([3, 6, 9]) * sim.dt)
    assert log.pending == 0
