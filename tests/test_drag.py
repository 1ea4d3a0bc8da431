"""Linear damping of the hull (odyssey_sim.vehicles.drag) and the plant/design split it feeds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from odyssey_sim.vehicles import drag
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.params import DEFAULT_PARAMS as P


def test_describing_function_matches_the_energy_lost_per_cycle():
    """``8/(3 pi) d a`` dissipates what ``d |v| v`` does over one cycle of ``v = a sin t``."""
    d, a = 520.9, 0.1
    quadratic, _ = quad(lambda t: d * abs(a * math.sin(t)) * (a * math.sin(t)) ** 2, 0, 2 * math.pi)
    linear = drag.describing_function_damping(d, a) * math.pi * a * a  # c int (a sin t)^2 dt
    assert linear == pytest.approx(quadratic, rel=1e-9)


def test_stokes_wang_is_the_describing_function_of_wangs_drag_coefficient():
    """The cross-flow coefficient equals Wang's ``C_D = 3 pi^3 / (2 KC) (pi beta)^-1/2`` taken
    through the quadratic describing function, at any amplitude (it is linear)."""
    rho, nu, omega, diameter = 1025.0, 1.19e-6, 1.53, 0.647
    period = 2 * math.pi / omega
    beta = diameter**2 / (nu * period)
    for amplitude in (0.01, 0.1):
        kc = amplitude * period / diameter
        c_d = 3 * math.pi**3 / (2 * kc) * (math.pi * beta) ** -0.5
        per_length = drag.describing_function_damping(0.5 * rho * diameter * c_d, amplitude)
        expected = drag.stokes_wang_crossflow_coefficient(rho, nu, omega) * diameter
        assert per_length == pytest.approx(expected, rel=1e-12)


def test_spheroid_area_against_a_surface_integral_and_the_sphere():
    length, diameter = 2.0, 0.647
    a, b = length / 2, diameter / 2

    def ring(x):  # 2 pi r ds on the meridian r(x) = b sqrt(1 - x^2/a^2)
        r = b * math.sqrt(max(1 - (x / a) ** 2, 0.0))
        dr = -b * b * x / (a * a * r) if r > 0 else 0.0
        return 2 * math.pi * r * math.sqrt(1 + dr * dr)

    numeric, _ = quad(ring, -a, a, limit=200)
    assert drag.spheroid_wetted_area(length, diameter) == pytest.approx(numeric, rel=1e-6)
    assert drag.spheroid_wetted_area(1.0, 1.0) == pytest.approx(math.pi)


def test_odyssey_skin_friction_literals_follow_the_formula():
    """The plant's linear damping in params.py is the Stokes-layer formula's (to its 3 digits)."""
    axial, cross, roll, pitch = drag.spheroid_stokes_damping(
        P.rho, P.kinematic_viscosity, 1.53, P.length, P.diameter
    )
    for literal, value in (
        (P.x_u, axial),
        (P.z_w, cross),
        (P.y_v, cross),
        (P.k_p, roll),
        (P.m_q, pitch),
        (P.n_r, pitch),
    ):
        assert -literal == pytest.approx(value, rel=2e-3)
    # "physically small": a tenth or less of the describing-function floor in heave and pitch
    design = P.design_damping_matrix()
    assert -P.z_w < 0.15 * design[2, 2] and -P.m_q < 0.15 * design[4, 4]


def test_design_damping_is_the_plant_linear_part_plus_the_describing_function():
    """Heave/pitch block: hull ``8/(3 pi) d a`` on the diagonal plus the fins' drag at their
    station, whose cross term is ``-x_f k_f`` (a downward heave velocity at the aft fins
    pushes the tail up: nose-down moment, so ``D_qw`` has the sign of ``-x_f`` > 0)."""
    df = 8 / (3 * math.pi)
    k_f = df * P.fin_drag * P.hover_speed_amplitude
    design = P.design_damping_matrix()
    plant = P.linear_damping_matrix()
    assert design[2, 2] - plant[2, 2] == pytest.approx(df * -P.z_ww * P.hover_speed_amplitude + k_f)
    assert design[4, 4] - plant[4, 4] == pytest.approx(
        df * -P.m_qq * P.hover_rate_amplitude + k_f * P.fin_x**2
    )
    assert design[2, 4] == design[4, 2] == pytest.approx(-P.fin_x * k_f)
    assert design[2, 4] > 0
    np.testing.assert_array_equal(design, design.T)
    hull = get_vehicle("odyssey4").hull
    np.testing.assert_array_equal(hull.design_damping_matrix(), design)
    np.testing.assert_array_equal(hull.linear_damping_matrix(), plant)


def test_every_vehicle_design_model_is_more_damped_than_its_plant_at_rest():
    """The describing function only adds damping: ``D_design - D_L`` is PSD, non-zero wherever
    the hull has quadratic drag, and zero where it has none (CSAD's heave, roll, pitch)."""
    for name in ("odyssey4", "odyssey4-twin", "csad"):
        hull = get_vehicle(name).hull
        gap = hull.design_damping_matrix() - hull.linear_damping_matrix()
        assert np.linalg.eigvalsh(0.5 * (gap + gap.T)).min() >= -1e-12
        quadratic = np.asarray(hull.quadratic_damping)
        assert np.all((np.diag(gap) > 0) == (quadratic > 0)), name
