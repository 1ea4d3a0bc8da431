"""The finite-difference identification of the MuJoCo plant (odyssey_sim.plant.identification)."""

from __future__ import annotations

import numpy as np
import pytest

from odyssey_sim.linear.model import hover_linear_model, mass_matrix_3dof
from odyssey_sim.plant.identification import linearize_mujoco, max_relative_difference
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.odyssey4 import odyssey4


@pytest.fixture(scope="module")
def sim():
    return Simulator("odyssey4", ideal_wrench=True)


def test_richardson_a_matches_analytic(sim):
    """With the |nu| nu bias cancelled, A matches the analytic model to < 1e-5 relative
    (the plain central difference at h = 1e-5 was 5e-4 off)."""
    identified = linearize_mujoco(simulator=sim)
    assert max_relative_difference(hover_linear_model().A, identified.A) < 1e-5


def test_plain_central_difference_bias_is_d_h(sim):
    """The plain central difference of the quadratic drag is M3^-1 diag(d) h, not zero: the
    bias measured on the plant equals the one predicted from the drag coefficients."""
    h = 1e-3
    x0, u0 = np.zeros(6), np.zeros(2)
    plain = np.zeros((6, 6))
    for j in range(6):
        dx = np.zeros(6)
        dx[j] = h
        plain[:, j] = (sim.derivative(x0 + dx, u0) - sim.derivative(x0 - dx, u0)) / (2 * h)
    exact = hover_linear_model().A
    d = np.asarray(odyssey4().hull.quadratic_damping)[[0, 2, 4]]  # u, w, q
    # force -d|v|v on a velocity state: its central difference is -d h (heave w = Zdot,
    # pitch q = -thetadot in Fossen/paper signs: |.|. keeps the sign, so the same -d h)
    predicted = -np.linalg.solve(mass_matrix_3dof(), np.diag(d)) * h
    np.testing.assert_allclose(plain[3:, 3:] - exact[3:, 3:], predicted, rtol=1e-3, atol=1e-9)
    assert np.abs(predicted).max() > 1e-4  # a bias that would be visible
