"""Predicted vs measured noise rejection (odyssey_sim.studies.noise, odyssey-sim noise)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.registry import make_controller
from odyssey_sim.studies import noise


@pytest.mark.parametrize("vehicle", ["odyssey4", "odyssey4-twin", "csad"])
@pytest.mark.slow
def test_truth_prediction_matches_linear_monte_carlo(vehicle):
    """The Lyapunov std of every held DOF of the split-ZOH design loop equals that of a long
    simulation of the same discrete loop (x, delay states, held disturbance, state noise)
    within 5 %."""
    c = make_controller("split-zoh", vehicle=vehicle)
    sc = get_scenario("noisy")
    pred, bw, sens, h = noise.predict(c, "truth", sc, 5.0)
    assert tuple(pred) == c.held_dofs
    Phi, Gamma, Gw, Kz, Kd, q, lifted, _ = noise._design_loop(c, c.update_period)
    n, nd = c.n, Kd.shape[1]
    S = noise._noise_map(c.held_dofs, q)
    rng = np.random.default_rng(5)
    x, d = np.zeros(q), np.zeros(nd)
    xs = []
    std_n = np.asarray(sc.noise_std)
    for _ in range(40000):
        u = -(Kz @ (x + S @ (std_n * rng.standard_normal(6)))) - Kd @ d
        x = Phi @ x + Gamma @ u + Gw @ (5.0 * rng.standard_normal(Gw.shape[1]))
        d = u[[j * n + n - 1 for j in range(nd)]]
        xs.append(x[: len(c.held_dofs)].copy())
    sim_std = np.std(np.array(xs[200:]), axis=0)
    np.testing.assert_allclose(sim_std, [pred[k] for k in c.held_dofs], rtol=0.05)
    assert h == c.cycle_s and bw > 0
    # a constant push along a translational DOF moves the vehicle along it: positive m/N
    assert set(sens) == {d for d in c.held_dofs if d in ("X", "Y", "Z")}
    assert all(v > 0 for v in sens.values())


@pytest.mark.slow
def test_kalman_prediction_matches_linear_monte_carlo():
    """The periodic Lyapunov prediction with the multi-rate filter in the loop equals a long
    simulation of the same linear loop, built independently of it from the runtime pieces
    (the filter's exact sub-step maps as the plant, the runtime filter on the sensor schedule,
    the split-ZOH design's own levels at each cycle), within 10 % for X, Z, theta and their
    estimation errors (X's estimation error is correlated over ~8 cycles, so the 2900
    cycles are ~360 independent samples: a 1-sigma sampling error of ~4 % on its std; the
    bound is 2.5 sigma)."""
    import math

    from odyssey_sim.closed_loop.estimation import plant_model
    from odyssey_sim.closed_loop.sensors import CHANNEL_STATES, NAV_SUITE
    from odyssey_sim.linear.estimator import (
        MultiRateKalmanFilter,
        SubstepMaps,
        clone_map,
        measurement_matrix,
    )

    c = make_controller("split-zoh")
    kp = noise.kalman_prediction(c, 5.0)
    assert kp.event_s == pytest.approx(0.01) and kp.h == 1.0
    pm, keys = plant_model(c)
    maps = SubstepMaps(pm)
    std = {n: NAV_SUITE.channel(n).std for n in CHANNEL_STATES}
    rng = np.random.default_rng(8)
    T, ds = clone_map(pm), pm.d_slice
    kf = MultiRateKalmanFilter(pm, std, 5.0, np.zeros(pm.q), np.eye(pm.q) * 1e-6)
    s = np.zeros(pm.q)
    omega = c.steady_unit_rates[keys[0].name]
    alpha0 = c.steady_unit_angles[keys[0].name]
    Q = maps.noise(0.01)
    u, delay, level = np.zeros(c.n), 0.0, 0.0
    xs, errs = [], []
    for k in range(3000):
        for j in range(100):
            t = k + j * 0.01
            due = ["attitude", "gyro"] + ["depth"] * (j % 10 == 0) + ["dvl"] * (j % 20 == 0)
            due += ["usbl"] * (j == 30)
            chans = tuple(n for n in CHANNEL_STATES if n in due)
            H, R = measurement_matrix(pm, chans, std)
            y = H @ s + np.sqrt(np.diag(R)) * rng.standard_normal(H.shape[0])
            values, i = {}, 0
            for n in chans:
                m = len(CHANNEL_STATES[n])
                values[n] = y[i : i + m]
                i += m
            kf.update(values)
            if j == 0:
                if k >= 100:
                    xs.append(s[:3].copy())
                    errs.append(s[:3] - kf.s[:3])
                s = T @ s
                kf.clone()
            if j % 25 == 0:
                if j == 0:
                    u = c.design.levels(kf.state, delay)
                    delay = float(u[-1])
                level = float(u[j // 25])
                s[ds] = 5.0 * rng.standard_normal(pm.r)
                kf.reset_disturbance()
            F, G = maps.transition(0.01, [alpha0 + omega * t], [omega])
            s = F @ s + G @ [level]
            kf.predict(F, G, Q, [level])
    xs, errs = np.array(xs), np.array(errs)
    dofs = ("X", "Z", "theta")
    np.testing.assert_allclose(np.std(xs, axis=0), [kp.std[d] for d in dofs], rtol=0.1)
    np.testing.assert_allclose(np.std(errs, axis=0), [kp.error_std[d] for d in dofs], rtol=0.1)
    assert not math.isnan(kp.filter_std["X"])


@pytest.mark.slow
def test_noise_cli_json_keys(tmp_path):
    out = tmp_path / "noise.json"
    r = subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "noise", "--duration", "45", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    for key in ("predicted_std", "measured_std"):
        assert set(data[key]) == {"X", "Z", "theta"}
        assert all(v > 0 for v in data[key].values())
    assert data["bandwidth_rad_s"] > 0 and data["disturbance_std_N"] == 5.0
    assert data["vehicle"] == "odyssey4" and data["dofs"] == ["X", "Z", "theta"]


@pytest.mark.slow
def test_noise_cli_vehicle_keys_every_held_dof(tmp_path):
    """``noise --vehicle csad`` predicts and measures X, Y, psi (the vessel's held DOFs)."""
    out = tmp_path / "noise.json"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "odyssey_sim.cli",
            "noise",
            "--vehicle",
            "csad",
            "--duration",
            "45",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    for key in ("predicted_std", "measured_std", "ratio_measured_to_predicted"):
        assert set(data[key]) == {"X", "Y", "psi"}
        assert all(v > 0 for v in data[key].values())
    assert data["vehicle"] == "csad" and set(data["sensitivity_m_per_N"]) == {"X", "Y"}


@pytest.mark.slow
def test_kalman_prediction_covers_direct_lqr_and_refuses_nonlinear():
    sc = get_scenario("noisy")
    pred, _, _, h = noise.predict(make_controller("direct-lqr"), "kalman", sc, 5.0)
    assert set(pred) == {"X", "Z", "theta"} and all(v > 0 for v in pred.values())
    with pytest.raises(ValueError, match="prediction"):
        noise.predict(make_controller("nonlinear-thruster"), "kalman", sc, 5.0)


@pytest.mark.slow
def test_kalman_prediction_uses_the_runs_filter_whatever_the_true_disturbance():
    """Every ``--estimator kalman`` run builds its filter for the default 5 N held
    disturbance, so the prediction's filter must be that one at any true disturbance: its
    own std is the same at 0, 5 and 15 N, while the true loop's std grows with the
    disturbance (more force, more motion). At 0 N (sensor noise alone, as on ``noisy``) a
    filter designed for the true disturbance would have no process noise at all."""
    c = make_controller("split-zoh")
    kps = {w: noise.kalman_prediction(c, w) for w in (0.0, 5.0, 15.0)}
    for w in (0.0, 15.0):
        for d in ("X", "Z", "theta"):
            assert kps[w].filter_std[d] == pytest.approx(kps[5.0].filter_std[d], rel=1e-9)
    for d in ("X", "Z", "theta"):
        assert kps[0.0].std[d] < kps[5.0].std[d] < kps[15.0].std[d]
    # at 5 N the filter is matched: its error prediction is its own P (to the model-error
    # moment, which X and Z hardly see)
    assert kps[5.0].error_std["X"] == pytest.approx(kps[5.0].filter_std["X"], rel=0.02)


def test_default_disturbance_scales_with_the_vehicles_thrust():
    """5 N on Odyssey IV (and its twin: the same 300 N in all), 1/60 of the total thrust
    elsewhere: CSAD's six 1.5 N units give 0.15 N."""
    from odyssey_sim.vehicles.catalog import get_vehicle

    assert noise.default_disturbance(get_vehicle("odyssey4")) == pytest.approx(5.0, rel=1e-12)
    assert noise.default_disturbance(get_vehicle("odyssey4-twin")) == pytest.approx(5.0)
    assert noise.default_disturbance(get_vehicle("csad")) == pytest.approx(0.15)


@pytest.mark.parametrize(
    "vehicle, integral", [("supply", True), ("supply", False), ("csad", False), ("otter", True)]
)
def test_dp_allocation_prediction_is_the_continuous_design_loop(vehicle, integral):
    """The vessel loop of dp-allocation (with its integral action where on), sampled at its
    call period ``h`` with the disturbance held per call and the integrator stepped by Euler,
    against the continuous Lyapunov equation of the same loop, ``A_cl Σ + Σ A_clᵀ + B_w (σ² h)
    B_wᵀ = 0`` (a held white force of variance σ² over ``h`` has intensity σ² h; ``ż = q``):
    two computations that agree when ``h`` is far below the loop's time constants (here
    h ω_max < 0.1), to a few per cent."""
    from scipy.linalg import solve_continuous_lyapunov

    c = make_controller("dp-allocation", vehicle=vehicle, integral=integral)
    assert (c.integral_time is not None) == integral
    sigma = 2.0
    pred, bw, _, h = noise.predict(c, "truth", get_scenario("default"), sigma)
    A, B = np.asarray(c.model.A), np.asarray(c.model.force_input)
    U = np.asarray(c.basis)
    A_cl = A - B @ U @ np.asarray(c.K)
    dofs = c.held_dofs
    d, n = len(dofs), A.shape[0]
    if integral:  # [x; z], z' = q
        r = U.shape[1]
        A_cl = np.block(
            [[A_cl, -B @ U @ np.asarray(c.K_i)], [U.T @ np.eye(d, n), np.zeros((r, r))]]
        )
        B = np.vstack([B, np.zeros((r, B.shape[1]))])
    assert h * np.max(np.abs(np.linalg.eigvals(A_cl))) < 0.1
    Bw = B[:, [dofs.index(d) for d in dofs if d in ("X", "Y", "Z")]]
    S = solve_continuous_lyapunov(A_cl, -(sigma**2) * h * Bw @ Bw.T)
    expect = np.sqrt(np.diag(S)[: len(dofs)])
    excited = expect > 1e-9 * expect.max()  # the Otter's yaw: no noise or force reaches it
    assert excited.sum() >= 1
    np.testing.assert_allclose(
        np.array([pred[d] for d in dofs])[excited], expect[excited], rtol=0.05
    )


def test_a_dof_the_noises_do_not_reach_has_no_ratio():
    r = noise.NoiseResult(
        controller="c",
        estimator="truth",
        scenario="s",
        disturbance_std_N=1.0,
        duration_s=60.0,
        predicted_std={"X": 0.01, "psi": 1e-21},
        measured_std={"X": 0.011, "psi": 1e-19},
        bandwidth_rad_s=1.0,
        sensitivity_m_per_N={"X": 0.1},
        samples=100,
        period_s=0.02,
        dofs=("X", "psi"),
    )
    assert r.ratio["X"] == pytest.approx(1.1)
    assert r.to_json()["ratio_measured_to_predicted"] == {"X": pytest.approx(1.1), "psi": None}
