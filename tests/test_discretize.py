"""Tests for odyssey_sim.linear.discretize: closed forms against brute-force ODE integration."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from odyssey_sim.linear import discretize as dz

RTOL_ODE = 1e-12
ATOL_ODE = 1e-14


def random_system(seed: int, p: int, stable: bool) -> np.ndarray:
    """Random A with eigenvalue real parts all < 0 (stable) or at least one > 0 (unstable)."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(p, p))
    shift = np.max(np.linalg.eigvals(A).real)
    A = A - (shift + 0.3) * np.eye(p) if stable else A - (shift - 0.4) * np.eye(p)
    eig = np.linalg.eigvals(A).real
    assert (eig.max() < 0) if stable else (eig.max() > 0)
    return A


def brute_force_cycle(A, input_of_t, breaks, n_u, p):
    """(Phi, Gamma) by integrating xdot = A x + b(t) u over the cycle, column by column.

    ``input_of_t(t, j, seg)`` returns the (p,) input vector of channel ``j`` at time t during
    integration segment ``seg`` (zero outside its sub-interval). Integration restarts at every
    break point, so the discontinuities never fall inside a step.
    """

    def run(x0, j):
        x = np.array(x0, dtype=float)
        for seg, (t0, t1) in enumerate(zip(breaks[:-1], breaks[1:], strict=True)):

            def f(t, y, seg=seg):
                out = A @ y
                if j is not None:
                    out = out + input_of_t(t, j, seg)
                return out

            sol = solve_ivp(f, (t0, t1), x, method="DOP853", rtol=RTOL_ODE, atol=ATOL_ODE)
            x = sol.y[:, -1]
        return x

    Phi = np.column_stack([run(np.eye(p)[c], None) for c in range(p)])
    Gamma = np.column_stack([run(np.zeros(p), j) for j in range(n_u)])
    return Phi, Gamma


def piecewise_input(Bs, widths):
    """input_of_t for split-ZOH channels: column c of Bs[i] on during sub-interval i."""
    ends = np.cumsum(widths)
    chan = [(i, c) for i, B in enumerate(Bs) for c in range(np.asarray(B).shape[1])]

    def inp(t, j, seg):
        i, c = chan[j]
        return np.asarray(Bs[i])[:, c] if seg == i else np.zeros(np.asarray(Bs[i]).shape[0])

    return inp, np.concatenate(([0.0], ends)), len(chan)


def rel_err(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)


def printed_eq5(A, Bs, dt):
    """The paper's printed eq. 5: Γ' [e^{A(n-1)Δt} B_1 ... e^{AΔt} B_{n-1}  B_n] (misprint)."""
    n = len(Bs)
    Gp = dz._van_loan_hold(A, np.eye(A.shape[0]), dt / n)[1]  # ∫_0^{Δt/n} e^{As} ds
    return Gp @ np.hstack([expm(A * (n - 1 - i) * dt) @ B for i, B in enumerate(Bs)])


# ---- zoh ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1])
def test_zoh_matches_scipy_cont2discrete(seed):
    from scipy.signal import cont2discrete

    A = random_system(seed, 3, stable=bool(seed))
    B = np.random.default_rng(seed).normal(size=(3, 2))
    Phi, Gam = dz.zoh(A, B, 0.7)
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(3), np.zeros((3, 2))), 0.7, method="zoh")
    assert rel_err(Phi, Ad) < 1e-12 and rel_err(Gam, Bd) < 1e-12


@pytest.mark.parametrize("seed", [3, 4])
def test_split_zoh_n1_equals_zoh(seed):
    A = random_system(seed, 4, stable=seed == 3)
    B = np.random.default_rng(seed).normal(size=(4, 2))
    Phi, Gam = dz.split_zoh(A, [B], [1.3])
    Phi0, Gam0 = dz.zoh(A, B, 1.3)
    assert rel_err(Phi, Phi0) < 1e-12 and rel_err(Gam, Gam0) < 1e-12
    assert rel_err(Phi, expm(A * 1.3)) < 1e-12


# ---- split zoh vs ODE integration ------------------------------------------------------------
@pytest.mark.parametrize(
    ("seed", "stable", "widths"),
    [
        (10, True, [0.5, 0.5, 0.5, 0.5]),
        (11, False, [0.5, 0.5, 0.5, 0.5]),
        (12, True, [0.2, 0.9, 0.4]),
        (13, False, [0.7, 0.1, 0.3, 0.25, 0.15]),
        (14, False, [1.1, 0.9]),
    ],
)
@pytest.mark.slow
def test_split_zoh_matches_ode_and_printed_eq5_does_not(seed, stable, widths):
    rng = np.random.default_rng(seed)
    p = 4
    A = random_system(seed, p, stable)
    widths = np.array(widths)
    # mixed column counts, including a zero ("thrust off") matrix
    Bs = [rng.normal(size=(p, 1 + (i % 2))) for i in range(len(widths))]
    Bs[-1] = np.zeros((p, 1)) if len(widths) == 3 else Bs[-1]
    Phi, Gam = dz.split_zoh(A, Bs, widths)
    inp, breaks, n_u = piecewise_input(Bs, widths)
    Phi_ref, Gam_ref = brute_force_cycle(A, inp, breaks, n_u, p)
    assert Gam.shape == (p, sum(B.shape[1] for B in Bs))
    assert rel_err(Phi, Phi_ref) < 1e-9
    assert rel_err(Gam, Gam_ref) < 1e-9
    if len(set(widths.tolist())) == 1:  # printed eq. 5 is stated for even widths
        assert rel_err(printed_eq5(A, Bs, widths.sum()), Gam_ref) > 1e-2


def test_even_widths_closed_form_factor():
    """For even widths, Γ_i = Γ' e^{A (n-i) Δt/n} B_i (eq. 5 with the /n restored)."""
    A = random_system(20, 3, stable=False)
    rng = np.random.default_rng(20)
    Bs = [rng.normal(size=(3, 1)) for _ in range(4)]
    dt, n = 2.0, 4
    Gp = dz._van_loan_hold(A, np.eye(3), dt / n)[1]
    corrected = Gp @ np.hstack([expm(A * (n - 1 - i) * dt / n) @ B for i, B in enumerate(Bs)])
    assert rel_err(dz.split_zoh(A, Bs, dz.even_widths(dt, n))[1], corrected) < 1e-12


# ---- rotating thrust direction -----------------------------------------------------------------
def rotating_input(bc, bs, widths, alpha):
    ends = np.cumsum(widths)

    def inp(t, j, seg):
        if seg != j:
            return np.zeros(bc.shape[0])
        a = alpha(t)
        return bc * math.cos(a) + bs * math.sin(a)

    return inp, np.concatenate(([0.0], ends)), len(widths)


@pytest.mark.parametrize(("seed", "stable"), [(30, True), (31, False)])
@pytest.mark.slow
def test_rotating_constant_rate_matches_ode_and_quadrature(seed, stable):
    rng = np.random.default_rng(seed)
    p = 4
    A = random_system(seed, p, stable)
    bc, bs = rng.normal(size=p), rng.normal(size=p)
    widths = np.array([0.3, 0.6, 0.4, 0.7])
    alpha0 = 0.4
    Phi, Gam = dz.rotating_zoh_constant_rate(A, bc, bs, widths, alpha0=alpha0)
    alpha = dz.constant_rate_azimuth(widths.sum(), alpha0)
    inp, breaks, n_u = rotating_input(bc, bs, widths, alpha)
    Phi_ref, Gam_ref = brute_force_cycle(A, inp, breaks, n_u, p)
    assert rel_err(Phi, Phi_ref) < 1e-9
    assert rel_err(Gam, Gam_ref) < 1e-9
    # adaptive quadrature route agrees with the exact Van Loan route
    Phi_q, Gam_q = dz.rotating_zoh(A, bc, bs, widths, alpha)
    assert rel_err(Gam_q, Gam) < 1e-10 and rel_err(Phi_q, Phi) < 1e-12


@pytest.mark.slow
def test_rotating_sweep_matches_ode():
    rng = np.random.default_rng(40)
    A = random_system(40, 3, stable=False)
    bc, bs = rng.normal(size=3), rng.normal(size=3)
    widths = dz.even_widths(2.0, 4)
    alpha = dz.sweep_azimuth(2.0, 1.2)
    _, Gam = dz.rotating_zoh(A, bc, bs, widths, alpha)
    inp, breaks, n_u = rotating_input(bc, bs, widths, alpha)
    _, Gam_ref = brute_force_cycle(A, inp, breaks, n_u, 3)
    assert rel_err(Gam, Gam_ref) < 1e-9


def test_fixed_direction_inputs_are_the_paper_quarter_axes():
    bc, bs = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    Bs = dz.fixed_direction_inputs(bc, bs, dz.even_widths(1.0, 4))
    dirs = np.hstack(Bs)
    np.testing.assert_allclose(dirs, [[1, 0, -1, 0], [0, 1, 0, -1]], atol=1e-15)


def quarter_axis_gap(dt: float, n: int, at: float):
    """Gap between the frozen-direction split-ZOH model and the exact rotating one (vehicle-like
    planar double integrator with unit mass: x = [X, Z, Xdot, Zdot], b(α) = [0,0,cos α, sin α]).
    Returns (relative Γ difference, relative one-cycle prediction error for u = 1)."""
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 2] = A[3, 3] = -0.1
    bc, bs = np.array([0, 0, 1.0, 0]), np.array([0, 0, 0, 1.0])
    w = dz.even_widths(dt, n)
    _, G_exact = dz.rotating_zoh_constant_rate(A, bc, bs, w)
    _, G_apx = dz.split_zoh(A, dz.fixed_direction_inputs(bc, bs, w, at=at), w)
    u = np.ones(n)
    return rel_err(G_apx, G_exact), rel_err(G_apx @ u, G_exact @ u) if n > 1 else 0.0


@pytest.mark.slow
def test_quarter_axis_gap_is_quantified():
    """The paper's "slight discrepancies" (§4). Per quarter the exact forcing is
    ``w sinc(π/4) e^{iπ/4}`` (in the complex (x, z) plane) against the frozen start direction
    ``w``: a relative error ``|1 - sinc(π/4) e^{iπ/4}| = 0.73`` in the velocity forcing, 0.80
    in the whole Γ here. Freezing at the midpoint leaves only the sinc loss, 1 - 0.900 = 0.10
    (0.11 in Γ). The gap vanishes as n grows: first order in 1/n from the start point, second
    order from the midpoint."""
    gap4, pred4 = quarter_axis_gap(1.0, 4, at=0.0)
    forcing_start = abs(1 - math.sin(math.pi / 4) / (math.pi / 4) * np.exp(1j * math.pi / 4))
    assert forcing_start == pytest.approx(0.733, abs=1e-3)
    assert forcing_start < gap4 < 0.9
    gap4_mid, _ = quarter_axis_gap(1.0, 4, at=0.5)
    forcing_mid = 1 - math.sin(math.pi / 4) / (math.pi / 4)
    assert forcing_mid < gap4_mid < 0.15
    gaps = [quarter_axis_gap(1.0, n, at=0.0)[0] for n in (4, 8, 16, 32)]
    assert all(g2 < g1 for g1, g2 in zip(gaps, gaps[1:], strict=False))
    gaps_mid = [quarter_axis_gap(1.0, n, at=0.5)[0] for n in (8, 16, 32)]
    # start-point error is first order in 1/n, midpoint error second order
    assert gaps[3] / gaps[2] == pytest.approx(0.5, rel=0.1)
    assert gaps_mid[2] / gaps_mid[1] == pytest.approx(0.25, rel=0.1)
    assert pred4 > 0.5


def test_quarter_axis_one_cycle_state_prediction_error():
    """One cycle from a nonzero state with a nonzero input: the frozen-direction model's
    prediction differs from the exact rotating model, and the exact one matches ODE."""
    A = np.array([[0.0, 1.0], [-2.34, -0.05]])  # lightly damped mode, 1.53 rad/s
    bc, bs = np.array([0.0, 1.0]), np.array([0.0, 0.4])
    w = dz.even_widths(1.0, 4)
    x0, u = np.array([0.2, -0.1]), np.array([1.0, -0.5, 0.3, 0.8])
    Phi, G_exact = dz.rotating_zoh_constant_rate(A, bc, bs, w)
    _, G_apx = dz.split_zoh(A, dz.fixed_direction_inputs(bc, bs, w), w)
    alpha = dz.constant_rate_azimuth(1.0)
    ends = np.cumsum(w)

    def f(t, x, i):
        a = alpha(t)
        return A @ x + (bc * math.cos(a) + bs * math.sin(a)) * u[i]

    x = x0.copy()
    for i, (t0, t1) in enumerate(zip(np.concatenate(([0.0], ends[:-1])), ends, strict=True)):
        x = solve_ivp(f, (t0, t1), x, args=(i,), method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
    exact = Phi @ x0 + G_exact @ u
    approx = Phi @ x0 + G_apx @ u
    assert rel_err(exact, x) < 1e-9
    assert rel_err(approx, x) > 1e-2


# ---- bad input ----------------------------------------------------------------------
A2 = np.array([[0.0, 1.0], [-1.0, 0.0]])
B2 = np.array([[0.0], [1.0]])


@pytest.mark.parametrize(
    ("args", "kwargs", "match"),
    [
        ((A2, [], []), {}, "at least one input matrix"),
        ((A2, [B2, B2], [1.0, 0.0]), {}, "widths must all be > 0"),
        ((A2, [B2, B2], [1.0, -0.5]), {}, "widths must all be > 0"),
        ((A2, [B2, B2], [1.0, 1.0]), {"dt": 1.5}, "must sum to the cycle"),
        ((A2, [B2, B2], [1.0]), {}, "widths has 1 entries"),
        ((np.ones((2, 3)), [B2], [1.0]), {}, "A must be square"),
        ((A2, [np.ones((3, 1))], [1.0]), {}, r"Bs\[0\] must have 2 rows"),
        ((A2, [np.zeros((2, 0))], [1.0]), {}, "at least one column"),
        (
            (np.array([[np.nan, 0], [0, 0]]), [B2], [1.0]),
            {},
            "A must be a finite real matrix, got NaN or inf",
        ),
        ((A2, [np.array([[np.inf], [0]])], [1.0]), {}, "NaN or inf"),
        ((A2, [B2], [np.nan]), {}, "widths contains NaN"),
        ((A2, B2, [1.0]), {}, "sequence of input matrices"),
    ],
)
def test_split_zoh_bad_input(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        dz.split_zoh(*args, **kwargs)


@pytest.mark.parametrize("dt", [0.0, -1.0, float("nan"), float("inf")])
def test_zoh_bad_dt(dt):
    with pytest.raises(ValueError, match="dt must be a finite number > 0"):
        dz.zoh(A2, B2, dt)


def test_zoh_agrees_with_control_sample_system():
    sysd = control.sample_system(control.ss(A2, B2, np.eye(2), np.zeros((2, 1))), 0.9, "zoh")
    Phi, Gam = dz.zoh(A2, B2, 0.9)
    np.testing.assert_allclose(Phi, sysd.A, rtol=0, atol=1e-15)
    np.testing.assert_allclose(Gam, sysd.B, rtol=0, atol=1e-15)


def test_even_widths_bad_n():
    with pytest.raises(ValueError, match="n .* must be an integer >= 1"):
        dz.even_widths(1.0, 0)
