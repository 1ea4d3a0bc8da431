"""The multi-rate Kalman filter (odyssey_sim.linear.estimator) and its use in the loop
(odyssey_sim.closed_loop.estimation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad_vec, solve_ivp

from odyssey_sim.closed_loop.estimation import make_estimator, plant_model
from odyssey_sim.closed_loop.sensors import CHANNEL_STATES, NAV_SUITE
from odyssey_sim.linear.estimator import (
    InputChannel,
    MultiRateKalmanFilter,
    PlantModel,
    SubstepMaps,
    clone_map,
    measurement_matrix,
)
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.registry import make_controller

STD = {n: NAV_SUITE.channel(n).std for n in CHANNEL_STATES}


@pytest.fixture(scope="module")
def split_model():
    c = make_controller("split-zoh")
    pm, keys = plant_model(c)
    return c, pm, keys


def _continuous_rhs(pm: PlantModel, u, alpha0, rates):
    """The continuous model of the module docstring on [x; f; d] (no white noise)."""
    p, lag = pm.p, pm.lagged

    def rhs(t, y):
        x, f, d = y[:p], y[p : p + len(lag)], y[p + len(lag) :]
        dx = pm.A @ x + pm.Bd @ d
        df = np.zeros(len(lag))
        for c, ch in enumerate(pm.channels):
            a = alpha0[c] + rates[c] * t
            b = ch.Bc * math.cos(a) + ch.Bs * math.sin(a)
            if ch.tau > 0:
                i = lag.index(c)
                dx += b * f[i]
                df[i] = (u[c] - f[i]) / ch.tau
            else:
                dx += b * u[c]
        return np.concatenate((dx, df, np.zeros(len(d))))

    return rhs


def test_substep_maps_are_the_exact_solution(split_model):
    """F s + G u over a 0.25 s sub-step (rotating unit, force lag, held disturbance, a channel
    without lag) equals solve_ivp of the continuous model to 1e-9."""
    _, pm0, _ = split_model
    ch = pm0.channels[0]
    pm = PlantModel(
        pm0.A,
        (ch, InputChannel(ch.Bs * 0.5, ch.Bc * 0.3, 0.0)),
        pm0.Bd,
        pm0.Bn,
        pm0.Wn,
    )
    maps = SubstepMaps(pm)
    rng = np.random.default_rng(3)
    w, alphas, rates, u = 0.25, [0.4, -1.1], [2 * math.pi, 0.7], np.array([30.0, -12.0])
    F, G = maps.transition(w, alphas, rates)
    s0 = rng.normal(size=pm.q) * 0.1
    s0[pm.p] = 17.0  # the lagged force (N)
    sol = solve_ivp(
        _continuous_rhs(pm, u, alphas, rates),
        (0.0, w),
        s0[: pm.q - 2],
        rtol=1e-12,
        atol=1e-14,
        method="DOP853",
    )
    got = F @ s0 + G @ u
    np.testing.assert_allclose(got[: pm.q - 2], sol.y[:, -1], rtol=1e-9, atol=1e-11)
    np.testing.assert_array_equal(got[pm.q - 2 :], s0[pm.q - 2 :])  # the clone is held


@pytest.mark.slow
def test_substep_noise_is_the_integral(split_model):
    """Q of a sub-step equals ∫ e^{As} B_n W_n B_nᵀ e^{Aᵀs} ds (quadrature) on the x block."""
    from scipy.linalg import expm

    _, pm, _ = split_model
    w = 0.01
    Q = SubstepMaps(pm).noise(w)
    Wc = pm.Bn @ pm.Wn @ pm.Bn.T
    ref, _ = quad_vec(lambda s: expm(pm.A * s) @ Wc @ expm(pm.A.T * s), 0.0, w, epsrel=1e-12)
    np.testing.assert_allclose(Q[:6, :6], ref, rtol=1e-9, atol=1e-20)
    assert np.all(Q[6:] == 0.0) and np.all(Q[:, 6:] == 0.0)


@pytest.mark.slow
def test_filter_is_consistent_on_its_own_model(split_model):
    """Simulating the filter's own model at the sensor epochs (100 Hz IMU, 10 Hz depth, 5 Hz
    DVL, the USBL fix 0.3 s after its 1 Hz trigger; the disturbance redrawn every 0.25 s), the
    estimation error's NEES averages 6 (the paper state's dimension) within 10 %."""
    c, pm, _ = split_model
    maps = SubstepMaps(pm)
    rng = np.random.default_rng(0)
    T = clone_map(pm)
    ds = pm.d_slice
    s = np.zeros(pm.q)
    P0 = np.eye(pm.q) * 1e-10
    kf = MultiRateKalmanFilter(pm, STD, 5.0, s, P0)
    kf.reset_disturbance()
    s[ds] = 5.0 * rng.standard_normal(pm.r)
    omega = 2 * math.pi
    Lq = None
    nees = []
    for j in range(1, 6001):  # 60 s at 10 ms
        t_prev = (j - 1) * 0.01
        F, G = maps.transition(0.01, [omega * t_prev], [omega])
        Q = maps.noise(0.01)
        if Lq is None:
            Lq = np.linalg.cholesky(Q[:6, :6] + 1e-30 * np.eye(6))
        u = np.array([40.0 * math.sin(0.3 * t_prev)])
        s = F @ s + G @ u
        s[:6] += Lq @ rng.standard_normal(6)
        kf.predict(F, G, Q, u)
        t = round(j * 0.01, 9)
        due = ["attitude", "gyro"]
        if j % 10 == 0:
            due.append("depth")
        if j % 20 == 0:
            due.append("dvl")
        if j % 100 == 30:
            due.append("usbl")
        H, R = measurement_matrix(pm, tuple(n for n in CHANNEL_STATES if n in due), STD)
        y = H @ s + np.sqrt(np.diag(R)) * rng.standard_normal(H.shape[0])
        values, i = {}, 0
        for n in CHANNEL_STATES:
            if n in due:
                k = len(CHANNEL_STATES[n])
                values[n] = y[i : i + k]
                i += k
        kf.update(values)
        if j % 100 == 0:  # the USBL trigger: the true clone is the true position now
            s = T @ s
            kf.clone()
        if j % 25 == 0:  # a controller command: a new held disturbance
            s[ds] = 5.0 * rng.standard_normal(pm.r)
            kf.reset_disturbance()
        if t > 5.0:
            e = (s - kf.s)[:6]
            nees.append(e @ np.linalg.solve(kf.P[:6, :6], e))
    assert np.mean(nees) == pytest.approx(6.0, rel=0.1)


@pytest.mark.parametrize("name", ["split-zoh", "direct-lqr"])
@pytest.mark.slow
def test_kalman_estimate_tracks_the_plant(name):
    """On the MuJoCo plant (5 s from the default offset) the estimate stays within 4 sigma of the
    truth in X, Z, theta after the first second, updated at every 100 Hz IMU sample."""
    from odyssey_sim.closed_loop.runner import run_closed_loop

    r = run_closed_loop(make_controller(name), "default", duration=5.0, estimator="kalman")
    tr = r.trajectory
    idx = np.searchsorted(tr.t, tr.estimate_t - 1e-9)
    err = np.abs(tr.estimate - tr.state[idx])[:, :3] / tr.estimate_std[:, :3]
    keep = tr.estimate_t > 1.0
    assert err[keep].max() < 4.0
    np.testing.assert_allclose(np.diff(tr.estimate_t), 0.01, atol=1e-9)


@pytest.mark.slow
def test_runner_records_the_estimate_and_truth_is_untouched():
    from odyssey_sim.closed_loop.runner import run_closed_loop

    truth = run_closed_loop(make_controller("split-zoh"), "default", duration=3.0)
    assert truth.trajectory.estimate.shape == (0, 6)
    assert truth.trajectory.meta["estimator"] == "truth"
    r = run_closed_loop(make_controller("split-zoh"), "noisy", duration=2.0, estimator="kalman")
    tr = r.trajectory
    # every IMU sample (100 Hz, t = 0 .. 1.99 s: the run ends at 2 s) is an event, though the
    # controller runs at 4 Hz
    assert tr.estimate.shape == (200, 6) and tr.innovation.shape == (200, 7)
    np.testing.assert_allclose(tr.estimate_t[:3], [0.0, 0.01, 0.02], atol=1e-9)
    assert np.all(tr.estimate_std > 0)
    names = ("depth", "attitude", "gyro", "dvl", "usbl")
    col = {n: i for i, n in enumerate(["depth", "attitude", "gyro", "dvl", "dvl", "usbl", "usbl"])}
    got = {n: int(np.sum(np.isfinite(tr.innovation[1:, col[n]]))) for n in names}
    # after the starting fix: 199 IMU samples, 19 depth, 9 DVL, the fixes of t = 0 and 1 s
    assert got == {"depth": 19, "attitude": 199, "gyro": 199, "dvl": 9, "usbl": 2}
    usbl_t = tr.estimate_t[1:][np.isfinite(tr.innovation[1:, col["usbl"]])]
    np.testing.assert_allclose(usbl_t, [0.3, 1.3], atol=1e-9)
    with pytest.raises(ValueError, match="estimator"):
        run_closed_loop(make_controller("split-zoh"), "default", duration=1.0, estimator="ekf")


def test_kalman_needs_the_vertical_plane():
    """The navigation suite measures X, Z, theta: a controller holding other DOFs is refused
    with a message naming them."""
    c = make_controller("split-zoh", vehicle="csad")
    sim = Simulator(c.vehicle)
    with pytest.raises(ValueError, match="X, Y, psi"):
        make_estimator("kalman", c, sim.model, c.update_period)


def test_twin_units_are_two_lagged_channels():
    c = make_controller("split-zoh", vehicle="odyssey4-twin")
    pm, keys = plant_model(c)
    assert [k.name for k in keys] == [u.name for u in c.vehicle.azimuth_units]
    assert len(pm.lagged) == 2 and pm.q == 6 + 2 + 2 + 2
    off, _ = plant_model(c, thrust_lag=False)
    assert off.lagged == () and off.q == 6 + 2 + 2


@pytest.mark.slow
def test_filter_covariance_agrees_with_the_plant_error():
    """Over a long hover run on the MuJoCo plant (the noise study's 5 N held disturbance, the
    paper's split-ZOH), the measured std of the estimation error at the cycle instants is
    within 0.8-1.25 of the filter's own std, per DOF (X, Z, theta)."""
    from odyssey_sim.closed_loop.scenarios import get_scenario
    from odyssey_sim.studies import noise

    c = make_controller("split-zoh")
    _, _, _, est = noise.measure_all(c, "kalman", get_scenario("noisy"), 5.0, 330.0, seed=3)
    for d in ("X", "Z", "theta"):
        ratio = est["measured"][d] / est["filter"][d]
        assert 0.8 <= ratio <= 1.25, (d, ratio)
