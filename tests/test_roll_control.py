"""Roll: the fins' roll drag, and the differential thrust of a unit's thrusters as a design input.

Odyssey IV's vectored pair sits at ``y = -+0.40`` m on one shaft. Equal thrust gives no roll
moment; a differential ``delta`` (port ``u/2 - delta/2``, starboard ``u/2 + delta/2``) gives
``(K, N) = 0.4 delta (sin alpha, -cos alpha)``: up to 80 N m with the 200 N pair.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.controllers.configs import SplitZOHConfig
from odyssey_sim.controllers.split_zoh import design_split_zoh
from odyssey_sim.linear.lifted import held_model
from odyssey_sim.linear.model import thruster_geometry
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.drag import rotating_plate_drag
from odyssey_sim.vehicles.params import DEFAULT_PARAMS as P

DF = 8.0 / (3.0 * math.pi)


def test_rotating_plate_drag_is_the_strip_integral():
    """Closed form against a midpoint strip sum of ``1/2 rho C_D c |p y| p y`` times ``y`` over
    both plates (port strips at ``-y``)."""
    rho, cd, chord, root, tip = 1025.0, 1.2, 0.2, 0.194, 0.374
    edges = np.linspace(root, tip, 20001)
    y = 0.5 * (edges[1:] + edges[:-1])
    dy = np.diff(edges)
    p = 0.3
    moment = 0.0
    for side in (1.0, -1.0):
        ys = side * y
        w = p * ys  # local cross-flow of a plate rolling at p
        moment += float(np.sum(ys * -0.5 * rho * cd * chord * np.abs(w) * w * dy))
    assert moment == pytest.approx(-rotating_plate_drag(rho, cd, chord, root, tip) * p * p, 1e-7)


def test_fin_roll_drag_from_the_fin_geometry():
    """Span per fin from the pair's aspect ratio, root at the spheroid's radius at ``x_f``."""
    span = math.sqrt(P.fin_aspect_ratio * P.fin_area) / 2.0
    assert P.fin_span == pytest.approx(0.18) == pytest.approx(span)
    assert P.fin_chord * 2 * P.fin_span == pytest.approx(P.fin_area)
    root = P.diameter / 2 * math.sqrt(1 - (2 * P.fin_x / P.length) ** 2)
    assert P.fin_root == pytest.approx(root)
    k = P.rho * P.fin_drag_coefficient * P.fin_chord * ((root + span) ** 4 - root**4) / 4
    assert P.fin_roll_drag == pytest.approx(k) == pytest.approx(1.117, abs=1e-3)
    (fin,) = get_vehicle("odyssey4").hull.fins
    assert fin.roll_drag == P.fin_roll_drag


@pytest.mark.parametrize("p", [0.25, -0.25])
def test_plant_roll_moment_opposes_the_roll_rate(p):
    """The plant's roll moment at a pure roll rate: skin friction, hull drag and the fins'
    drag, all against the rotation (drag takes energy out)."""
    sim = Simulator(compiled=False)
    g = sim.hydro.wrench(np.eye(3), np.zeros(3), np.array([p, 0.0, 0.0]))
    expected = -(-P.k_p * p + (-P.k_pp + P.fin_roll_drag) * abs(p) * p)
    assert g[3] == pytest.approx(expected, rel=1e-12)
    assert math.copysign(1.0, g[3]) == -math.copysign(1.0, p)
    assert sim.hydro.fin_roll_drag == P.fin_roll_drag


def test_design_damping_carries_the_fin_roll_drag():
    d = P.design_damping_matrix()
    gap = d[3, 3] - P.linear_damping_matrix()[3, 3]
    assert gap == pytest.approx(DF * (-P.k_pp + P.fin_roll_drag) * P.hover_rate_amplitude)
    assert DF * P.fin_roll_drag * P.hover_rate_amplitude == pytest.approx(0.1266, abs=1e-4)


def test_differential_channel_from_the_thruster_geometry():
    """The pair's differential columns against ``r x F`` of the two thrusters at an angle."""
    model = held_model("odyssey4", ("X", "Y", "Z", "phi", "theta", "psi"))
    (ch,) = model.differential
    assert ch.unit == 0 and ch.split == (-0.5, 0.5)
    alpha = 0.7
    pos, dirs = thruster_geometry("odyssey4", alpha)
    wrench = np.zeros(6)
    for i, share in enumerate(ch.split):
        wrench += share * np.concatenate((dirs[i], np.cross(pos[i], dirs[i])))
    np.testing.assert_allclose(model.generalized(ch.columns.at(alpha)), wrench, atol=1e-12)
    assert wrench[3] == pytest.approx(0.4 * math.sin(alpha))
    assert wrench[5] == pytest.approx(-0.4 * math.cos(alpha))


def test_equal_split_kept_where_the_lever_arms_give_no_moment():
    """On X, Z, theta the pair's differential acts on nothing held: no channel, the paper's
    design; the twin's and CSAD's units carry one thruster each."""
    assert held_model("odyssey4").differential == ()
    assert held_model("odyssey4-twin", ("X", "Y", "Z", "phi", "theta", "psi")).differential == ()
    assert held_model("csad").differential == ()
    d = design_split_zoh(SplitZOHConfig())
    assert d.blocks == 1 and d.K.shape == (4, 7)


def test_split_zoh_levels_keep_each_thruster_within_its_limit():
    d = design_split_zoh(SplitZOHConfig(dofs="all"))
    assert d.blocks == 2 and d.Gamma.shape[1] == 2 * d.n + 2  # + the cross-body pair
    rng = np.random.default_rng(3)
    for _ in range(50):
        state = rng.normal(size=d.state_size) * 5.0
        u = d.levels(state, rng.normal(size=d.blocks) * 100)
        for i in range(d.n):
            thrusts = d.thrusts(u, 0, i)
            assert max(abs(t) for t in thrusts) <= 100.0 + 1e-9
            assert sum(thrusts) == pytest.approx(u[i])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["split-zoh", "dp-allocation"])
def test_station_keeping_holds_roll(name):
    """The late roll RMS below the settling band (2 % of the 5 deg start) with the pair's
    differential thrust; with the equal split it is 1.5 (split-zoh) and 1.6 deg (dp)."""
    from odyssey_sim.closed_loop import runner
    from odyssey_sim.registry import make_controller

    result = runner.run_closed_loop(make_controller(name, dofs="all"), "station-keeping")
    tr = result.trajectory if hasattr(result, "trajectory") else result[0]
    late = tr.t >= 30.0
    rms_roll = math.degrees(float(np.sqrt(np.mean(tr.pose[late, 3] ** 2))))
    assert rms_roll < 0.1
