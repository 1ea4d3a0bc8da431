"""The lifted cycle model with the thrust lag (odyssey_sim.linear.lag) and the lag-aware design."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from odyssey_sim.linear.discretize import (
    even_widths,
    fixed_direction_inputs,
    rotating_zoh_constant_rate,
)
from odyssey_sim.linear.lag import lag_state_update, lagged_rotating_zoh, lagged_split_zoh
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.vehicles.odyssey4 import odyssey4

TAU = odyssey4().azimuth_units[0].thrusters[0].time_constant


def _model():
    unit = odyssey4().azimuth_units[0]
    m = hover_linear_model(point=unit.axis_point)
    return m.A, m.B[:, :1], m.B[:, 1:]


def _ode_cycle(A, Bc, Bs, z0, levels, widths, tau, alpha):
    """Integrate the continuous lagged system over one cycle with solve_ivp (rtol 1e-12)."""
    p = A.shape[0]
    z = np.asarray(z0, dtype=float)
    t0 = 0.0
    for u, w in zip(levels, widths, strict=True):

        def rhs(t, s, u=u):
            a = alpha(t)
            b = Bc[:, 0] * math.cos(a) + Bs[:, 0] * math.sin(a)
            return np.concatenate((A @ s[:p] + b * s[p], [(u - s[p]) / tau]))

        sol = solve_ivp(rhs, (t0, t0 + w), z, method="DOP853", rtol=1e-12, atol=1e-14)
        z = sol.y[:, -1]
        t0 += w
    return z


@pytest.mark.parametrize("n,alpha0", [(4, -math.pi / 4), (3, 0.3), (1, 0.0)])
def test_lagged_rotating_model_matches_ode(n, alpha0):
    A, Bc, Bs = _model()
    cycle = 1.0
    widths = even_widths(cycle, n)
    omega = 2 * math.pi / cycle
    Phi, Gam = lagged_rotating_zoh(A, Bc, Bs, widths, TAU, alpha0=alpha0, rate=omega)
    rng = np.random.default_rng(3)
    for _ in range(3):
        z0 = np.concatenate((rng.normal(size=6) * [0.3, 0.3, 0.1, 0.1, 0.1, 0.05], [40.0]))
        u = rng.normal(size=n) * 80.0
        ref = _ode_cycle(A, Bc, Bs, z0, u, widths, TAU, lambda t: alpha0 + omega * t)
        got = Phi @ z0 + Gam @ u
        assert np.max(np.abs(got - ref)) < 1e-9 * max(1.0, np.abs(ref).max())


def test_lagged_quarter_model_matches_ode():
    A, Bc, Bs = _model()
    widths = even_widths(1.0, 4)
    dirs = fixed_direction_inputs(Bc, Bs, widths)
    Phi, Gam = lagged_split_zoh(A, dirs, widths, TAU)
    z0 = np.array([0.3, 0.2, 0.05, 0.0, 0.01, 0.0, -20.0])
    u = np.array([50.0, -30.0, 10.0, 70.0])
    angles = [0.0, math.pi / 2, math.pi, 3 * math.pi / 2]
    ref = _ode_cycle(A, Bc, Bs, z0, u, widths, TAU, lambda t: angles[min(int(t / 0.25), 3)])
    assert np.max(np.abs(Phi @ z0 + Gam @ u - ref)) < 1e-9 * np.abs(ref).max()


def test_lag_row_is_the_first_order_filter():
    """f[k+1] = e^{-Δt/τ} f[k] + Σ_i (e^{-(Δt - t_i)/τ} - e^{-(Δt - t_{i-1})/τ}) u_i, and no
    dependence on x (a sign/structure check independent of the Van Loan blocks)."""
    A, Bc, Bs = _model()
    widths = even_widths(1.0, 4)
    Phi, Gam = lagged_rotating_zoh(A, Bc, Bs, widths, TAU, alpha0=-math.pi / 4)
    a, g = lag_state_update(Phi, Gam)
    assert np.abs(Phi[-1, :6]).max() < 1e-15
    assert a == pytest.approx(math.exp(-1.0 / TAU), rel=1e-12)
    ends = np.cumsum(widths)
    expected = np.exp(-(1.0 - ends) / TAU) - np.exp(-(1.0 - (ends - widths)) / TAU)
    np.testing.assert_allclose(g, expected, rtol=1e-10, atol=1e-15)


def test_vanishing_lag_recovers_the_unlagged_model():
    """τ -> 0: the lagged Γ_z converges to the rotating-ZOH Γ (error O(τ))."""
    A, Bc, Bs = _model()
    widths = even_widths(1.0, 4)
    _, G0 = rotating_zoh_constant_rate(A, Bc, Bs, widths, alpha0=-math.pi / 4)
    errs = []
    for tau in (1e-3, 1e-4):
        _, Gz = lagged_rotating_zoh(A, Bc, Bs, widths, tau, alpha0=-math.pi / 4)
        errs.append(np.abs(Gz[:6] - G0).max() / np.abs(G0).max())
    assert errs[1] < errs[0] / 5 and errs[1] < 1e-3


def test_bad_tau():
    A, Bc, Bs = _model()
    with pytest.raises(ValueError, match="tau"):
        lagged_rotating_zoh(A, Bc, Bs, even_widths(1.0, 4), 0.0)


# ---- the lag-aware split-ZOH design ------------------------------------------------------------
def test_controller_lagged_model_reduces_to_the_design_model():
    """The controller's lagged model (small tau) tends to its lag-free lifted model: the same
    frames and phases in both constructions (lifted.py and lag.py)."""
    from odyssey_sim.registry import make_controller

    plain = make_controller("split-zoh")
    lagged = make_controller("split-zoh", lag_in_design=True)
    assert lagged.Phi.shape == (7, 7) and lagged.K.shape == (4, 8)
    cols = plain.model.units[0]
    _, Gz = lagged_rotating_zoh(
        plain.model.A,
        cols.Bc[:, None],
        cols.Bs[:, None],
        even_widths(1.0, 4),
        1e-5,
        alpha0=plain.azimuths[0].alpha0,
    )
    np.testing.assert_allclose(
        Gz[:6], plain.Gamma, rtol=1e-3, atol=1e-4 * np.abs(plain.Gamma).max()
    )
    # the lag-free default is untouched by the option's existence
    assert plain.lag_states == 0 and plain.K.shape == (4, 7)


@pytest.mark.slow
def test_lag_in_design_closes_the_model_gap_on_mujoco():
    """Model vs MuJoCo at the sample instants (RMS over 20 cycles, fraction of the offset):
    X 9.8 % (lag-free design) -> 1.0 % with the lag in the design (1.6 % for the
    lag_compensation heuristic); settling X/Z/theta 13.5/10.7/24.5 -> 7.6/11.6/16.7 s: X and
    theta much faster, heave 0.9 s slower."""
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    out = {}
    for opts in ({}, {"lag_in_design": True}):
        c = make_controller("split-zoh", **opts)
        r = run_closed_loop(c, "default", duration=30.0)
        xs = np.array([h[1] for h in c.history])
        rel = (c.predict(xs[0], len(xs) - 1) - xs)[:21, :3] / np.array([0.3, 0.3, 0.0872665])
        out[bool(opts)] = (np.sqrt(np.mean(rel**2, axis=0)), r.metrics)
    (gap0, m0), (gap1, m1) = out[False], out[True]
    assert gap0[0] > 0.08 and gap1[0] < 0.02
    assert np.all(gap1 <= gap0 + 1e-3)
    for s in ("X", "theta"):
        assert m1["settling_time_s"][s] < 0.8 * m0["settling_time_s"][s]
    assert m1["settling_time_s"]["Z"] < 1.15 * m0["settling_time_s"]["Z"]


def test_quarter_start_warns_unstable_on_exact_model():
    from odyssey_sim.registry import make_controller

    with pytest.warns(UserWarning, match="unstable on the exact rotating model"):
        c = make_controller("split-zoh", design="quarter", phase="start")
    # measured 1.021 (1.024 before the plant/design damping split): unstable, not marginal
    assert 1.01 < c.describe()["exact_model_spectral_radius"] < 1.05
    # the default (exact) design is its own exact model: the same radius as its poles
    d = make_controller("split-zoh").describe()
    assert d["exact_model_spectral_radius"] == pytest.approx(max(d["closed_loop_pole_moduli"]))
    assert d["lagged_model_spectral_radius"] > d["exact_model_spectral_radius"]


@pytest.mark.parametrize(
    "opts",
    [
        {"lag_in_design": True, "design": "quarter"},
        {"lag_in_design": True, "lag_compensation": True},
        {"lag_in_design": True, "sweep_amplitude": 1.0},
    ],
)
@pytest.mark.slow
def test_lag_in_design_refuses_what_it_does_not_model(opts):
    from odyssey_sim.registry import make_controller

    with pytest.raises(ValueError, match="lag_in_design"):
        make_controller("split-zoh", **opts)


@pytest.mark.slow
def test_monte_carlo_takes_the_lag_aware_design():
    """run_monte_carlo passes controller options to every run and to the design-time
    prediction (an 8-state loop: x, the force state f and the delay state)."""
    from odyssey_sim.studies.montecarlo import run_monte_carlo

    res = run_monte_carlo(
        ["split-zoh"],
        2,
        0,
        duration=2.0,
        workers=1,
        progress=False,
        options={"split-zoh": {"lag_in_design": True}},
    )
    assert len(res.split_zoh.scale) == 8
    assert np.all(res.split_zoh.schur_stable)
    with pytest.raises(ValueError, match="lag_in_design"):
        run_monte_carlo(
            ["split-zoh"],
            1,
            0,
            duration=1.0,
            workers=1,
            progress=False,
            options={"split-zoh": {"lag_in_design": 1}},
        )


@pytest.mark.parametrize("command", ["run", "sweep", "robustness"])
def test_lag_in_design_flag_on_the_commands(command, capsys):
    from odyssey_sim.cli.app import main

    assert main([command, "--help"]) == 0
    assert "--lag-in-design" in capsys.readouterr().out
    args = {"run": ["--controller", "direct-lqr"], "sweep": ["--controller", "nonlinear-thruster"]}
    args["robustness"] = ["--controllers", "direct-lqr"]
    assert (
        main(
            [command, *args[command], "--lag-in-design", "--no-rrd"][
                : None if command == "run" else -1
            ]
        )
        == 2
    )
    assert "--lag-in-design" in capsys.readouterr().err
