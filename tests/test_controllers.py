"""Controllers and registry: designs, mappings, sequencing and bad input (no MuJoCo stepping)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from odyssey_sim.closed_loop.scenarios import DEFAULT_OFFSET
from odyssey_sim.controllers.direct_lqr import DirectLQR
from odyssey_sim.controllers.nonlinear_thruster import NonlinearThruster
from odyssey_sim.controllers.split_zoh import SplitZOH, cycle_model
from odyssey_sim.conventions import wrap_angle
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Measurement
from odyssey_sim.linear.discretize import even_widths, rotating_zoh_constant_rate
from odyssey_sim.linear.model import hover_linear_model, transmission_zeros
from odyssey_sim.linear.weights import DEFAULT_Q, DEFAULT_R
from odyssey_sim.registry import list_controllers, make_controller


def meas(state=(0.0,) * 6, t=0.0, alpha=0.0):
    return Measurement(
        t=t,
        state=np.array(state, dtype=float),
        unit_angles={"assembly": alpha},
        unit_rates={"assembly": 0.0},
    )


def ideal_force(cmd):
    """``(u_U, u_V)`` of a command's ideal wrench (N)."""
    return np.array([cmd.ideal_wrench[0], cmd.ideal_wrench[2]])


def vectored_thrust(cmd):
    """Total thrust of Odyssey's pair (N), ``None`` when the unit is not commanded."""
    unit = cmd.units.get("assembly")
    return None if unit is None else sum(unit.thrust)


def assembly(cmd):
    """The assembly's UnitCommand."""
    return cmd.units["assembly"]


# ---- registry & bad input ------------------------------------------------------------------
def test_registry_names():
    assert list_controllers() == [
        "direct-lqr",
        "nonlinear-thruster",
        "split-zoh",
        "dp-allocation",
        "transit-lqr",
    ]
    for name in list_controllers():
        vehicle = "remus100" if name == "transit-lqr" else "odyssey4"  # fins and a propeller
        assert make_controller(name, vehicle=vehicle).name == name


@pytest.mark.parametrize(
    "name, options, match",
    [
        ("pid", {}, "must be one of direct-lqr, nonlinear-thruster, split-zoh"),
        ("split-zoh", {"cycle": 0.0}, "cycle"),
        ("split-zoh", {"cycle": -1.0}, "cycle"),
        ("nonlinear-thruster", {"cycle": float("nan")}, "cycle"),
        ("split-zoh", {"n": 0}, "n "),
        ("split-zoh", {"n": 2.5}, "n "),
        ("split-zoh", {"n": True}, "n "),
        ("split-zoh", {"a": 0.0}, "a"),
        ("split-zoh", {"b": -1e-3}, "b"),
        ("split-zoh", {"Q": [1, 1, -1, 1, 1, 1]}, "positive semidefinite"),
        ("direct-lqr", {"Q": [1, 1, -1, 1, 1, 1]}, "positive semidefinite"),
        ("direct-lqr", {"R": [1.0, 0.0]}, "positive definite"),
        ("direct-lqr", {"Q": [1, 1, np.nan, 1, 1, 1]}, "NaN"),
        ("direct-lqr", {"cycle": 1.0}, "cycle is not an option of controller 'direct-lqr'"),
        ("split-zoh", {"design": "bogus"}, "design"),
        ("nonlinear-thruster", {"width": 0.0}, "width"),
    ],
)
def test_bad_input(name, options, match):
    with pytest.raises(InputError, match=match):
        make_controller(name, **options)


# ---- direct LQR --------------------------------------------------------------------------------
def test_direct_lqr_poles_near_paper_and_unsaturated():
    """Slow |p| ~ 1 and fast |p| ~ 3.6 rad/s (paper §2); the linear response from the default
    offset stays within the 200 N limit (the selection rule of the module docstring)."""
    c = DirectLQR()
    mags = np.abs(c.design.poles)
    assert np.all(c.design.poles.real < 0)
    assert 0.85 <= mags.min() <= 1.15, mags
    assert 3.3 <= mags.max() <= 4.0, mags
    # no closed-loop pole trapped at the transmission zeros
    zeros = transmission_zeros(hover_linear_model())
    assert np.min(np.abs(c.design.poles[:, None] - zeros[None, :])) > 0.3
    step = expm(c.design.closed_loop * 0.01)
    x, peak = np.array(DEFAULT_OFFSET), 0.0
    for _ in range(3000):
        peak = max(peak, float(np.linalg.norm(c.K @ x)))
        x = step @ x
    assert 150.0 < peak <= 200.0


def test_direct_lqr_command_and_clip():
    c = DirectLQR()
    x = np.array([0.01, -0.02, 0.001, 0, 0, 0])
    cmd = c.update(meas(x))
    np.testing.assert_allclose(ideal_force(cmd), -c.K @ x, rtol=1e-12)
    assert vectored_thrust(cmd) is None
    big = c.update(meas([5.0, 5.0, 0, 0, 0, 0]))
    assert math.hypot(*ideal_force(big)) == pytest.approx(200.0)
    u = -c.K @ np.array([5.0, 5.0, 0, 0, 0, 0])
    assert math.atan2(ideal_force(big)[1], ideal_force(big)[0]) == pytest.approx(
        math.atan2(u[1], u[0])
    )
    np.testing.assert_allclose(np.diag(c.Q), DEFAULT_Q)
    np.testing.assert_allclose(np.diag(c.R), DEFAULT_R)


# ---- nonlinear thruster (eq. 2) ---------------------------------------------------------------
def test_wrap_angle_scalar_path_matches_array_path():
    angles = np.r_[np.linspace(-20, 20, 2001), np.pi, -np.pi, 3 * np.pi]
    wrapped = wrap_angle(angles)
    for a, w in zip(angles, wrapped, strict=True):
        assert wrap_angle(float(a)) == w
        assert -np.pi < w <= np.pi


def test_nonlinear_mapping_direction_magnitude_rate():
    c = NonlinearThruster(cycle=1.0)
    assert c.max_rate == pytest.approx(2 * math.pi)
    # X behind the set-point (X < 0) -> the LQR pushes forward: u_U > 0, reference 0
    x = np.array([-0.01, 0, 0, 0, 0, 0])
    u = -c.K @ x
    ref, thrust, rate = c.mapping(x, 0.0)
    assert ref == pytest.approx(math.atan2(u[1], u[0]))
    assert abs(ref) < 0.05  # numpy order atan2(u_V, u_U): nearly forward
    assert thrust == pytest.approx(np.hypot(*u)) and thrust >= 0
    # shortest way: 3.0 rad ahead -> turn back at full rate; 3.5 rad ahead -> wrap, turn on
    assert c.mapping(x, ref + 3.0)[2] == pytest.approx(-c.max_rate)
    assert c.mapping(x, ref + 3.5)[2] == pytest.approx(c.max_rate)
    # smoothed near zero: proportional in a band of +-width
    assert c.mapping(x, ref + 0.5 * c.width)[2] == pytest.approx(-0.5 * c.max_rate)
    t = NonlinearThruster(signum="tanh", width=0.1)
    assert t.mapping(x, ref + 0.05)[2] == pytest.approx(-t.max_rate * math.tanh(0.5))
    # thrust is applied along the current direction, never negative, even when pointing away
    cmd = c.update(meas(x, alpha=ref + math.pi))
    assert vectored_thrust(cmd) == pytest.approx(thrust) and assembly(cmd).angle is None
    assert assembly(c.update(meas(np.zeros(6)))).rate == 0.0  # no force: hold


# ---- split ZOH -----------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2])
def test_split_zoh_n_below_3_is_accepted_but_has_no_stabilising_design(n):
    """n = 1 and 2 are valid options, but not stabilisable: one level held over a whole turn
    averages its direction out, and two half-turn levels push along one axis, in opposite
    senses. The drift modes (eigenvalue 1) fail the PBH test: ``[Phi - I, Gamma]`` has
    ``sigma_min / sigma_max`` ~ 1e-17 for both, 2e-4 for n = 3. The design raises InputError
    rather than returning a gain that leaves a pole on the unit circle (what the Riccati
    solver returned for n = 1, |z| = 1 - 2e-16, or for n = 2 before the damping changed)."""
    with pytest.raises(InputError, match="no stabilising solution"):
        SplitZOH(n=n)


def test_lqr_designs_refuse_a_model_that_is_not_stabilisable():
    """A pure integrator no input reaches: continuous and discrete LQR both raise, naming why."""
    from odyssey_sim.linear.design import dlqr, lqr

    a = np.array([[0.0, 0.0], [0.0, -1.0]])
    b = np.array([[0.0], [1.0]])
    with pytest.raises(InputError, match="not stabilisable|no stabilising"):
        lqr(a, b, np.eye(2), np.eye(1))
    with pytest.raises(InputError, match="not stabilisable|no stabilising"):
        dlqr(np.array([[1.0, 0.0], [0.0, 0.5]]), b, np.eye(2), np.eye(1))


@pytest.mark.parametrize("n", [3, 4, 6])
def test_split_zoh_design_stabilises_any_n(n):
    c = SplitZOH(n=n)
    assert c.K.shape == (n, 7)
    assert np.max(np.abs(c.lqr.poles)) < 1.0
    assert c.update_period == pytest.approx(1.0 / n)


def test_split_zoh_models():
    m = hover_linear_model()
    Bc, Bs = m.B[:, :1], m.B[:, 1:]
    Phi, Gam = cycle_model(1.0, 4, design="exact")
    P2, G2 = rotating_zoh_constant_rate(m.A, Bc, Bs, even_widths(1.0, 4), alpha0=-math.pi / 4)
    np.testing.assert_allclose(Gam, G2, rtol=1e-12)
    _, Gq = cycle_model(1.0, 4, design="quarter")
    # quarter-axis: channel 1 on +U, 2 on +V, 3 on -U, 4 on -V (eq. 6)
    w = 0.25
    hold = expm(np.block([[m.A, m.B], [np.zeros((2, 8))]]) * w)[:6, 6:]
    dirs = [(1, 0), (0, 1), (-1, 0), (0, -1)]
    for i, d in enumerate(dirs):
        expected = expm(m.A * w * (3 - i)) @ hold @ np.array(d, dtype=float)
        np.testing.assert_allclose(Gq[:, i], expected, rtol=1e-9, atol=1e-15)
    # exact centred channels = quarter ones scaled by ~sinc(pi/4) = 0.900 (dominant term)
    ratio = np.linalg.norm(Gam, axis=0) / np.linalg.norm(Gq, axis=0)
    np.testing.assert_allclose(ratio, math.sin(math.pi / 4) / (math.pi / 4), rtol=0.02)


def test_split_zoh_sequencing_delay_state_and_phase_lock():
    c = SplitZOH()
    c.reset(meas(alpha=4 * math.pi + 0.1))  # two turns accrued: lock to the nearest equivalent
    assert c.alpha_lock == pytest.approx(4 * math.pi - math.pi / 4)
    x = np.array(DEFAULT_OFFSET)
    cmds = [c.update(meas(x, t=0.25 * j)) for j in range(8)]
    assert [k.subinterval for k in cmds] == [1, 2, 3, 4, 1, 2, 3, 4]
    u0 = c.levels(x, 0.0)
    np.testing.assert_allclose([vectored_thrust(k) for k in cmds[:4]], u0)
    np.testing.assert_allclose([vectored_thrust(k) for k in cmds[4:]], c.levels(x, u0[-1]))
    for j, k in enumerate(cmds):
        assert assembly(k).rate == pytest.approx(2 * math.pi)
        assert assembly(k).angle == pytest.approx(c.alpha_lock + 2 * math.pi * 0.25 * j)
    assert len(c.history) == 2


@pytest.mark.slow
def test_split_zoh_sweep_option():
    c = SplitZOH(sweep_amplitude=1.0)
    assert c.update_period == pytest.approx(0.002) and c.continuous_time  # streamed at 500 Hz
    c.reset(meas())
    cmds = [c.update(meas(np.array(DEFAULT_OFFSET), t=0.002 * j)) for j in range(1000)]
    ang = np.array([assembly(k).angle for k in cmds])
    assert np.max(np.abs(ang)) <= 1.0 + 1e-12 and ang[0] == pytest.approx(1.0)
    assert ang[125] == pytest.approx(0.0, abs=1e-9) and ang[250] == pytest.approx(-1.0)
    assert ang[500] == pytest.approx(1.0)  # a new cycle starts at t = 1.0 s
    assert [cmds[j].subinterval for j in (0, 124, 125, 999)] == [1, 1, 2, 4]
    assert len(c.history) == 2  # t = 0 and t = 1.0 s (call 500 is t = 1.0 s)
    assert np.max(np.abs(c.lqr.poles)) < 1.0


def test_predict_is_the_discrete_closed_loop():
    c = SplitZOH()
    x0 = np.array(DEFAULT_OFFSET)
    pred = c.predict(x0, 5)
    x, d = x0.copy(), 0.0
    for k in range(5):
        u = np.clip(-c.K @ np.append(x, d), -200, 200)
        x, d = c.Phi @ x + c.Gamma @ u, u[-1]
        np.testing.assert_allclose(pred[k + 1], x)
