"""The Kalman filter (odyssey_sim.linear.estimator) and its use in the loop (estimation)."""

from __future__ import annotations

import numpy as np
import pytest

from odyssey_sim.closed_loop.estimation import filter_model, make_estimator
from odyssey_sim.closed_loop.sensors import CHANNEL_STATES, NAV_SUITE
from odyssey_sim.linear.estimator import (
    KalmanFilter,
    clone_map,
    filter_matrices,
    measurement_matrix,
    steady_state_gain,
)
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.registry import make_controller

STD = {n: NAV_SUITE.channel(n).std for n in CHANNEL_STATES}


@pytest.fixture(scope="module")
def split():
    c = make_controller("split-zoh")
    model, lifted = filter_model(c, c.update_period)
    assert lifted and model.period == 1.0
    return c, model


def test_time_varying_filter_converges_to_dlqe(split):
    """Iterating the runtime filter's covariance recursion (every channel every instant) gives
    python-control's stationary prior covariance."""
    _, model = split
    _, P_ss = steady_state_gain(model, 5.0, STD)
    kf = KalmanFilter(model, 5.0, STD, np.zeros(6), np.eye(6) * 0.01)
    values = {n: np.zeros(len(CHANNEL_STATES[n])) for n in CHANNEL_STATES}
    for _ in range(300):
        kf.predict(np.zeros(4))
        prior = kf.P.copy()
        kf.update(values, clone=True)
    np.testing.assert_allclose(prior, P_ss, rtol=1e-6, atol=1e-14)


def test_filter_is_consistent_on_its_own_model(split):
    """Simulating the filter's own linear model (with the delayed USBL fix as a clone), the
    estimation error's sample covariance matches the filter's P (NEES within 10 %)."""
    _, model = split
    rng = np.random.default_rng(0)
    F, G, Qd = filter_matrices(model, 5.0)
    T = clone_map(model.q)
    H, R = measurement_matrix(model.q, tuple(CHANNEL_STATES), STD)
    s = T @ np.zeros(model.q + 2)
    kf = KalmanFilter(model, 5.0, STD, np.zeros(6), np.eye(6) * 1e-12)
    Lq = np.linalg.cholesky(Qd + 1e-20 * np.eye(len(s)))
    nees = []
    for k in range(3000):
        s = T @ s  # the USBL trigger: the true clone is the true position now
        u = rng.normal(size=4) * 20.0
        s = F @ s + G @ u + Lq @ rng.standard_normal(len(s))
        y = H @ s + np.sqrt(np.diag(R)) * rng.standard_normal(H.shape[0])
        values, i = {}, 0
        for n in CHANNEL_STATES:
            m = len(CHANNEL_STATES[n])
            values[n] = y[i : i + m]
            i += m
        kf.predict(u)
        kf.update(values, clone=False)
        e = (s - kf.s)[:6]
        if k > 100:
            nees.append(e @ np.linalg.solve(kf.P[:6, :6], e))
        kf.s = T @ kf.s
        kf.P = T @ kf.P @ T.T
    assert np.mean(nees) == pytest.approx(6.0, rel=0.1)


@pytest.mark.parametrize("name", ["split-zoh", "direct-lqr"])
def test_kalman_estimate_tracks_the_plant(name):
    """On the MuJoCo plant (5 s from the default offset) the estimate stays within 4 sigma of the
    truth in X, Z, theta after the first cycle, and the filter runs at the design instants."""
    c = make_controller(name)
    sim = Simulator(c.vehicle, ideal_wrench=c.uses_ideal_wrench)
    sim.reset(np.array([0.3, 0.3, 0.087, 0, 0, 0]), -np.pi / 4, dict(c.steady_unit_rates))
    period = max(c.update_period, sim.dt)
    est = make_estimator("kalman", c, sim.model, period, seed=2)
    m = est.measure(sim)
    c.reset(m)
    n, k, nxt, i = int(5.0 / sim.dt), 0, 0, 0
    worst = 0.0
    while i < n:
        if i == nxt:
            if i:
                m = est.measure(sim)
                err = np.abs(m.state - sim.paper_state())[:3] / est.filter.state_std[:3]
                if m.t > 1.0 and abs(m.t - est.log.t[-1]) < 1e-9:  # a filter instant
                    worst = max(worst, float(err.max()))
            cmd = c.update(m)
            sim.apply_command(cmd)
            est.command(cmd, m.unit_angles)
            k += 1
            nxt = int(round(k * period / sim.dt))
        stop = min(nxt, n)
        sim.step(stop - i)
        i = stop
    log = est.log.arrays()
    step = np.diff(log["t"])
    assert np.allclose(step, c.cycle_s if name == "split-zoh" else period, atol=1e-9)
    assert worst < 4.0


def test_runner_records_the_estimate_and_truth_is_untouched():
    from odyssey_sim.closed_loop.runner import run_closed_loop

    truth = run_closed_loop(make_controller("split-zoh"), "default", duration=3.0)
    assert truth.trajectory.estimate.shape == (0, 6)
    assert truth.trajectory.meta["estimator"] == "truth"
    r = run_closed_loop(make_controller("split-zoh"), "noisy", duration=3.0, estimator="kalman")
    tr = r.trajectory
    np.testing.assert_allclose(tr.estimate_t, [0.0, 1.0, 2.0], atol=1e-9)
    assert tr.estimate.shape == (3, 6) and tr.innovation.shape == (3, 7)
    assert np.all(tr.estimate_std > 0)
    # at t = 1 s every channel delivered, including the USBL fix triggered at t = 0
    assert np.all(np.isfinite(tr.innovation[1]))
    thin = tr.rows(slice(0, None, 10))
    assert thin.estimate.shape == (3, 6)
    with pytest.raises(ValueError, match="estimator"):
        run_closed_loop(make_controller("split-zoh"), "default", duration=1.0, estimator="ekf")
