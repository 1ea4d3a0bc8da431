"""Tests for odyssey_sim.linear.robustness: stability radius and loop margins with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.stats import ortho_group, unitary_group

from odyssey_sim.linear import design, discretize
from odyssey_sim.linear.robustness import loop_margins, sigma_min_on_circle, stability_radius


def brute_force_radius(G, n=200_000):
    """Dense search over the full circle, then a bounded refinement of the 5 best points."""
    th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    f = np.concatenate([sigma_min_on_circle(G, c) for c in np.array_split(th, 40)])
    best = f.min()
    h = 2 * math.pi / n
    eye = np.eye(G.shape[0])
    for i in np.argsort(f)[:5]:
        r = minimize_scalar(
            lambda x: np.linalg.svd(np.exp(1j * x) * eye - G, compute_uv=False)[-1],
            bounds=(th[i] - h, th[i] + h),
            method="bounded",
            options={"xatol": 1e-12},
        )
        best = min(best, r.fun)
    return best


@pytest.mark.parametrize("seed", range(4))
def test_normal_matrix_radius_is_distance_of_spectrum_to_circle(seed):
    rng = np.random.default_rng(seed)
    p = 5
    if seed % 2:  # real normal: orthogonal similarity of a real block-diagonal (rotations)
        Qm = ortho_group.rvs(p, random_state=seed)
        D = np.zeros((p, p))
        r, a = rng.uniform(0.2, 0.95, 3), rng.uniform(0, math.pi, 2)
        for k in range(2):
            D[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = r[k] * np.array(
                [[math.cos(a[k]), -math.sin(a[k])], [math.sin(a[k]), math.cos(a[k])]]
            )
        D[4, 4] = -r[2]
        G = Qm @ D @ Qm.T
    else:  # complex normal: unitary similarity of a complex diagonal
        U = unitary_group.rvs(p, random_state=seed)
        lam = rng.uniform(0.1, 0.97, p) * np.exp(1j * rng.uniform(0, 2 * math.pi, p))
        G = U @ np.diag(lam) @ U.conj().T
    expected = 1 - np.max(np.abs(np.linalg.eigvals(G)))
    assert stability_radius(G) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.slow
def test_random_radius_matches_brute_force(seed):
    rng = np.random.default_rng(100 + seed)
    p = 3 + seed % 4
    G = rng.normal(size=(p, p))
    G *= rng.uniform(0.5, 0.98) / np.max(np.abs(np.linalg.eigvals(G)))  # stable, non-normal
    r = stability_radius(G)
    assert r > 0
    assert r == pytest.approx(brute_force_radius(G), abs=1e-6)


def test_lightly_damped_mode_narrow_dip():
    """An eigenvalue pair at radius 0.999: the dip is ~1e-3 rad wide, far below the grid."""
    a = 0.7
    G = 0.999 * np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    G = G + np.array([[0.0, 0.3], [0.0, 0.0]]) * 1e-3
    assert stability_radius(G) == pytest.approx(brute_force_radius(G), abs=1e-6)


def test_unstable_gives_zero_and_bad_input():
    assert stability_radius(np.diag([0.5, 1.0])) == 0.0
    assert stability_radius(np.diag([0.5, -1.2])) == 0.0
    with pytest.raises(ValueError, match="square"):
        stability_radius(np.ones((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        stability_radius(np.array([[np.nan]]))


def test_radius_is_distance_to_instability():
    """A perturbation of 2-norm r (built from the minimising singular vectors) destabilises."""
    rng = np.random.default_rng(7)
    G = rng.normal(size=(4, 4))
    G *= 0.8 / np.max(np.abs(np.linalg.eigvals(G)))
    r = stability_radius(G)
    th = np.linspace(0, 2 * math.pi, 20001)
    k = int(np.argmin(sigma_min_on_circle(G, th)))
    z = np.exp(1j * th[k])
    U, s, Vh = np.linalg.svd(z * np.eye(4) - G)
    dG = s[-1] * np.outer(U[:, -1], Vh[-1])  # (zI - G - dG) v = 0
    assert np.linalg.norm(dG, 2) == pytest.approx(r, abs=1e-6)
    assert np.max(np.abs(np.linalg.eigvals(G + dG))) == pytest.approx(1.0, abs=1e-6)


# ---- loop margins ------------------------------------------------------------
def test_first_order_continuous_loop_analytic():
    """ẋ = -a x + u, K = k: L = k/(s+a). PM = 180° - atan(ω_c/a), ω_c = sqrt(k² - a²);
    GM = ∞; S = (s+a)/(s+a+k) peaks at 1 (ω → ∞); T = k/(s+a+k): bandwidth a + k."""
    a, k = 1.0, 3.0
    m = loop_margins([[-a]], [[1.0]], [[k]])
    wc = math.sqrt(k**2 - a**2)
    assert m.gain_margin[0] == math.inf
    assert m.phase_margin_deg[0] == pytest.approx(180 - math.degrees(math.atan(wc / a)), rel=1e-6)
    assert m.gain_crossover[0] == pytest.approx(wc, rel=1e-6)
    assert m.sensitivity_peak == pytest.approx(1.0, abs=1e-3)
    assert m.bandwidth == pytest.approx(a + k, rel=1e-6)
    # balanced disk margin: α = 1/max|S - 1/2|; |S - 1/2| → 1/2 at high frequency, so α → 2
    assert m.disk_margin[0] == pytest.approx(2.0, rel=1e-3)


def test_first_order_discrete_loop_analytic():
    """x+ = a x + u, K = k: L(z) = k/(z - a); phase crossover at z = -1 (ω = π/dt) where
    |L| = k/(1+a): GM = (1+a)/k (closed loop unstable for k > 1 + a)."""
    a, k, dt = 0.6, 0.8, 0.5
    m = loop_margins([[a]], [[1.0]], [[k]], dt=dt)
    assert m.gain_margin[0] == pytest.approx((1 + a) / k, rel=1e-6)
    assert m.phase_crossover[0] == pytest.approx(math.pi / dt, rel=1e-6)
    # |S(z)| = |z - a|/|z - a + k| peaks at z = -1: (1 + a)/(1 + a - k)
    assert m.sensitivity_peak == pytest.approx((1 + a) / (1 + a - k), rel=1e-6)
    assert m.dt == dt


def test_continuous_lqr_guaranteed_margins_siso():
    """SISO continuous LQR: |1 + L| ≥ 1 → ‖S‖∞ ≤ 1, PM ≥ 60°, GM = ∞ (Kalman's inequality)."""
    A, B = np.array([[0.0, 1.0], [-2.34, -0.05]]), np.array([[0.0], [1.0]])
    res = design.lqr(A, B, np.diag([10.0, 1.0]), [[0.1]])
    m = loop_margins(A, B, res.K)
    assert m.phase_margin_deg[0] >= 60.0
    assert m.gain_margin[0] == math.inf
    assert m.sensitivity_peak <= 1.0 + 1e-9
    assert m.disk_margin[0] >= 1.0 - 1e-9  # disk covering gains [1/3, 3] and ±36.9° at least


def test_mimo_loop_at_a_time_matches_siso_reduction():
    """Channel j of a MIMO loop equals the SISO loop of the plant with the other loops closed."""
    rng = np.random.default_rng(3)
    A, B = rng.normal(size=(4, 4)), rng.normal(size=(4, 2))
    res = design.lqr(A, B, np.eye(4), np.eye(2))
    m = loop_margins(A, B, res.K)
    A0 = A - B[:, [1]] @ res.K[[1]]
    m0 = loop_margins(A0, B[:, [0]], res.K[[0]])
    assert m.phase_margin_deg[0] == pytest.approx(m0.phase_margin_deg[0], rel=1e-9)
    # continuous MIMO LQR with R = I: (I + L)ᴴ(I + L) ≥ I → ‖S‖∞ ≤ 1
    assert m.sensitivity_peak <= 1.0 + 1e-9
    assert np.all(m.phase_margin_deg >= 60.0)


def test_discrete_lqr_margins_are_finite():
    """Discrete LQR (oscillator at Δt = 2 s) has finite gain margin, unlike the continuous."""
    A, B = np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([[0.0], [1.0]])
    Phi, G = discretize.zoh(A, B, 2.0)
    res = design.dlqr(Phi, G, np.eye(2), [[1.0]])
    m = loop_margins(Phi, G, res.K, dt=2.0)
    assert 1.0 < m.gain_margin[0] < math.inf
    assert m.sensitivity_peak > 1.0
    assert 0 < m.bandwidth <= math.pi / 2.0 or m.bandwidth == math.inf


def test_loop_margins_bad_input():
    with pytest.raises(ValueError, match="K must be 1x2"):
        loop_margins(np.eye(2), np.ones((2, 1)), np.ones((2, 2)))
    with pytest.raises(ValueError, match="dt must be"):
        loop_margins(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), dt=-1.0)
