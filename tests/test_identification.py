"""The finite-difference identification of the MuJoCo plant (odyssey_sim.plant.identification)."""

from __future__ import annotations

import numpy as np
import pytest

from odyssey_sim.linear.model import hover_linear_model, mass_matrix_3dof
from odyssey_sim.plant.identification import linearize_mujoco, max_relative_difference
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import rebuild
from odyssey_sim.vehicles.odyssey4 import odyssey4
from odyssey_sim.vehicles.params import DEFAULT_PARAMS


@pytest.fixture(scope="module")
def sim():
    return Simulator("odyssey4", ideal_wrench=True)


def test_richardson_a_matches_analytic(sim):
    """With the |nu| nu bias cancelled, A matches the analytic model at rest (the plant's
    linear damping) to < 1e-5 relative (the plain central difference at h = 1e-5 was 5e-4
    off)."""
    identified = linearize_mujoco(simulator=sim)
    assert max_relative_difference(hover_linear_model(damping="plant").A, identified.A) < 1e-5


def test_design_model_differs_from_the_plant_by_the_describing_function(sim):
    """The identified plant has only the skin friction; the design model adds the drag's
    describing-function equivalent, so the plant is far less damped at rest (the double count
    this separation removed: before, the plant carried both)."""
    identified = linearize_mujoco(simulator=sim)
    design = hover_linear_model()
    m3 = mass_matrix_3dof()
    hull = odyssey4().hull
    d_gap = (hull.design_damping_matrix() - hull.linear_damping_matrix())[
        np.ix_([0, 2, 4], [0, 2, 4])
    ]
    # damping enters A as -M3^-1 D: the gap between the two A's is -M3^-1 (D_design - D_L),
    # up to the sign flips of the paper's (Zdot, thetadot) states, which leave the diagonal
    gap = design.A[3:, 3:] - identified.A[3:, 3:]
    np.testing.assert_allclose(np.diag(gap), np.diag(-np.linalg.solve(m3, d_gap)), rtol=1e-4)
    assert np.all(np.diag(gap) < 0)  # the design model is the more damped one


def test_plain_central_difference_bias_is_d_h():
    """The plain central difference of the quadratic drag is M3^-1 diag(d) h, not zero: the
    bias measured on the plant equals the one predicted from the drag coefficients (on a plant
    without the fins' drag, whose cross-flow at the fin station couples the columns)."""
    no_fin_drag = DEFAULT_PARAMS.replace(fin_drag_coefficient=0.0)
    sim = Simulator(rebuild(odyssey4(), no_fin_drag), ideal_wrench=True)
    h = 1e-3
    x0, u0 = np.zeros(6), np.zeros(2)
    plain = np.zeros((6, 6))
    for j in range(6):
        dx = np.zeros(6)
        dx[j] = h
        plain[:, j] = (sim.derivative(x0 + dx, u0) - sim.derivative(x0 - dx, u0)) / (2 * h)
    exact = hover_linear_model(damping="plant").A
    d = np.asarray(odyssey4().hull.quadratic_damping)[[0, 2, 4]]  # u, w, q
    # force -d|v|v on a velocity state: its central difference is -d h (heave w = Zdot,
    # pitch q = -thetadot in Fossen/paper signs: |.|. keeps the sign, so the same -d h)
    predicted = -np.linalg.solve(mass_matrix_3dof(), np.diag(d)) * h
    np.testing.assert_allclose(plain[3:, 3:] - exact[3:, 3:], predicted, rtol=1e-3, atol=1e-9)
    assert np.abs(predicted).max() > 1e-4  # a bias that would be visible
