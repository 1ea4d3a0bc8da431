"""Analytic hover model vs the finite-difference linearization of the MuJoCo plant."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from odyssey_sim.linear.model import (
    force_map_3dof,
    hover_linear_model,
    mass_matrix_3dof,
    thrust_direction_input,
    transmission_zeros,
)
from odyssey_sim.plant.identification import linearize_mujoco, max_relative_difference
from odyssey_sim.vehicles.odyssey4 import odyssey4
from odyssey_sim.vehicles.params import DEFAULT_PARAMS


@pytest.fixture(scope="module")
def models():
    return hover_linear_model(damping="plant"), linearize_mujoco()  # both: the plant at rest


def test_analytic_matches_mujoco_entrywise(models):
    """Every entry above 1e-6 of the largest agrees within 1 % (measured: 5e-4 on A)."""
    analytic, identified = models
    for a, b in ((analytic.A, identified.A), (analytic.B, identified.B)):
        big = np.abs(a) > 1e-6 * np.abs(a).max()
        np.testing.assert_allclose(b[big], a[big], rtol=1e-2)
        # entries the analytic model says are zero stay negligible in the identified one
        assert np.abs(b[~big]).max() <= 1e-6 * np.abs(a).max() + 1e-9
    assert max_relative_difference(analytic.A, identified.A) < 1e-2
    assert max_relative_difference(analytic.B, identified.B) < 1e-2


def test_lightly_damped_pitch_mode_at_1_53(models):
    """The paper's representative model has a lightly damped mode at 1.53 rad/s."""
    for model in models:
        eig = np.linalg.eigvals(model.A)
        osc = eig[np.abs(eig.imag) > 0.1]
        assert len(osc) == 2
        wn = np.abs(osc[0])
        zeta = -osc[0].real / wn
        assert wn == pytest.approx(1.53, rel=0.02)
        assert 0.0 < zeta < 0.05


def test_open_loop_drifts(models):
    """Pure drift in surge and heave: two poles at the origin (no position restoring)."""
    eig = np.linalg.eigvals(models[0].A)
    assert np.sum(np.abs(eig) < 1e-12) == 2
    assert np.all(eig.real <= 1e-12)


def test_transmission_zeros_reported():
    """[u_U, u_V] -> [X, Z] has a finite zero pair near the pitch mode (measured
    -0.0355 +- 1.506j). The paper says its representative model has "no zeros"; with two force
    inputs for three degrees of freedom the pitch motion left over when X and Z are held at zero
    is the zero dynamics, so a pair must appear."""
    model = hover_linear_model()
    zeros = transmission_zeros(model)
    assert len(zeros) == 2
    assert np.all(np.abs(zeros.imag) > 1.4)
    assert np.abs(zeros[0]) == pytest.approx(1.506, abs=0.01)
    # independent check: the system matrix loses rank at a zero
    z = zeros[0]
    c = np.zeros((2, 6))
    c[0, 0] = c[1, 1] = 1.0
    rosenbrock = np.block([[z * np.eye(6) - model.A, -model.B], [c, np.zeros((2, 2))]])
    sv = np.linalg.svd(rosenbrock, compute_uv=False)
    assert sv[-1] < 1e-9 * sv[0]
    # Closed form with the forces at the CG: holding X = Z = 0 leaves the pitch equation
    # (I_yy - M_qdot) s^2 + D_qq s + W BG = 0 as the zero dynamics (the heave input absorbs
    # the heave-pitch coupling), D_qq the design model's pitch damping.
    p = DEFAULT_PARAMS
    at_cg = hover_linear_model(odyssey4(p.replace(assembly_x=0.0, assembly_z=0.0)))
    d_qq = p.design_damping_matrix()[4, 4]
    expected = np.roots([p.iyy - p.m_qdot, d_qq, p.restoring_stiffness_pitch()])
    zeros_cg = transmission_zeros(at_cg)
    np.testing.assert_allclose(
        zeros_cg[np.argsort(zeros_cg.imag)], expected[np.argsort(expected.imag)], rtol=1e-9
    )


def test_pitch_moment_signs():
    """Forward force above the CG pitches nose-down; downward force ahead of the CG pitches
    nose-down (z down, theta nose-up): both B entries for thetaddot are negative."""
    model = hover_linear_model()
    assert model.B[5, 0] < 0
    assert model.B[5, 1] < 0
    assert model.B[3, 0] > 0  # +u_U -> +Xddot
    assert model.B[4, 1] > 0  # +u_V -> +Zddot (down)


def test_thrust_direction_input_rotates():
    model = hover_linear_model()
    np.testing.assert_allclose(thrust_direction_input(model, 0.0), model.B[:, 0])
    np.testing.assert_allclose(thrust_direction_input(model, np.pi / 2), model.B[:, 1], atol=1e-15)
    np.testing.assert_allclose(thrust_direction_input(model, np.pi), -model.B[:, 0], atol=1e-15)


def test_mass_matrix_and_force_map():
    m3 = mass_matrix_3dof()
    p = DEFAULT_PARAMS
    assert m3[0, 0] == pytest.approx(p.mass - p.x_udot)
    assert m3[1, 1] == pytest.approx(p.mass - p.z_wdot)
    assert m3[2, 2] == pytest.approx(p.iyy - p.m_qdot)
    assert m3[1, 2] == m3[2, 1] == pytest.approx(-p.z_qdot)
    t = force_map_3dof()
    # moment of F = (Fx, 0, Fz) at r = (x_a, 0, z_a):  M_y = z_a Fx - x_a Fz
    f = np.array([3.0, 5.0])
    r = p.assembly_position
    assert t[2] @ f == pytest.approx(np.cross(r, [f[0], 0.0, f[1]])[1])


@pytest.mark.slow
def test_cli_linearize_json():
    out = subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "linearize", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    data = json.loads(out.stdout)
    assert set(data) >= {"state", "inputs", "analytic", "mujoco", "max_rel_diff"}
    assert data["vehicle"] == "odyssey4"  # the default
    assert data["state"] == ["X", "Z", "theta", "Xdot", "Zdot", "thetadot"]
    assert data["inputs"] == ["u_U", "u_V"]
    assert np.array(data["analytic"]["A"]).shape == (6, 6)
    assert np.array(data["mujoco"]["B"]).shape == (6, 2)
    assert data["max_rel_diff"]["A"] < 1e-2 and data["max_rel_diff"]["B"] < 1e-2
