"""split-ZOH for k azimuth units: the lifted model, eq. 8 per unit, and the twin closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from odyssey_sim.linear.design import thrust_change_penalty
from odyssey_sim.linear.lifted import (
    Azimuth,
    held_model,
    lifted_cycle_model,
    stacked_thrust_change_penalty,
    unit_columns,
)
from odyssey_sim.registry import make_controller


def test_one_unit_penalty_is_eq8_to_the_bit() -> None:
    c = make_controller("split-zoh")
    ref = thrust_change_penalty(c.Phi, c.Gamma, c.Q, c.a, c.b)
    got = stacked_thrust_change_penalty(c.Phi, c.Gamma, c.Q, c.a, c.b, 1, c.n)
    for name in ("Phi", "Gamma", "Q", "R", "N"):
        assert np.array_equal(getattr(ref, name), getattr(got, name)), name


def test_stacked_penalty_is_blockwise() -> None:
    c = make_controller("split-zoh", vehicle="odyssey4-twin")
    aug = c.augmented
    one = thrust_change_penalty(c.Phi, c.Gamma[:, :4], c.Q, c.a, c.b)
    # each unit's R block is the one-unit eq. 8 weight; no cross weight between units
    np.testing.assert_array_equal(aug.R[:4, :4], one.R)
    np.testing.assert_array_equal(aug.R[4:, 4:], one.R)
    assert not np.any(aug.R[:4, 4:])
    # delay state j holds unit j's last level and is penalised against its first one
    assert aug.Gamma[6, 3] == 1.0 and aug.Gamma[7, 7] == 1.0
    assert aug.N[6, 0] == -c.b and aug.N[7, 4] == -c.b and aug.N[6, 4] == 0.0


def test_lifted_gamma_matches_ode_integration_for_two_staggered_units() -> None:
    # Γ from the Van Loan formula vs integrating xdot = A x + sum_j b_j(α_j(t)) u_j(t) directly
    m = held_model("odyssey4-twin")
    cycle, n = 1.0, 4
    az = (Azimuth("spin", cycle, alpha0=-0.3), Azimuth("spin", cycle, alpha0=-0.3 + 1.1))
    Phi, Gamma = lifted_cycle_model(m.A, m.units, az, n)
    u = np.array([3.0, -1.0, 2.0, 0.5, -2.0, 1.0, 4.0, -3.0])

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        i = min(int(t / (cycle / n)), n - 1)
        f = m.A @ x
        for j, (cols, a) in enumerate(zip(m.units, az, strict=True)):
            f = f + cols.at(a.angle(t)) * u[j * n + i]
        return f

    x0 = np.array([0.1, -0.2, 0.05, 0.0, 0.01, 0.0])
    sol = solve_ivp(rhs, (0, cycle), x0, rtol=1e-11, atol=1e-13, max_step=cycle / n / 8)
    np.testing.assert_allclose(Phi @ x0 + Gamma @ u, sol.y[:, -1], rtol=1e-7, atol=1e-10)


def test_unit_columns_recover_a_rodrigues_column() -> None:
    b0, bc, bs = np.array([0.2, 0.0]), np.array([1.0, 2.0]), np.array([-0.5, 3.0])
    cols = unit_columns(lambda a: b0 + bc * math.cos(a) + bs * math.sin(a))
    for a in (0.3, 2.0, -1.2):
        np.testing.assert_allclose(cols.at(a), b0 + bc * math.cos(a) + bs * math.sin(a))


def test_twin_units_get_the_default_stagger_and_their_own_commands() -> None:
    c = make_controller("split-zoh", vehicle="odyssey4-twin")
    assert c.phases == pytest.approx((0.0, math.pi / 2))
    assert c.Gamma.shape == (6, 8) and c.K.shape == (8, 8)
    # two in-phase twin units at the same (x, z) act on the vertical plane as one assembly:
    # each unit column equals the single assembly's, so the lifted Γ halves repeat it
    single = make_controller("split-zoh")
    inphase = make_controller("split-zoh", vehicle="odyssey4-twin", stagger=0.0)
    np.testing.assert_allclose(inphase.Gamma[:, :4], single.Gamma, rtol=1e-12)
    np.testing.assert_allclose(inphase.Gamma[:, 4:], single.Gamma, rtol=1e-12)


@pytest.mark.slow
def test_twin_holds_station() -> None:
    from odyssey_sim.closed_loop.runner import run_closed_loop

    r = run_closed_loop(make_controller("split-zoh", vehicle="odyssey4-twin"), "default")
    assert not r.diverged
    assert all(v is not None for v in r.metrics["settling_time_s"].values())
    # each unit turns at its own commanded phase: the lock offset is the stagger
    ang = r.trajectory.unit_angle
    np.testing.assert_allclose(np.mean(ang[-500:, 1] - ang[-500:, 0]), math.pi / 2, atol=0.05)
