"""Parameter validation and the derived quantities the physics relies on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass", float("nan")),
        ("mass", -1.0),
        ("iyy", 0.0),
        ("ixx", float("inf")),
        ("diameter", -0.1),
        ("max_slew_rate", 0.0),
        ("thrust_time_constant", -0.01),
        ("z_w", 5.0),
        ("m_qq", 1.0),
        ("assembly_mass", 500.0),
    ],
)
def test_invalid_parameter_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        VehicleParams(**{field: value})


def test_negative_volume_rejected():
    with pytest.raises(ValueError, match="net_buoyancy"):
        VehicleParams(net_buoyancy=-1e5)


def test_non_positive_definite_mass_matrix_rejected():
    with pytest.raises(ValueError, match="positive definite"):
        VehicleParams(z_qdot=-600.0, m_wdot=-600.0)


def test_non_number_rejected():
    with pytest.raises(ValueError, match="bg"):
        VehicleParams(bg="0.1")  # type: ignore[arg-type]


def test_neutral_volume():
    p = DEFAULT_PARAMS
    assert p.displaced_volume == pytest.approx(p.mass / p.rho)
    # the equivalent spheroid has that volume: V = pi L D^2 / 6
    assert math.pi * p.length * p.diameter**2 / 6 == pytest.approx(p.displaced_volume, rel=2e-3)


def test_spheroid_inertia_formula():
    p = DEFAULT_PARAMS
    a, b = p.length / 2, p.diameter / 2
    assert p.iyy == pytest.approx(p.mass * (a**2 + b**2) / 5, rel=2e-3)
    assert p.ixx == pytest.approx(2 * p.mass * b**2 / 5, rel=2e-3)


def test_fin_lift_slope_formula():
    ar = DEFAULT_PARAMS.fin_aspect_ratio
    slope = math.pi * ar / (1 + math.sqrt(1 + (ar / 2) ** 2))
    assert DEFAULT_PARAMS.fin_lift_slope == pytest.approx(slope, rel=2e-3)


def test_added_mass_matrix_symmetric_pd():
    m_a = DEFAULT_PARAMS.added_mass_matrix()
    np.testing.assert_allclose(m_a, m_a.T)
    assert np.all(np.linalg.eigvalsh(m_a) > 0)
    # heave added mass ~0.9x the body mass: the reason lagged added-mass schemes are out
    assert m_a[2, 2] / DEFAULT_PARAMS.mass == pytest.approx(0.92, abs=0.02)


def test_calibrated_pitch_mode():
    """BG is calibrated [C] so that the heave-coupled pitch pendulum is at 1.53 rad/s."""
    p = DEFAULT_PARAMS
    m = (p.rigid_body_mass_matrix() + p.added_mass_matrix())[np.ix_([2, 4], [2, 4])]
    effective = m[1, 1] - m[0, 1] ** 2 / m[0, 0]
    assert math.sqrt(p.restoring_stiffness_pitch() / effective) == pytest.approx(1.53, abs=0.005)
