"""Runner: timing of controller calls, logging conventions, noise reproducibility, divergence."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from odyssey_plant import odyssey_command, odyssey_simulator

from odyssey_sim.closed_loop.runner import ideal_force_azimuth, run_closed_loop
from odyssey_sim.errors import InputError, UserCodeError
from odyssey_sim.interfaces import Controller, Measurement
from odyssey_sim.plant.state import body_velocities, hull_rotations, paper_states
from odyssey_sim.registry import make_controller


class Probe(Controller):
    """Records call times and measurements; constant thrust with a slow spin."""

    name = "probe"

    def __init__(self, period=None, thrust=20.0, nan_at=None):
        super().__init__()
        self.update_period = 0.002 if period is None else period  # None: every 2 ms step
        self.thrust, self.nan_at = thrust, nan_at
        self.calls: list[Measurement] = []

    def reset(self, measurement):
        self.calls = []

    def update(self, measurement):
        self.calls.append(measurement)
        if self.nan_at is not None and measurement.t >= self.nan_at:
            return odyssey_command(vectored_thrust=float("nan"))
        return odyssey_command(vectored_thrust=self.thrust, assembly_rate=1.0)


def test_paper_coordinates_match_simulator():
    sim = odyssey_simulator()
    sim.reset(np.array([0.2, -0.1, 0.3, 0.05, 0.02, 0.1]), assembly_angle=0.4)
    sim.apply_command(odyssey_command(vectored_thrust=150.0, assembly_rate=2.0))
    sim.step(700)
    d = sim.data
    rot = hull_rotations(d.qpos[None]).reshape(1, 9)
    state, nu = (
        paper_states(d.qpos[None], d.qvel[None]),
        body_velocities(d.qpos[None], d.qvel[None]),
    )
    np.testing.assert_allclose(state[0], sim.paper_state(), rtol=0, atol=1e-14)
    np.testing.assert_allclose(nu[0], sim.body_velocity(), rtol=0, atol=1e-14)
    # after mj_step, data.xmat is still the pose before the integration: one step behind qpos
    assert np.abs(d.xmat[1] - rot[0]).max() > 1e-6
    mujoco.mj_forward(sim.model, d)
    np.testing.assert_allclose(d.xmat[1], rot[0], atol=1e-14)


def test_update_times_exact_when_dt_divides_period_and_within_half_dt_otherwise():
    p = Probe(period=0.25)
    run_closed_loop(p, "default", duration=3.0)
    t = np.array([m.t for m in p.calls])
    np.testing.assert_allclose(t, 0.25 * np.arange(12), atol=1e-12)
    q = Probe(period=0.0031)
    run_closed_loop(q, "default", duration=1.0)
    t = np.array([m.t for m in q.calls])
    k = np.arange(t.size)
    assert np.max(np.abs(t - k * 0.0031)) <= 0.001 + 1e-12  # dt/2, no accumulation
    assert t.size == math.ceil(1.0 / 0.0031)
    c = Probe(period=None)
    r = run_closed_loop(c, "default", duration=0.5)
    assert len(c.calls) == 250 and len(r.trajectory) == 251
    with pytest.raises(InputError, match="shorter than the physics step"):
        run_closed_loop(Probe(period=0.001), "default", duration=0.1)


def test_logging_fields_and_log_every():
    r1 = run_closed_loop(Probe(), "default", duration=2.0)
    r5 = run_closed_loop(Probe(), "default", duration=2.0, log_every=5)
    tr = r1.trajectory
    assert len(r5.trajectory) == 201
    np.testing.assert_array_equal(r5.trajectory.state[-1], tr.state[-1])
    assert tr.thruster_names == ("thruster_port", "thruster_starboard", "cross_bow", "cross_stern")
    level = tr.thrust_actual[:, :2].sum(axis=1)
    alpha = tr.assembly_angle
    np.testing.assert_allclose(
        tr.applied_force, np.column_stack((level * np.cos(alpha), 0 * alpha, level * np.sin(alpha)))
    )
    np.testing.assert_array_equal(tr.azimuth[:, 0], tr.assembly_angle)
    np.testing.assert_allclose(tr.thrust_cmd[:, :2], 10.0)
    np.testing.assert_array_equal(tr.thrust_cmd[:, 2:], 0.0)
    assert r5.metrics == r1.metrics  # metrics are scored on every step, whatever is logged
    assert 0 < level[1] < level[-1] <= 20.0 + 1e-9  # lagged delivery
    np.testing.assert_array_equal(tr.subinterval, -1)
    assert tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(2.0)


def test_ideal_force_azimuth_unwraps_and_holds():
    ang = np.linspace(0, 4 * np.pi, 400)
    f = 10 * np.column_stack((np.cos(ang), np.sin(ang)))
    f[100:150] = 0.0
    az = ideal_force_azimuth(f)
    np.testing.assert_allclose(az[:100], ang[:100], atol=1e-12)
    np.testing.assert_allclose(az[100:150], ang[99])
    assert az[-1] == pytest.approx(4 * np.pi)
    r = run_closed_loop(make_controller("direct-lqr"), "default", duration=3.0)
    tr = r.trajectory
    assert np.all(tr.thrust_actual == 0) and np.any(tr.ideal_force_actual != 0)
    np.testing.assert_allclose(tr.applied_force[:, [0, 2]], tr.ideal_force_actual)
    np.testing.assert_array_equal(tr.applied_force[:, 1], 0.0)
    np.testing.assert_array_equal(tr.azimuth[:, 0], ideal_force_azimuth(tr.ideal_force_cmd))


def test_noise_is_seeded_and_reaches_the_controller():
    runs = []
    for seed in (3, 3, 4):
        p = Probe(period=0.1)
        r = run_closed_loop(p, "noisy", duration=2.0, seed=seed)
        runs.append((np.array([m.state for m in p.calls]), r.trajectory.state))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert not np.array_equal(runs[0][0], runs[2][0])
    truth = runs[0][1][::50][: len(runs[0][0])]
    assert np.std(runs[0][0][:, 0] - truth[:, 0]) == pytest.approx(0.005, rel=0.5)


def test_plant_divergence_ends_run_with_partial_metrics():
    # a 30 ms explicit-Euler step is past the assembly servo's stability limit (2 tau = 20 ms):
    # the plant itself blows up, a DivergenceError, scored with diverged=True
    r = run_closed_loop(Probe(period=0.1), "default", duration=20.0, timestep=0.03)
    assert r.diverged and r.metrics["diverged"]
    assert 0.1 < r.trajectory.t[-1] < 19.0  # cut at the last good row
    assert np.all(np.isfinite(r.trajectory.state))
    assert r.metrics["settling_time_s"] == {"X": None, "Z": None, "theta": None}


def test_non_finite_command_is_the_controllers_error():
    with pytest.raises(UserCodeError, match=r"^controller 'probe' .*update returned a non-fin"
                       r"ite command .*nan.* at t = 1\.000 s$") as info:  # fmt: skip
        run_closed_loop(Probe(nan_at=1.0), "default", duration=5.0)
    assert info.value.call == "update" and info.value.time == pytest.approx(1.0)


def test_bad_input():
    with pytest.raises(InputError, match="duration"):
        run_closed_loop(Probe(), "default", duration=-1.0)
    with pytest.raises(InputError, match="unknown scenario"):
        run_closed_loop(Probe(), "nope")
    with pytest.raises(InputError, match="log_every"):
        run_closed_loop(Probe(), "default", log_every=0)


def test_measured_pose_rate_is_the_derivative_of_the_pose():
    """Measurement.pose_rate (world velocity and Euler rates) equals the finite difference of
    Measurement.pose along a tumbling, drifting run (two independent computations)."""
    sim = odyssey_simulator()
    sim.reset(np.array([0.2, -0.1, 0.3, 0.05, 0.02, 0.1]), assembly_angle=0.4)
    sim.data.qvel[3:6] = [0.3, -0.2, 0.25]  # roll, pitch and yaw rates at once
    sim.data.qvel[1] = 0.1  # sway
    sim.apply_command(odyssey_command(vectored_thrust=80.0, assembly_rate=2.0))
    sim.step(200)
    before = sim.measurement()
    sim.step(5)
    m0 = sim.measurement()
    sim.step(5)
    after = sim.measurement()
    central = (after.pose - before.pose) / (10 * sim.dt)
    # the discrete slope lags the sampled rate by half a step (semi-implicit Euler): ~1e-3;
    # a wrong sign or a swapped q/r would be off by ~0.2 rad/s
    np.testing.assert_allclose(central, m0.pose_rate, rtol=0, atol=3e-3)
    np.testing.assert_allclose(m0.pose[[0, 2, 4]], m0.state[:3], rtol=0, atol=1e-15)
    np.testing.assert_allclose(m0.pose_rate[[0, 2, 4]], m0.state[3:], rtol=0, atol=1e-15)


def test_noise_reaches_the_pose_consistently():
    """A noisy measurement's pose and rate carry the same noise as its paper state."""
    p = Probe(period=0.1)
    run_closed_loop(p, "noisy", duration=1.0, seed=2)
    for m in p.calls:
        np.testing.assert_array_equal(m.pose[[0, 2, 4]], m.state[:3])
        np.testing.assert_array_equal(m.pose_rate[[0, 2, 4]], m.state[3:])
