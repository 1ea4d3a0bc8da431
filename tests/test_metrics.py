"""Settling metrics on synthetic signals with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.metrics import (
    DEFAULT_BAND,
    DEFAULT_DEADBAND,
    DWELL_FRACTION,
    METRIC_KEYS,
    ReversalDeadband,
    SettlingBand,
    acceptable,
    azimuth_travel,
    compute_metrics,
    integral_errors,
    overshoot,
    settling_time,
    sign_changes,
)
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.errors import InputError
from odyssey_sim.io.tables import format_metrics_table

DEG = math.pi / 180.0
DESIGN_KEYS = {
    "controller",
    "cycle_s",
    "duration_s",
    "settling_time_s",
    "overshoot",
    "peak_thrust_N",
    "thrust_effort_Ns",
    "azimuth_travel_rad",
    "thrust_reversals",
    "final_error",
    "diverged",
    # added with the held DOFs (keys may be added, never removed)
    "holding_rms",
    # the settling dwell and the integral errors
    "settle_dwell_s",
    "iae",
    "ise",
}


def make_traj(
    t: np.ndarray,
    *,
    X: np.ndarray | float = 0.0,
    Z: np.ndarray | float = 0.0,
    theta: np.ndarray | float = 0.0,
    force: np.ndarray | None = None,
    thrust: np.ndarray | None = None,
    azimuth: np.ndarray | None = None,
) -> Trajectory:
    """A Trajectory of a one-unit, two-thruster vehicle with the given signals and zeros
    everywhere else; ``force`` is ``(F_x, F_z)`` (N, 2) in the vertical plane."""
    t = np.asarray(t, dtype=float)
    n = t.size
    state = np.zeros((n, 6))
    state[:, 0] = X
    state[:, 1] = Z
    state[:, 2] = theta
    pose = np.zeros((n, 6))
    pose[:, 0], pose[:, 2], pose[:, 4] = state[:, 0], state[:, 1], state[:, 2]
    z2 = np.zeros((n, 2))
    applied = np.zeros((n, 3))
    if force is not None:
        f = np.asarray(force, dtype=float)
        applied = np.column_stack((f[:, 0], np.zeros(n), f[:, 1])) if f.shape[-1] == 2 else f
    return Trajectory(
        t=t,
        state=state,
        pose=pose,
        nu=np.zeros((n, 6)),
        pos_mj=np.zeros((n, 3)),
        quat_mj=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        unit_names=("assembly",),
        unit_angle=np.zeros((n, 1)),
        unit_angle_ref=np.full((n, 1), np.nan),
        unit_rate=np.zeros((n, 1)),
        thruster_names=("thruster_port", "thruster_starboard"),
        unit_thrusters=((0, 1),),
        thrust_cmd=z2.copy(),
        thrust_actual=z2.copy() if thrust is None else np.asarray(thrust, dtype=float),
        ideal_wrench_cmd=np.zeros((n, 6)),
        ideal_wrench_actual=np.zeros((n, 6)),
        applied_force=applied,
        azimuth=np.zeros((n, 1)) if azimuth is None else np.asarray(azimuth, float).reshape(n, -1),
        subinterval=np.full(n, -1),
    )


def _grid(duration: float, dt: float) -> np.ndarray:
    return np.arange(int(round(duration / dt)) + 1) * dt


def _damped(t: np.ndarray, x0: float, zeta: float, wn: float) -> np.ndarray:
    """Free response from x0 at rest of x'' + 2 zeta wn x' + wn^2 x = 0."""
    wd = wn * math.sqrt(1 - zeta**2)
    return (
        x0
        * np.exp(-zeta * wn * t)
        * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    )


# ---- contract ------------------------------------------------------------------------------
def test_metric_keys_equal_design_contract() -> None:
    t = _grid(5.0, 0.01)
    m = compute_metrics(make_traj(t, X=0.3 * np.exp(-t)), "direct-lqr", None)
    assert set(m) == DESIGN_KEYS
    assert set(METRIC_KEYS) == DESIGN_KEYS and len(METRIC_KEYS) == len(DESIGN_KEYS)
    for key in ("settling_time_s", "overshoot", "final_error", "holding_rms", "iae", "ise"):
        assert set(m[key]) == {"X", "Z", "theta"}
    assert m["controller"] == "direct-lqr"
    assert m["cycle_s"] is None
    assert m["duration_s"] == pytest.approx(5.0, abs=1e-12)


def _assert_plain_json(obj: object) -> None:
    if isinstance(obj, dict):
        for v in obj.values():
            _assert_plain_json(v)
    else:
        assert obj is None or type(obj) in (str, float, int, bool), (obj, type(obj))
        if type(obj) is float:
            assert math.isfinite(obj)


def test_plain_python_types() -> None:
    t = _grid(10.0, 0.01)
    m = compute_metrics(
        make_traj(
            t,
            X=_damped(t, 0.3, 0.3, 2.0),
            force=np.column_stack([np.sin(t), np.cos(t)]),
            thrust=np.column_stack([np.sin(t), np.sin(t)]) * 10,
            azimuth=np.sin(t),
        ),
        "split-zoh",
        np.float64(1.0),
    )
    _assert_plain_json(m)
    assert type(m["cycle_s"]) is float
    assert type(m["thrust_reversals"]) is int
    assert type(m["diverged"]) is bool
    json.dumps(m, allow_nan=False)


# ---- settling band ---------------------------------------------------------------------------
def test_band_definition() -> None:
    assert DEFAULT_BAND.rel == 0.02
    assert DEFAULT_BAND.width("X", 0.3) == 0.01  # 2 % of 0.3 m = 6 mm < 1 cm floor
    assert DEFAULT_BAND.width("Z", -2.0) == pytest.approx(0.04)  # 2 % of |offset|
    assert DEFAULT_BAND.width("theta", 5 * DEG) == pytest.approx(0.1 * DEG)  # 0.1 deg floor
    assert DEFAULT_BAND.width("theta", 10 * DEG) == pytest.approx(0.2 * DEG)  # 2 % of 10 deg
    assert DEFAULT_BAND.width("X", 0.0) == 0.01


@pytest.mark.parametrize(
    "kwargs", [{"rel": -0.1}, {"floor_X": 0.0}, {"floor_theta": math.nan}, {"rel": True}]
)
def test_band_validation(kwargs: dict[str, float]) -> None:
    with pytest.raises(InputError):
        SettlingBand(**kwargs)


def test_band_unknown_state() -> None:
    with pytest.raises(InputError, match="Xdot"):
        DEFAULT_BAND.width("Xdot", 1.0)


# ---- settling time ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("x0", "tau", "band"),
    [
        (0.3, 2.0, 0.01),  # floor-dominated band: T = tau ln 30
        (-1.0, 1.5, 0.02),  # 2 %-dominated band, negative offset: T = tau ln 50
    ],
)
def test_exponential_settling_time(x0: float, tau: float, band: float) -> None:
    dt = 0.01
    t = _grid(30.0, dt)
    m = compute_metrics(make_traj(t, X=x0 * np.exp(-t / tau)), "c", None)
    expected = tau * math.log(abs(x0) / band)
    got = m["settling_time_s"]["X"]
    assert expected <= got < expected + dt  # to one sample
    # Z, theta identically zero: inside their bands from the start
    assert m["settling_time_s"]["Z"] == 0.0
    assert m["settling_time_s"]["theta"] == 0.0


def test_theta_settling_uses_deg_floor() -> None:
    dt = 0.01
    t = _grid(20.0, dt)
    tau = 1.0
    m = compute_metrics(make_traj(t, theta=5 * DEG * np.exp(-t / tau)), "c", None)
    expected = tau * math.log(5.0 / 0.1)
    assert expected <= m["settling_time_s"]["theta"] < expected + dt


def test_settling_time_measured_from_t0() -> None:
    dt = 0.01
    t = 100.0 + _grid(20.0, dt)
    m = compute_metrics(make_traj(t, X=0.3 * np.exp(-(t - 100.0))), "c", None)
    expected = math.log(30.0)
    assert expected <= m["settling_time_s"]["X"] < expected + dt


def test_settling_damped_oscillation_last_exit() -> None:
    # Envelope-based bound: the response stays within the band once the envelope does, and
    # the sample-based settling time lies between the last band crossing and that bound.
    dt = 0.001
    t = _grid(30.0, dt)
    zeta, wn, x0 = 0.2, 2.0, 0.3
    x = _damped(t, x0, zeta, wn)
    band = 0.01
    ts = compute_metrics(make_traj(t, X=x), "c", None)["settling_time_s"]["X"]
    k_last_out = np.flatnonzero(np.abs(x) > band)[-1]
    assert ts == pytest.approx(t[k_last_out + 1], abs=1e-12)
    envelope = x0 / math.sqrt(1 - zeta**2)  # amplitude of the damped sinusoid
    assert ts <= math.log(envelope / band) / (zeta * wn) + dt


def test_never_settling_sine_is_none() -> None:
    t = _grid(30.0, 0.01)
    m = compute_metrics(make_traj(t, X=0.3 * np.cos(2 * t)), "c", 1.0)
    assert m["settling_time_s"]["X"] is None
    assert not acceptable(m)


def test_starts_inside_band_is_zero_and_leaves_then_returns() -> None:
    t = _grid(10.0, 0.1)
    assert settling_time(t, np.full(t.size, 0.005), 0.01) == 0.0
    x = np.full(t.size, 0.005)
    x[30:50] = 0.05  # excursion from t = 3.0 to 4.9 s
    assert settling_time(t, x, 0.01) == pytest.approx(5.0, abs=1e-12)


def test_last_sample_outside_is_none() -> None:
    t = _grid(10.0, 0.1)
    x = np.zeros(t.size)
    x[-1] = 1.0
    assert settling_time(t, x, 0.01) is None


def test_band_edge_is_inside() -> None:
    t = np.array([0.0, 1.0, 2.0])
    assert settling_time(t, np.array([0.5, 0.01, 0.01]), 0.01) == 1.0


# ---- overshoot -------------------------------------------------------------------------------
@pytest.mark.parametrize("zeta", [0.1, 0.3, 0.6])
@pytest.mark.parametrize("x0", [0.3, -0.4])
def test_damped_overshoot_known(zeta: float, x0: float) -> None:
    t = _grid(20.0, 1e-3)
    m = compute_metrics(make_traj(t, Z=_damped(t, x0, zeta, 2.0)), "c", None)
    expected = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m["overshoot"]["Z"] == pytest.approx(expected, rel=1e-5)


def test_no_crossing_overshoot_zero() -> None:
    t = _grid(10.0, 0.01)
    m = compute_metrics(make_traj(t, X=0.3 * np.exp(-t), theta=-5 * DEG * np.exp(-t)), "c", None)
    assert m["overshoot"]["X"] == 0.0
    assert m["overshoot"]["theta"] == 0.0


def test_overshoot_none_below_floor() -> None:
    t = _grid(10.0, 0.01)
    m = compute_metrics(make_traj(t, X=0.3 * np.exp(-t), Z=0.005 * np.cos(t)), "c", None)
    assert m["overshoot"]["Z"] is None  # |Z0| = 5 mm < 1 cm floor
    assert m["overshoot"]["theta"] is None  # theta0 = 0
    assert overshoot(np.array([0.01, -0.005]), 0.01) == pytest.approx(0.5)  # at the floor: defined
    assert overshoot(np.array([0.3, 0.0]), 0.01) == 0.0  # reaching zero is not overshoot


def test_overshoot_theta_pitch_offset() -> None:
    t = _grid(20.0, 1e-3)
    zeta = 0.25
    m = compute_metrics(make_traj(t, theta=_damped(t, 5 * DEG, zeta, 1.5)), "c", None)
    expected = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert m["overshoot"]["theta"] == pytest.approx(expected, rel=1e-5)


# ---- thrust, effort, azimuth -------------------------------------------------------------------
def test_constant_force_peak_and_effort() -> None:
    t = _grid(12.5, 0.01)
    f = np.tile([30.0, -40.0], (t.size, 1))  # |F| = 50 N
    m = compute_metrics(make_traj(t, force=f), "c", None)
    assert m["peak_thrust_N"] == pytest.approx(50.0, rel=1e-15)
    assert m["thrust_effort_Ns"] == pytest.approx(50.0 * 12.5, rel=1e-12)


def test_rotating_force_effort_and_peak() -> None:
    # |F| = 20 + 10 sin(t): peak 30 at t = pi/2, integral over [0, 2 pi] = 40 pi.
    t = np.linspace(0.0, 2 * math.pi, 20001)
    mag = 20 + 10 * np.sin(t)
    f = np.column_stack([mag * np.cos(3 * t), mag * np.sin(3 * t)])
    m = compute_metrics(make_traj(t, force=f), "c", None)
    assert m["peak_thrust_N"] == pytest.approx(30.0, rel=1e-9)
    assert m["thrust_effort_Ns"] == pytest.approx(40 * math.pi, rel=1e-7)


def test_effort_nonuniform_grid_trapezoid() -> None:
    t = np.array([0.0, 1.0, 3.0])
    f = np.array([[0.0, 0.0], [0.0, 2.0], [4.0, 0.0]])
    m = compute_metrics(make_traj(t, force=f), "c", None)
    assert m["thrust_effort_Ns"] == pytest.approx(0.5 * 2 * 1 + 0.5 * (2 + 4) * 2)


def test_sawtooth_azimuth_travel() -> None:
    # 5 teeth, each a ramp 0 -> h over 1 s then an instantaneous drop h: travel = 2 h per tooth.
    h = 1.2
    teeth, per = 5, 100
    t = np.arange(teeth * per) * 0.01
    az = h * (np.arange(teeth * per) % per) / (per - 1)
    m = compute_metrics(make_traj(t, azimuth=az), "c", 1.0)
    assert m["azimuth_travel_rad"] == pytest.approx(
        2 * h * teeth - h, rel=1e-12
    )  # last drop absent


def test_constant_spin_travel_and_sweep() -> None:
    t = _grid(10.0, 0.001)
    assert azimuth_travel(2 * math.pi / 1.0 * t) == pytest.approx(20 * math.pi, rel=1e-12)
    amp = 0.7  # alpha_bar cos(2 pi t / dt): 4 alpha_bar per cycle, 10 cycles
    assert azimuth_travel(amp * np.cos(2 * math.pi * t)) == pytest.approx(40 * amp, rel=1e-9)
    assert azimuth_travel(np.array([0.0])) == 0.0


# ---- thrust reversals --------------------------------------------------------------------------
@pytest.mark.parametrize("k", [0, 1, 4, 7])
def test_square_wave_reversals(k: int) -> None:
    t = _grid(8.0, 0.01)
    level = np.where((np.floor(t / 8.0 * (k + 1)) % 2) == 0, 30.0, -30.0)
    level[-1] = level[-2]
    thrust = np.column_stack([level / 2, level / 2])
    m = compute_metrics(make_traj(t, thrust=thrust), "c", 1.0)
    assert m["thrust_reversals"] == k


def test_sine_reversals_count() -> None:
    # 50 sin(2 pi f t) with f = 0.5 Hz over 10.25 s: zero crossings at t = 1, 2, ..., 10.
    t = _grid(10.25, 0.01)
    level = 50 * np.sin(math.pi * t)
    m = compute_metrics(make_traj(t, thrust=np.column_stack([level, 0 * level])), "c", 1.0)
    assert m["thrust_reversals"] == 10


def test_deadband_ignores_chatter_and_uses_sum() -> None:
    t = _grid(10.0, 0.01)
    rng = np.random.default_rng(0)
    chatter = 0.4 * rng.uniform(-1, 1, t.size)  # |.| < 0.5 N floor
    assert sign_changes(chatter, DEFAULT_DEADBAND.width(chatter)) == 0
    level = np.where(t < 5.0, 40.0, -40.0) + chatter
    assert sign_changes(level, DEFAULT_DEADBAND.width(level)) == 1
    # +20 / -20 on the two thrusters: sum zero, no vectored reversal
    thrust = np.column_stack([np.full(t.size, 20.0), np.full(t.size, -20.0)])
    assert compute_metrics(make_traj(t, thrust=thrust), "c", 1.0)["thrust_reversals"] == 0


def test_deadband_relative_part() -> None:
    # peak 200 N -> deadband 2 N: a dip to -1.5 N is ignored, a dip to -2.5 N counts twice.
    dead = ReversalDeadband()
    assert dead.width(np.array([200.0, -10.0])) == pytest.approx(2.0)
    assert dead.width(np.array([10.0])) == 0.5
    base = np.array([200.0, 100.0, -1.5, 100.0])
    assert sign_changes(base, dead.width(base)) == 0
    base[2] = -2.5
    assert sign_changes(base, dead.width(base)) == 2


def test_ideal_force_controller_zero_reversals() -> None:
    t = _grid(5.0, 0.01)
    m = compute_metrics(
        make_traj(t, force=np.column_stack([np.sin(5 * t), np.cos(5 * t)])), "direct-lqr", None
    )
    assert m["thrust_reversals"] == 0


# ---- final error, divergence -------------------------------------------------------------------
def test_final_error_abs() -> None:
    t = np.array([0.0, 1.0, 2.0])
    m = compute_metrics(
        make_traj(t, X=np.array([0.3, 0.1, -0.02]), Z=np.array([0.3, 0.0, 0.04]), theta=-0.003),
        "c",
        None,
    )
    assert m["final_error"] == {"X": 0.02, "Z": 0.04, "theta": 0.003}


def test_nan_state_forces_diverged_and_json_ok() -> None:
    t = _grid(10.0, 0.01)
    x = 0.3 * np.exp(t)
    x[-50:] = np.nan
    traj = make_traj(t, X=x, Z=0.3 * np.exp(-t), force=np.tile([np.inf, 0.0], (t.size, 1)))
    m = compute_metrics(traj, "nonlinear-thruster", 1.1, diverged=False)
    assert m["diverged"] is True
    assert m["settling_time_s"] == {"X": None, "Z": None, "theta": None}
    assert m["overshoot"]["X"] is None
    assert m["final_error"]["X"] is None
    assert m["final_error"]["Z"] == pytest.approx(0.3 * math.exp(-10.0))
    assert m["peak_thrust_N"] is None and m["thrust_effort_Ns"] is None
    text = json.dumps(m, allow_nan=False)
    assert "NaN" not in text and "Infinity" not in text
    assert not acceptable(m)


def test_nonfinite_thrust_and_azimuth_are_none() -> None:
    t = _grid(1.0, 0.1)
    thrust = np.zeros((t.size, 2))
    thrust[3, 0] = np.nan
    az = np.zeros(t.size)
    az[2] = -np.inf
    m = compute_metrics(make_traj(t, thrust=thrust, azimuth=az), "c", 1.0)
    assert m["diverged"] is True
    assert m["thrust_reversals"] is None and m["azimuth_travel_rad"] is None
    json.dumps(m, allow_nan=False)


def test_diverged_flag_passed_through() -> None:
    t = _grid(10.0, 0.01)
    traj = make_traj(t, X=0.3 * np.exp(-t))
    assert compute_metrics(traj, "c", 1.0)["diverged"] is False
    m = compute_metrics(traj, "c", 1.0, diverged=True)
    assert m["diverged"] is True
    assert m["settling_time_s"]["X"] is None  # a diverged run has not settled
    assert not acceptable(m)


# ---- acceptable ---------------------------------------------------------------------------------
def test_acceptable_rules() -> None:
    t = _grid(20.0, 0.01)
    good = compute_metrics(make_traj(t, X=0.3 * np.exp(-t), Z=0.3 * np.exp(-t / 2)), "c", 1.0)
    assert acceptable(good)
    assert acceptable(good, max_settling_s=10.0)  # Z settles at 2 ln 30 = 6.8 s
    assert not acceptable(good, max_settling_s=5.0)
    bad = compute_metrics(make_traj(t, X=0.3 * np.exp(-t), theta=0.1 * np.cos(t)), "c", 1.0)
    assert not acceptable(bad)
    # the held DOFs are the keys: a vehicle holding X alone is judged on X alone
    assert acceptable({"diverged": False, "settling_time_s": {"X": 1.0}})
    assert not acceptable({"diverged": False, "settling_time_s": {"X": 1.0, "psi": None}})
    for malformed in ({}, {"bogus": 1.0}, None):
        with pytest.raises(InputError):
            acceptable({"diverged": False, "settling_time_s": malformed})


# ---- input errors -------------------------------------------------------------------------------
def test_input_errors() -> None:
    t = _grid(1.0, 0.1)
    traj = make_traj(t)
    for cycle in (0.0, -1.0, math.nan, "1"):
        with pytest.raises(InputError, match="cycle_s"):
            compute_metrics(traj, "c", cycle)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="controller"):
        compute_metrics(traj, "", None)
    bad_t = make_traj(np.array([0.0, 0.2, 0.1]))
    with pytest.raises(InputError, match="increasing"):
        compute_metrics(bad_t, "c", None)
    short = make_traj(t)
    short.applied_force = np.zeros((t.size - 1, 3))
    with pytest.raises(InputError, match="applied_force"):
        compute_metrics(short, "c", None)
    with pytest.raises(InputError, match="non-empty"):
        compute_metrics(make_traj(np.zeros(0)), "c", None)


def test_single_sample() -> None:
    m = compute_metrics(make_traj(np.array([0.0]), X=0.005), "c", None)
    assert m["duration_s"] == 0.0
    assert m["settling_time_s"]["X"] == 0.0
    assert m["thrust_effort_Ns"] == 0.0 and m["azimuth_travel_rad"] == 0.0


# ---- table -------------------------------------------------------------------------------------
def test_format_table_rows_fixed_width() -> None:
    t = _grid(20.0, 0.01)
    runs = [
        compute_metrics(make_traj(t, X=0.3 * np.exp(-t)), "direct-lqr", None),
        compute_metrics(make_traj(t, X=0.3 * np.cos(t)), "nonlinear-thruster", 1.1),
        compute_metrics(
            make_traj(t, X=1e30 * np.ones(t.size), force=np.full((t.size, 2), 1e12)),
            "split-zoh",
            1.0,
            diverged=True,
        ),
    ]
    table = format_metrics_table(runs)
    lines = table.splitlines()
    assert len(lines) == 2 + len(runs)
    assert len({len(line) for line in lines}) == 1  # fixed width, even for huge values
    assert lines[0].startswith("controller")
    assert lines[2].startswith("direct-lqr") and " cont " in lines[2]
    assert lines[2].rstrip().endswith("yes")  # acceptable
    assert "never" in lines[3] and lines[3].rstrip().endswith("no")
    assert "1.10" in lines[3]
    assert format_metrics_table([]).count("\n") == 1  # header + rule only


def test_holding_rms_is_the_rms_of_the_last_half() -> None:
    # a constant standing error e over the last half: RMS = |e|; the transient before is ignored
    t = _grid(10.0, 0.01)
    x = np.where(t < 5.0, 0.3, -0.02)
    m = compute_metrics(make_traj(t, X=x), "split-zoh", 1.0)
    assert m["holding_rms"]["X"] == pytest.approx(0.02, rel=1e-12)
    # a sinusoid of amplitude A over whole periods of the last half: RMS = A / sqrt(2)
    s = 0.01 * np.sin(2 * np.pi * t)
    m = compute_metrics(make_traj(t, X=s), "split-zoh", 1.0)
    assert m["holding_rms"]["X"] == pytest.approx(0.01 / np.sqrt(2), rel=2e-3)


# ---- settling dwell ------------------------------------------------------------------------
def test_default_dwell_is_a_tenth_of_the_run() -> None:
    assert DWELL_FRACTION == 0.1
    t = _grid(30.0, 0.01)
    m = compute_metrics(make_traj(t, X=0.3 * np.exp(-t)), "c", None)
    assert m["settle_dwell_s"] == pytest.approx(3.0, abs=1e-9)
    m = compute_metrics(make_traj(t, X=0.3 * np.exp(-t)), "c", None, settle_dwell=0.5)
    assert m["settle_dwell_s"] == 0.5


def test_entering_the_band_in_the_last_samples_is_not_settled() -> None:
    # an exponential that reaches the 1 cm band at T = tau ln 30: with a 30 s run and a 3 s
    # dwell it settles iff T <= 27 s (the nonlinear mapping's "29.29 s of 30" is not settled)
    t = _grid(30.0, 0.01)
    for tau, settled in ((27.0 / math.log(30.0) - 0.05, True), (29.3 / math.log(30.0), False)):
        x = 0.3 * np.exp(-t / tau)
        m = compute_metrics(make_traj(t, X=x), "c", None)
        ts = m["settling_time_s"]["X"]
        assert (ts is not None) is settled, (tau, ts)
        assert acceptable(m) is settled
        # without a dwell both count, as before
        m0 = compute_metrics(make_traj(t, X=x), "c", None, settle_dwell=0.0)
        assert m0["settling_time_s"]["X"] == pytest.approx(tau * math.log(30.0), abs=0.011)


def test_dwell_boundary_in_settling_time() -> None:
    t = _grid(10.0, 0.5)
    x = np.zeros(t.size)
    x[: int(np.flatnonzero(t == 7.0)[0])] = 1.0  # outside until 6.5 s, inside from 7.0 s
    assert settling_time(t, x, 0.01, dwell=3.0) == 7.0  # 10 - 7 = 3 >= 3: exactly the dwell
    assert settling_time(t, x, 0.01, dwell=3.01) is None
    assert settling_time(t, np.zeros(t.size), 0.01, dwell=10.0) == 0.0
    assert settling_time(t, np.zeros(t.size), 0.01, dwell=10.5) is None  # run shorter than dwell
    for bad in (-1.0, math.nan, math.inf, "1"):
        with pytest.raises(InputError, match="dwell"):
            settling_time(t, x, 0.01, dwell=bad)  # type: ignore[arg-type]
        with pytest.raises(InputError, match="settle_dwell"):
            compute_metrics(make_traj(t), "c", None, settle_dwell=bad)  # type: ignore[arg-type]


# ---- integral errors -----------------------------------------------------------------------
@pytest.mark.parametrize(("x0", "tau"), [(0.3, 2.0), (-0.2, 0.7)])
def test_iae_ise_of_an_exponential(x0: float, tau: float) -> None:
    # x = x0 e^{-t/tau} on [0, T]: IAE = |x0| tau (1 - e^{-T/tau}),
    # ISE = x0^2 tau / 2 (1 - e^{-2T/tau})
    duration = 10.0
    t = _grid(duration, 0.001)
    x = x0 * np.exp(-t / tau)
    m = compute_metrics(make_traj(t, X=x, theta=x), "c", None)
    iae = abs(x0) * tau * (1 - math.exp(-duration / tau))
    ise = x0 * x0 * tau / 2 * (1 - math.exp(-2 * duration / tau))
    for dof in ("X", "theta"):
        assert m["iae"][dof] == pytest.approx(iae, rel=1e-6)
        assert m["ise"][dof] == pytest.approx(ise, rel=1e-6)
    assert m["iae"]["Z"] == 0.0 and m["ise"]["Z"] == 0.0


def test_iae_of_a_sine_and_a_single_sample() -> None:
    t = _grid(2.0 * math.pi, 2.0 * math.pi / 20000)
    iae, ise = integral_errors(t, np.sin(t))
    assert iae == pytest.approx(4.0, rel=1e-6) and ise == pytest.approx(math.pi, rel=1e-6)
    assert integral_errors(np.array([0.0]), np.array([3.0])) == (0.0, 0.0)


def test_iae_moves_smoothly_where_the_settling_time_flips() -> None:
    # a time constant 0.2 % either side of the dwell boundary: the settling time flips between
    # a number and None, the IAE moves by about 0.2 %
    t = _grid(30.0, 0.01)
    tau0 = 27.0 / math.log(30.0)
    lo = compute_metrics(make_traj(t, X=0.3 * np.exp(-t / (0.998 * tau0))), "c", None)
    hi = compute_metrics(make_traj(t, X=0.3 * np.exp(-t / (1.002 * tau0))), "c", None)
    assert lo["settling_time_s"]["X"] is not None and hi["settling_time_s"]["X"] is None
    assert hi["iae"]["X"] / lo["iae"]["X"] - 1 == pytest.approx(0.004, abs=0.002)
    assert 0 < hi["ise"]["X"] / lo["ise"]["X"] - 1 < 0.01


def test_iae_ise_none_when_diverged() -> None:
    t = _grid(5.0, 0.01)
    m = compute_metrics(make_traj(t, X=0.3 * np.exp(-t)), "c", None, diverged=True)
    assert m["iae"] == {"X": None, "Z": None, "theta": None}
    assert m["ise"] == {"X": None, "Z": None, "theta": None}
    json.dumps(m, allow_nan=False)
