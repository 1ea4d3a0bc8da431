"""The flow-dependent hull terms (speed-dependent damping, lift and drag with the angle of
attack, masked Munk terms) and the flow-driven actuators (control fins, rpm propellers): each
against an independent formula, with its sign and physical reason, and both step
implementations bit for bit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import PlantCommand
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.spec import (
    ControlFin,
    Hull,
    HullLiftDrag,
    Propeller,
    VehicleSpec,
    hull_about_reference_point,
    skew,
    transport,
)

FLIP = np.diag([1.0, -1.0, -1.0])
FLIP6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
RHO = 1026.0
#: the CG from the reference point CO, where the flow terms are written
R_G = np.array([0.03, 0.0, 0.02])
M_A_CO = np.diag([1.0, 29.0, 29.0, 0.05, 2.3, 2.3])
D_U_CO = np.diag([1.6, 3.0, 0.0, 0.0, 0.0, 0.0])
LIFT_DRAG = HullLiftDrag.wing(span=0.19, area=0.21, drag_coefficient=0.06)
MASK = np.ones((6, 6))
for _i, _j in ((4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)):
    MASK[_i, _j] = 0.0


def _hull(**changes) -> Hull:
    fields = dict(
        r_g=R_G,
        mass=31.0,
        inertia=(0.11, 6.7, 6.7),
        added_mass=M_A_CO,
        linear_damping=np.diag([0.0, 0.0, 3.0, 0.6, 10.8, 7.5]),
        speed_damping=D_U_CO,
        speed_damping_decay=3.0,
        lift_drag=LIFT_DRAG,
        munk_mask=MASK,
        length=1.6,
        diameter=0.19,
        rho=RHO,
    )
    fields.update(changes)
    return hull_about_reference_point(**fields)


RUDDER = ControlFin("rudder", (-0.8, 0.0, -0.02), (0, -1, 0), 0.0133, 0.5, 0.26, 0.1, 0.5)
STERN = ControlFin("stern", (-0.8, 0.0, -0.02), (0, 0, -1), 0.0133, 0.7, 0.26, 0.1, 0.7)
PROP = Propeller(
    "prop", (-0.8, 0.0, -0.02), (1, 0, 0), 0.14, 0.4566, -0.4174, 0.07, -0.0585, 1525.0, 1.0,
    wake_fraction=0.056, thrust_deduction=0.1, torque_factor=0.1,
)  # fmt: skip


def _vehicle(hull: Hull | None = None, **changes) -> VehicleSpec:
    fields = dict(
        name="flowtest",
        hull=hull or _hull(),
        control_fins=(RUDDER, STERN),
        propellers=(PROP,),
        held_dofs=("Z", "psi"),
    )
    fields.update(changes)
    return VehicleSpec(**fields)


def _wrench(vehicle: VehicleSpec, nu, act=()) -> np.ndarray:
    """The plant's hydrodynamic wrench (Fossen frame, at the CG) at body velocity ``nu``,
    upright, the actuators (``VehicleSpec.controls`` order) at ``act`` (fins rad, rpm)."""
    sim = Simulator(vehicle, compiled=False)
    nu = np.asarray(nu, float)
    a = np.zeros(sim.model.na)
    for actuator, value in zip(vehicle.controls, act, strict=False):
        a[sim.model.actuator_actadr[sim.model.actuator(actuator.name).id]] = value
    return FLIP6 @ sim.hydro.wrench(np.eye(3), FLIP @ nu[:3], FLIP @ nu[3:], act=a)


def _term(vehicle_on, vehicle_off, nu, act=()) -> np.ndarray:
    return _wrench(vehicle_on, nu, act) - _wrench(vehicle_off, nu, act)


def _nu_co(nu) -> np.ndarray:
    """CO's velocity: ``v_CO = v + w x r_CO``, ``r_CO = -r_g``."""
    nu = np.asarray(nu, float)
    return np.concatenate((nu[:3] + np.cross(nu[3:], -R_G), nu[3:]))


def _to_cg(tau_co) -> np.ndarray:
    """A wrench at CO moved to the CG: the force, and the moment plus ``r_CO x f``."""
    tau_co = np.asarray(tau_co, float)
    return np.concatenate((tau_co[:3], tau_co[3:] + np.cross(-R_G, tau_co[:3])))


NU = np.array([1.2, -0.15, 0.25, 0.1, -0.2, 0.3])


# ---- speed-dependent linear damping -------------------------------------------------------
def test_speed_damping_is_the_co_matrix_scaled_by_exp_of_the_speed():
    """``-exp(-3 U) D_U nu`` with ``U = |v_CO|``, written at CO and moved to the CG; it opposes
    the motion (dissipates: ``tau . nu < 0``) and fades with speed."""
    term = _term(_vehicle(), _vehicle(_hull(speed_damping=None)), NU)
    nu_co = _nu_co(NU)
    expected = _to_cg(-math.exp(-3.0 * np.linalg.norm(nu_co[:3])) * D_U_CO @ nu_co)
    np.testing.assert_allclose(term, expected, rtol=1e-12, atol=1e-14)
    assert term @ NU < 0
    fast = NU * np.array([3, 1, 1, 1, 1, 1])
    slow_term = _term(_vehicle(), _vehicle(_hull(speed_damping=None)), fast)
    assert abs(slow_term[0]) < abs(term[0]) * 3 * math.exp(-3 * (3.6 - 1.2)) * 1.5


# ---- hull lift and drag -------------------------------------------------------------------
def test_lift_drag_is_lift_across_and_drag_along_the_flow():
    """In the x-z plane at CO: the force along the flow is ``-D`` and across it ``-L`` (the
    lift resists the cross-flow ``w``: a hull meeting the water from below, ``alpha > 0``, is
    pushed up, ``Z < 0``), ``C_L = C_La alpha``, ``C_D = C_D0 + k C_L^2``; moved to the CG."""
    hull_off = _hull(lift_drag=None)
    term = _term(_vehicle(), _vehicle(hull_off), NU)
    u, v, w = _nu_co(NU)[:3]
    alpha = math.atan2(w, u)
    speed2 = u * u + v * v + w * w
    cl = LIFT_DRAG.lift_slope * alpha
    lift = 0.5 * RHO * speed2 * 0.21 * cl
    drag = 0.5 * RHO * speed2 * 0.21 * (0.06 + LIFT_DRAG.induced_drag * cl**2)
    along = np.array([math.cos(alpha), 0.0, math.sin(alpha)])  # the x-z flow direction
    across = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])
    force = -drag * along - lift * across
    np.testing.assert_allclose(term, _to_cg(np.concatenate((force, np.zeros(3)))), rtol=1e-12)
    assert alpha > 0 and term[2] < 0
    # Fossen's wing: AR = b^2 / S, slope pi AR / (1 + sqrt(1 + (AR/2)^2)), k = 1/(pi e AR)
    ar = 0.19**2 / 0.21
    assert LIFT_DRAG.lift_slope == pytest.approx(math.pi * ar / (1 + math.sqrt(1 + ar**2 / 4)))
    assert LIFT_DRAG.induced_drag == pytest.approx(1 / (math.pi * 0.7 * ar))


# ---- Munk terms ---------------------------------------------------------------------------
def _m2c(m, nu):
    p, h = m[:3] @ nu, m[3:] @ nu
    c = np.zeros((6, 6))
    c[:3, 3:] = c[3:, :3] = -skew(p)
    c[3:, 3:] = -skew(h)
    return c


def test_masked_munk_terms_are_fossens_masked_m2c_at_co():
    """``-(mask o m2c(M_A, nu_CO)) nu_CO`` at CO, moved to the CG (the eight zeroed entries of
    REMUS 100); and a mask of ones is the full, frame-independent ``C_A`` at the CG."""
    nu_co = _nu_co(NU)
    no_munk = _vehicle(_hull(), control_fins=(), propellers=())
    base = _vehicle(_hull(munk_mask=np.zeros((6, 6))), control_fins=(), propellers=())
    term = _term(no_munk, base, NU)
    np.testing.assert_allclose(term, _to_cg(-(MASK * _m2c(M_A_CO, nu_co)) @ nu_co), atol=1e-12)
    full = _vehicle(_hull(munk_mask=np.ones((6, 6))), control_fins=(), propellers=())
    plain = _vehicle(_hull(munk_mask=None), control_fins=(), propellers=())
    np.testing.assert_allclose(_wrench(full, NU), _wrench(plain, NU), rtol=1e-12, atol=1e-12)
    # the masked entries carry the Munk moment: the pitch moment of a hull at incidence
    munk_pitch = _to_cg(-_m2c(M_A_CO, nu_co) @ nu_co)[4] - term[4]
    assert abs(munk_pitch) > 0.1


# ---- control fins ---------------------------------------------------------------------------
def test_rudder_lift_turns_the_bow_to_starboard():
    """A positive rudder angle pushes the tail to port (``Y < 0`` at ``x = -0.8``): the yaw
    moment ``N = x Y > 0`` turns the bow to starboard. ``Y = -1/2 rho S C_Ld U_h^2 delta`` with
    CO's ``U_h^2 = u^2 + v^2``, the drag ``-1/2 rho S C_D U_h^2 delta^2`` in surge, at the fin."""
    delta = 0.1
    hull = _hull()
    with_fin = _vehicle(hull, control_fins=(RUDDER,), propellers=())
    bare = _vehicle(hull, control_fins=(), propellers=())
    sim_on = _wrench(with_fin, NU, (delta,))
    term = sim_on - _wrench(bare, NU)
    u, v = _nu_co(NU)[:2]
    q = 0.5 * RHO * 0.0133 * (u * u + v * v)
    force = np.array([-q * 0.5 * delta**2, -q * 0.5 * delta, 0.0])
    r = np.array(RUDDER.position)
    np.testing.assert_allclose(term, np.concatenate((force, np.cross(r, force))), rtol=1e-12)
    assert term[5] > 0
    at_rest = _wrench(with_fin, np.zeros(6), (delta,)) - _wrench(bare, np.zeros(6))
    assert not at_rest.any()


def test_stern_plane_lift_pitches_the_nose_down():
    """A positive stern-plane angle lifts the tail (``Z < 0`` at ``x = -0.8``): the pitch
    moment ``M = -x Z < 0`` puts the nose down; ``U_v^2 = u^2 + w^2``."""
    delta = 0.1
    hull = _hull()
    term = _wrench(_vehicle(hull, control_fins=(STERN,), propellers=()), NU, (delta,))
    term -= _wrench(_vehicle(hull, control_fins=(), propellers=()), NU)
    u, _, w = _nu_co(NU)[:3]
    z = -0.5 * RHO * 0.0133 * 0.7 * (u * u + w * w) * delta
    assert term[2] == pytest.approx(z, rel=1e-12)
    assert term[4] == pytest.approx(0.8 * z - 0.02 * term[0], rel=1e-12)
    assert term[4] < 0


# ---- propeller --------------------------------------------------------------------------------
@pytest.mark.parametrize("rpm", [1525.0, 800.0, -600.0])
def test_propeller_thrust_from_the_advance_ratio(rpm):
    """``(1 - t) rho D^4 K_T(J) n^2`` with ``J = V_a / (n D)``, ``V_a = (1 - w) U``, and the roll
    moment ``0.1 rho D^5 K_Q(J) n^2``; astern (``n < 0``) the ``J = 0`` coefficients with the
    sign of ``n``. The thrust falls with the advance speed (a loaded propeller unloads)."""
    hull = _hull()
    on = _vehicle(hull, control_fins=(), propellers=(PROP,))
    bare = _vehicle(hull, control_fins=(), propellers=())
    term = _wrench(on, NU, (rpm,)) - _wrench(bare, NU)
    n = rpm / 60
    speed = np.linalg.norm(_nu_co(NU)[:3])
    if n > 0:
        j = (1 - 0.056) * speed / (n * 0.14)
        kt, kq = 0.4566 - 0.4174 * j, 0.07 - 0.0585 * j
    else:
        kt, kq = 0.4566, 0.07
    thrust = 0.9 * RHO * 0.14**4 * kt * n * abs(n)
    torque = 0.1 * RHO * 0.14**5 * kq * n * abs(n)
    force = np.array([thrust, 0.0, 0.0])
    expected = np.concatenate((force, np.cross(PROP.position, force) + [torque, 0.0, 0.0]))
    np.testing.assert_allclose(term, expected, rtol=1e-12, atol=1e-15)
    assert PROP.thrust(rpm, speed, RHO) == pytest.approx((thrust, torque / 0.1), rel=1e-12)
    if n > 0:
        assert PROP.thrust(rpm, speed + 0.5, RHO)[0] < thrust


# ---- the actuators in MuJoCo ------------------------------------------------------------------
def test_fin_and_propeller_states_follow_their_lags_and_limits():
    """The commanded angle and rpm are clipped to the limits; the actuator's activation (the
    fin angle, the shaft speed) follows a first-order lag: 1 - e^-1 of the step after T."""
    sim = Simulator(_vehicle())
    sim.reset(velocity=(1.0, 0, 0, 0, 0, 0))
    sim.apply_command(PlantCommand(controls={"rudder": 0.1, "stern": 1.0, "prop": 1000.0}))
    sim.step(50)  # 0.1 s: the fins' time constant
    s = sim.control_states()
    assert s["rudder"] == pytest.approx(0.1 * (1 - math.exp(-1)), rel=1e-9)
    assert s["stern"] == pytest.approx(0.26 * (1 - math.exp(-1)), rel=1e-9)
    assert s["prop"] == pytest.approx(1000 * (1 - math.exp(-0.1)), rel=1e-9)
    with pytest.raises(InputError, match="unknown control fins or propellers"):
        sim.apply_command(PlantCommand(controls={"elevator": 0.1}))


def test_validation_names_the_field():
    with pytest.raises(InputError, match="rudder.lift_axis must be normal to the hull axis"):
        ControlFin("rudder", (0, 0, 0), (1, 0, 0), 0.01, 0.5, 0.2, 0.1)
    with pytest.raises(InputError, match="prop.time_constant"):
        dataclasses.replace(PROP, time_constant=0.0)
    with pytest.raises(InputError, match="duplicate actuator names"):
        _vehicle(control_fins=(RUDDER, RUDDER))
    with pytest.raises(InputError, match="speed_damping is not positive semidefinite"):
        _hull(speed_damping=-D_U_CO)


@pytest.mark.parametrize("current", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.05)])
def test_compiled_loop_is_bitwise_the_numpy_reference_with_the_flow_terms(current):
    v = _vehicle()
    sims = [Simulator(v, current=current, compiled=c) for c in (True, False)]
    assert sims[0].compiled and not sims[1].compiled
    for sim in sims:
        sim.reset(pose=(0, 0, 1.0, 0.05, -0.1, 0.4), velocity=(1.5, 0.1, 0.2, 0.1, 0.05, -0.1))
        sim.apply_command(PlantCommand(controls={"rudder": 0.2, "stern": -0.15, "prop": 1400}))
        sim.step(1000)
    np.testing.assert_array_equal(sims[0].data.qpos, sims[1].data.qpos)
    np.testing.assert_array_equal(sims[0].data.qvel, sims[1].data.qvel)
    np.testing.assert_array_equal(sims[0].data.act, sims[1].data.act)


def test_flow_point_defaults_to_the_reference_point():
    hull = _hull()
    np.testing.assert_allclose(hull.flow_point, -R_G)
    np.testing.assert_allclose(
        hull.speed_damping, transport(-R_G).T @ D_U_CO @ transport(-R_G), atol=1e-15
    )
