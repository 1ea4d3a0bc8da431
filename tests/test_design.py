"""Tests for odyssey_sim.linear.design: LQR wrappers and the eq. 8 thrust-change penalty."""

from __future__ import annotations

import control
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from odyssey_sim.linear import design, discretize


def oscillator():
    return np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([[0.0], [1.0]])


def dare_residual(Phi, G, Q, R, N, S):
    """Residual of S = ΦᵀSΦ - (ΦᵀSΓ + N)(ΓᵀSΓ + R)⁻¹(ΓᵀSΦ + Nᵀ) + Q (written out by hand)."""
    M = Phi.T @ S @ G + N
    return Phi.T @ S @ Phi - M @ np.linalg.solve(G.T @ S @ G + R, M.T) + Q - S


def care_residual(A, B, Q, R, N, S):
    M = S @ B + N
    return A.T @ S + S @ A - M @ np.linalg.solve(R, M.T) + Q


# ---- regulators ---------------------------------------------------------------------------
def test_lqr_scalar_integrator_closed_form():
    """ẋ = u, Q = q, R = r: S = sqrt(q r), K = sqrt(q / r), pole -sqrt(q / r)."""
    res = design.lqr([[0.0]], [[1.0]], [[4.0]], [[1.0]])
    assert res.K[0, 0] == pytest.approx(2.0)
    assert res.S[0, 0] == pytest.approx(2.0)
    assert res.poles[0].real == pytest.approx(-2.0)
    assert res.dt is None


def test_dlqr_scalar_closed_form():
    """x+ = x + u, Q = R = 1: S² - S - 1 = 0 → S = golden ratio, K = S/(S+1)."""
    res = design.dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    phi = (1 + 5**0.5) / 2
    assert res.S[0, 0] == pytest.approx(phi)
    assert res.K[0, 0] == pytest.approx(phi / (phi + 1))


@pytest.mark.parametrize("seed", range(3))
def test_lqr_and_dlqr_with_cross_weight_solve_riccati(seed):
    rng = np.random.default_rng(seed)
    p, m = 4, 2
    A = rng.normal(size=(p, p))
    B = rng.normal(size=(p, m))
    L = rng.normal(size=(p + m, p + m))
    W = L @ L.T + 0.1 * np.eye(p + m)  # joint weight PD → valid (Q, R, N)
    Q, N, R = W[:p, :p], W[:p, p:], W[p:, p:]
    c = design.lqr(A, B, Q, R, N)
    assert np.abs(care_residual(A, B, Q, R, N, c.S)).max() < 1e-8 * np.abs(c.S).max()
    np.testing.assert_allclose(c.K, np.linalg.solve(R, B.T @ c.S + N.T), rtol=1e-9, atol=1e-12)
    assert np.all(np.linalg.eigvals(c.closed_loop).real < 0)
    Phi, G = discretize.zoh(A, B, 0.3)
    d = design.dlqr(Phi, G, Q, R, N=N)
    assert np.abs(dare_residual(Phi, G, Q, R, N, d.S)).max() < 1e-8 * np.abs(d.S).max()
    assert np.max(np.abs(np.linalg.eigvals(d.closed_loop))) < 1
    np.testing.assert_allclose(
        np.sort_complex(d.poles), np.sort_complex(np.linalg.eigvals(d.closed_loop)), atol=1e-9
    )


def test_statespace_input():
    A, B = oscillator()
    sysc = control.ss(A, B, np.eye(2), np.zeros((2, 1)))
    r1 = design.lqr(sysc, np.eye(2), [[1.0]])
    r2 = design.lqr(A, B, np.eye(2), [[1.0]])
    np.testing.assert_allclose(r1.K, r2.K)
    sysd = control.sample_system(sysc, 0.5, "zoh")
    d1 = design.dlqr(sysd, np.eye(2), [[1.0]])
    d2 = design.dlqr(sysd.A, sysd.B, np.eye(2), [[1.0]])
    np.testing.assert_allclose(d1.K, d2.K)
    assert d1.dt == 0.5
    with pytest.raises(ValueError, match="discrete-time StateSpace"):
        design.dlqr(sysc, np.eye(2), [[1.0]])
    with pytest.raises(ValueError, match="continuous-time StateSpace"):
        design.lqr(sysd, np.eye(2), [[1.0]])


A0, B0 = oscillator()


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((A0, B0, np.diag([1.0, -1.0]), [[1.0]]), "Q must be positive semidefinite"),
        ((A0, B0, np.eye(2), [[0.0]]), "R must be positive definite"),
        ((A0, B0, np.eye(2), [[-1.0]]), "R must be positive definite"),
        ((A0, B0, [[1.0, 2.0], [0.0, 1.0]], [[1.0]]), "Q must be symmetric"),
        ((A0, B0, np.eye(3), [[1.0]]), "Q must be 2x2"),
        ((A0, np.ones((3, 1)), np.eye(2), [[1.0]]), "B must have 2 rows"),
        ((np.ones((2, 3)), B0, np.eye(2), [[1.0]]), "A must be square"),
        (
            (np.array([[np.nan, 1], [0, 0]]), B0, np.eye(2), [[1.0]]),
            "A must be a finite real matrix, got NaN or inf",
        ),
        ((A0, B0, np.eye(2), [[np.inf]]), "R must be a finite real matrix, got NaN or inf"),
        ((A0, B0, np.eye(2), [[1.0]], np.ones((2, 2))), "N must be 2x1"),
    ],
)
def test_lqr_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        design.lqr(*args)


def test_dlqr_bad_input_names_phi():
    with pytest.raises(ValueError, match="Gamma must have 2 rows"):
        design.dlqr(A0, np.ones((3, 1)), np.eye(2), [[1.0]])


# ---- eq. 8 -----------------------------------------------------------------------------------
def literal_cost(x, xd, u, Q, a, b):
    """Eq. 8 written as a sum of squares."""
    n = len(u)
    diffs = sum((u[i] - u[i + 1]) ** 2 for i in range(n - 1)) + (xd - u[0]) ** 2
    return x @ Q @ x + a * np.sum(u**2) + b * diffs


@pytest.mark.parametrize("n", [1, 2, 4, 7])
def test_quadratic_form_equals_literal_cost(n):
    rng = np.random.default_rng(n)
    p = 3
    Phi, G = rng.normal(size=(p, p)), rng.normal(size=(p, n))
    Lq = rng.normal(size=(p, p))
    Q = Lq @ Lq.T
    a, b = 0.3, 1.7
    aug = design.thrust_change_penalty(Phi, G, Q, a, b)
    assert aug.form == "literal"
    for _ in range(5):
        x, xd, u = rng.normal(size=p), rng.normal(), rng.normal(size=n)
        xa = np.append(x, xd)
        got = design.stage_cost(xa, u, aug.Q, aug.R, aug.N)
        assert got == pytest.approx(literal_cost(x, xd, u, Q, a, b), rel=1e-12)
    # the literal joint weight is PSD (sum of squares); augmentation is the delay state
    W = np.block([[aug.Q, aug.N], [aug.N.T, aug.R]])
    assert np.linalg.eigvalsh(W).min() > -1e-12
    u = rng.normal(size=n)
    assert (aug.Gamma @ u)[-1] == u[-1] and np.all(aug.Phi[-1] == 0)


def test_printed_matrices_match_paper_n4():
    a, b = 1e-4, 1e-2
    R, q, n_row = design.thrust_change_weights(4, a, b, form="printed")
    np.testing.assert_allclose(np.diag(R), [a + 2 * b] * 4)
    np.testing.assert_allclose(np.diag(R, 1), [-b] * 3)
    assert q == 0.0 and n_row[0] == -b
    R_lit, q_lit, _ = design.thrust_change_weights(4, a, b)
    assert R_lit[3, 3] == pytest.approx(a + b) and q_lit == b


def split_plant(n=4, dt=1.0):
    """Damped planar double integrator with a turning thruster, quarter-axis split ZOH."""
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 2], A[3, 3] = -0.2, -0.3
    bc, bs = np.array([0, 0, 1.0, 0]), np.array([0, 0, 0, 0.5])
    w = discretize.even_widths(dt, n)
    return discretize.split_zoh(A, discretize.fixed_direction_inputs(bc, bs, w), w)


def random_plant(n, seed=5):
    """Generic (controllable) random discrete plant, 4 states, one unstable-ish mode."""
    rng = np.random.default_rng(seed + n)
    return 0.6 * rng.normal(size=(4, 4)), rng.normal(size=(4, n))


@pytest.mark.parametrize(
    ("plant", "n", "b"),
    [
        ("random", 1, 0.5),
        ("random", 2, 0.3),
        ("random", 3, 4.0),
        ("split", 4, 1e-2),
        ("split", 4, 2.0),
        ("split", 6, 0.7),
    ],
)
@pytest.mark.slow
def test_literal_and_printed_give_same_gain_and_cost_identity(plant, n, b):
    # (a frozen-direction split with n <= 2 is not controllable in both axes: hence "random")
    Phi, G = split_plant(n) if plant == "split" else random_plant(n)
    Q, a = np.diag([10.0, 10.0, 0.1, 0.1]), 0.05
    lit = design.thrust_change_penalty(Phi, G, Q, a, b, form="literal")
    pri = design.thrust_change_penalty(Phi, G, Q, a, b, form="printed")
    d_lit = design.dlqr(lit.Phi, lit.Gamma, lit.Q, lit.R, lit.N)
    d_pri = design.dlqr(pri.Phi, pri.Gamma, pri.Q, pri.R, pri.N)
    assert np.linalg.norm(d_lit.K - d_pri.K) <= 1e-8 * np.linalg.norm(d_lit.K)
    # Riccati solutions differ by b in the delay-state corner only
    corner = np.zeros_like(d_lit.S)
    corner[-1, -1] = b
    np.testing.assert_allclose(d_lit.S - d_pri.S, corner, atol=1e-8 * np.abs(d_lit.S).max())
    # simulate the closed loop and sum both per-step costs
    z = np.array([1.0, -0.5, 0.2, 0.1, 0.8])
    z0 = z.copy()
    J_lit = J_pri = 0.0
    for _ in range(3000):
        u = -d_lit.K @ z
        J_lit += design.stage_cost(z, u, lit.Q, lit.R, lit.N)
        J_pri += design.stage_cost(z, u, pri.Q, pri.R, pri.N)
        z = lit.Phi @ z + lit.Gamma @ u
    assert np.linalg.norm(z) < 1e-12
    assert J_lit - J_pri == pytest.approx(b * z0[-1] ** 2, rel=1e-8)
    assert J_lit == pytest.approx(z0 @ d_lit.S @ z0, rel=1e-8)


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(min_value=1, max_value=12),
    a=st.floats(min_value=1e-6, max_value=1e3),
    b=st.floats(min_value=0.0, max_value=1e3),
    form=st.sampled_from(["literal", "printed"]),
)
def test_R_positive_definite(n, a, b, form):
    R, _, _ = design.thrust_change_weights(n, a, b, form)
    # R = aI + b T with T PSD (a sum of squared differences), so λ_min(R) >= a
    assert np.linalg.eigvalsh(R).min() >= a * (1 - 1e-9) - 1e-12 * b
    np.linalg.cholesky(R)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0, 1.0, 1.0), "n .* must be an integer >= 1"),
        ((2, 0.0, 1.0), "a .* must be a finite number > 0"),
        ((2, 1.0, -1.0), "b .* must be a finite number >= 0"),
        ((2, float("nan"), 1.0), "a .* must be a finite number > 0"),
    ],
)
def test_thrust_change_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        design.thrust_change_weights(*args)
    with pytest.raises(ValueError, match="form must be"):
        design.thrust_change_weights(2, 1.0, 1.0, form="paper")
