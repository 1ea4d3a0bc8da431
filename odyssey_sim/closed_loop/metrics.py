"""Settling metrics of one closed-loop run, with the JSON keys of ``docs/design.md`` §9.

:func:`compute_metrics` turns a :class:`~odyssey_sim.closed_loop.trajectory.Trajectory` into a plain
``dict`` (JSON-serialisable: ``str``, ``float``, ``int``, ``bool``, ``None`` only — never a
numpy type, never NaN) with exactly these keys::

    controller, cycle_s, duration_s, settling_time_s {X, Z, theta}, overshoot {X, Z, theta},
    peak_thrust_N, thrust_effort_Ns, azimuth_travel_rad, thrust_reversals,
    final_error {X, Z, theta}, diverged, holding_rms {X, Z, theta}, settle_dwell_s,
    iae {X, Z, theta}, ise {X, Z, theta}

(one entry per held DOF in the per-DOF objects: ``Y``, ``phi``, ``psi`` too where a vehicle
holds them). They are computed on the full-rate trajectory the runner hands over (every
physics step), never on a thinned log.

Definitions (all sample-based, on the logged samples ``t_0 < t_1 < ... < t_{N-1}``; ``x_i`` is
the true paper state ``X`` (m), ``Z`` (m) or ``theta`` (rad), the set-point is ``x_i = 0``)
------------------------------------------------------------------------------------------
Settling band (:class:`SettlingBand`, defined once here)
    ``b_i = max(rel * |x_i(t_0)|, floor_i)`` with ``rel = 0.02`` (2 % of the initial offset)
    and floors 1 cm for ``X`` and ``Z`` and 0.1 deg for ``theta``.
Settling dwell ``settle_dwell_s`` (s)
    ``T_d = DWELL_FRACTION * (t_{N-1} - t_0)`` with ``DWELL_FRACTION = 0.1``: the last tenth
    of the run, unless the caller passes ``settle_dwell``. Why a fixed fraction of the run: a
    settling time is a claim about the run ("settled within the run"), and the evidence for
    "it stays in its band" must scale with the run the scenario was sized for (30 s for
    Odyssey IV, 60 s for the six-DOF and surface-vessel scenarios), so the same fraction is the
    same standard of evidence on every vehicle. The fraction is sized by the slowest lightly
    damped mode the band must see: Odyssey IV's pitch pendulum, ``omega = 1.53`` rad/s, makes a
    residual pitch oscillation cross the band every half period ``pi / omega = 2.05`` s, and
    the dwell (3 s of a 30 s run) is longer, so an oscillation larger than the band is seen
    leaving it; it is also about 3 time constants ``1 / |p|`` of the direct LQR's slowest
    closed-loop pole (``|p|`` about 1 rad/s, docs/findings.md §3), within which a first-order
    tail still decaying would shrink to ``e^-3 = 5 %``. Chosen so, not tuned to any result.
Settling time ``settling_time_s[i]`` (s)
    ``T_i = t_k - t_0`` for the smallest ``k`` such that ``|x_i(t_j)| <= b_i`` for every
    ``j >= k``: the earliest sample after which the state stays in its band to the end of the
    run — counted only if it then stays there for at least the dwell,
    ``t_{N-1} - t_k >= T_d``. A state inside its band at every sample (including one that
    *starts* inside) has ``T_i = 0``; one that starts inside, leaves and comes back settles
    when it comes back. ``None`` ("not settled within the run") when the state enters its band
    for the last time less than ``T_d`` before the end, when the last sample is outside the
    band, when the column is non-finite, and for every state of a diverged run.
Overshoot ``overshoot[i]`` (dimensionless)
    ``OS_i = max(0, max_t(-sign(x_i(t_0)) x_i(t))) / |x_i(t_0)|``: the largest excursion to the
    side of zero opposite the initial offset, as a fraction of the offset (0 if it never
    crosses). ``None`` when ``|x_i(t_0)| < floor_i`` (no meaningful offset to scale by, e.g. ``Z``
    and ``theta`` of the ``surge-only`` scenario) or when the column is non-finite.
``peak_thrust_N`` (N)
    ``max_k |F(t_k)|`` with ``F`` the applied body force ``Trajectory.applied_force`` (N, 3),
    ``|.|`` the Euclidean norm: the vector sum of every actuator's force on the hull, a
    control fin's lift and drag and a propeller's thrust included (not the shaft torque).
``thrust_effort_Ns`` (N s)
    ``int |F| dt`` by the trapezoid rule over the samples (0 for a single sample).
``azimuth_travel_rad`` (rad)
    ``int |d psi/dt| dt = sum_k |psi(t_{k+1}) - psi(t_k)|``, the total variation of
    ``Trajectory.azimuth``. That series is unwrapped by contract (the Trajectory docstring);
    it is *not* re-unwrapped here, so a genuine jump of the force direction is counted in full.
``thrust_reversals`` (count)
    Sign changes of the total vectored thrust level ``u_t(t_k) = sum(thrust_actual[k])``,
    counting only samples with ``|u_t| > d``, deadband ``d = max(0.01 * max_k |u_t|, 0.5 N)``
    (:class:`ReversalDeadband`): a pass through zero that stays inside the deadband does not
    count, nor does chatter around zero. An ideal-force run (``thrust_actual`` all zeros) has 0.
``final_error[i]``
    ``|x_i(t_{N-1})|`` (m or rad); ``None`` when non-finite.
``holding_rms[i]`` (m or rad)
    ``sqrt(mean(x_i²))`` over the samples of the run's last half (``t_k >= t_0 + T/2``, ``T``
    the duration): how well the DOF is *held* once the transient is over (in a current or
    under noise it is the standing error); ``None`` when non-finite or the run diverged.
``iae[i]`` (m s or rad s)
    Integral of the absolute error ``int |x_i| dt`` over the run (trapezoid rule on the
    samples): unlike a settling time it moves continuously with the response, so a small change
    of the plant moves it a little, never by a jump. ``None`` when non-finite or diverged.
``ise[i]`` (m² s or rad² s)
    Integral of the squared error ``int x_i² dt`` (trapezoid), weighting the large early
    errors; ``None`` likewise.
``diverged``
    The caller's flag, forced ``True`` when the state, applied force, thrust or azimuth series
    contains a non-finite value; metrics built on a non-finite series are ``None``.
``duration_s``
    ``t_{N-1} - t_0`` (s).

:func:`acceptable` is the reference-free pass/fail rule of the sweeps and Monte Carlo
studies: not diverged and every held DOF settled within the run (with the dwell, which
``settling_time_s`` already carries; optionally by a given time). The full verdict, which also
bounds the thrust effort by an ideal-actuator reference run, is
:func:`odyssey_sim.closed_loop.verdict.acceptable`; this one stays reference-free because it is
called on every point of a sweep or Monte Carlo sample, where a hidden extra simulation per
call would double the study's cost and couple a pure function of a metrics dict to the
simulator.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from odyssey_sim.closed_loop.trajectory import POSE_NAMES, Trajectory
from odyssey_sim.errors import InputError

__all__ = [
    "DEFAULT_BAND",
    "DEFAULT_DEADBAND",
    "DWELL_FRACTION",
    "METRIC_KEYS",
    "POSE_STATES",
    "ReversalDeadband",
    "SettlingBand",
    "acceptable",
    "azimuth_travel",
    "compute_metrics",
    "integral_errors",
    "overshoot",
    "settling_time",
    "sign_changes",
    "thrust_effort",
]

#: The metrics JSON keys (docs/design.md §9), in order.
METRIC_KEYS: tuple[str, ...] = (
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
    "holding_rms",
    "settle_dwell_s",
    "iae",
    "ise",
)
#: Default settling dwell as a fraction of the run's duration (module docstring).
DWELL_FRACTION = 0.1
#: The pose states scored by default (the paper's vertical-plane vehicle).
POSE_STATES: tuple[str, ...] = ("X", "Z", "theta")
#: Every DOF a vehicle can hold, with its column in ``Trajectory.pose``.
_POSE_COLUMNS = {name: k for k, name in enumerate(POSE_NAMES)}


def _check_nonneg(value: float, name: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name!r} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out) or out < 0 or (positive and out == 0):
        raise InputError(
            f"{name!r} must be finite and {'> 0' if positive else '>= 0'}, got {value!r}"
        )
    return out


@dataclass(frozen=True)
class SettlingBand:
    """The settling band, defined once: ``b_i = max(rel * |x_i(0)|, floor_i)``.

    Parameters
    ----------
    rel : float
        Fraction of the initial offset ``|x_i(t_0)|`` (default 0.02, i.e. 2 %).
    floor_X, floor_Y, floor_Z : float
        Absolute floors for the positions (m, default 0.01 = 1 cm).
    floor_phi, floor_theta, floor_psi : float
        Absolute floors for the Euler angles (rad, default 0.1 deg).

    The floors also decide when an overshoot is defined: only for ``|x_i(0)| >= floor_i``.
    """

    rel: float = 0.02
    floor_X: float = 0.01
    floor_Z: float = 0.01
    floor_theta: float = math.radians(0.1)
    floor_Y: float = 0.01
    floor_phi: float = math.radians(0.1)
    floor_psi: float = math.radians(0.1)

    def __post_init__(self) -> None:
        _check_nonneg(self.rel, "rel")
        for name in POSE_NAMES:
            _check_nonneg(getattr(self, f"floor_{name}"), f"floor_{name}", positive=True)

    def floor(self, state: str) -> float:
        """Absolute floor of a DOF (``"X"``, ``"Y"``, ``"Z"``, ``"phi"``, ``"theta"``,
        ``"psi"``; m or rad)."""
        if state not in _POSE_COLUMNS:
            raise InputError(f"settling band state must be one of {POSE_NAMES}, got {state!r}")
        return float(getattr(self, f"floor_{state}"))

    def width(self, state: str, initial: float) -> float:
        """Half-width ``b_i = max(rel * |initial|, floor_i)`` of the band around zero."""
        return max(self.rel * abs(float(initial)), self.floor(state))


@dataclass(frozen=True)
class ReversalDeadband:
    """Deadband of the thrust-reversal count: ``d = max(rel * max|u_t|, floor_N)``.

    Parameters
    ----------
    rel : float
        Fraction of the run's peak ``|u_t|`` (default 0.01, i.e. 1 %).
    floor_N : float
        Absolute floor (N, default 0.5).
    """

    rel: float = 0.01
    floor_N: float = 0.5

    def __post_init__(self) -> None:
        _check_nonneg(self.rel, "rel")
        _check_nonneg(self.floor_N, "floor_N")

    def width(self, level: np.ndarray) -> float:
        """The deadband ``d`` (N) for the thrust-level series ``level``."""
        peak = float(np.max(np.abs(level))) if np.size(level) else 0.0
        return max(self.rel * peak, self.floor_N)


DEFAULT_BAND = SettlingBand()
DEFAULT_DEADBAND = ReversalDeadband()


# ---- the individual metrics (plain functions over arrays) ------------------------------------
def settling_time(t: np.ndarray, x: np.ndarray, band: float, dwell: float = 0.0) -> float | None:
    """Earliest ``t_k - t_0`` after which ``|x| <= band`` holds at every later sample, provided
    the state then stays inside for ``t_{N-1} - t_k >= dwell`` (s).

    Returns 0 when every sample is inside (and the run is at least ``dwell`` long), ``None``
    when the last sample is outside, when the last entry into the band is less than ``dwell``
    before the end, or when any sample is non-finite.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    dwell = _check_nonneg(dwell, "dwell")
    if not np.all(np.isfinite(x)):
        return None
    outside = np.abs(x) > band
    if outside[-1]:
        return None
    idx = np.flatnonzero(outside)
    k = 0 if idx.size == 0 else int(idx[-1]) + 1
    if t[-1] - t[k] < dwell:
        return None
    return float(t[k] - t[0])


def integral_errors(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """``(int |x| dt, int x^2 dt)`` by the trapezoid rule (0, 0 for a single sample)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return 0.0, 0.0
    dt = np.diff(t)
    a, s = np.abs(x), x * x
    return float(np.sum(0.5 * (a[1:] + a[:-1]) * dt)), float(np.sum(0.5 * (s[1:] + s[:-1]) * dt))


def overshoot(x: np.ndarray, floor: float) -> float | None:
    """Largest excursion past zero, opposite to ``x[0]``, as a fraction of ``|x[0]|``.

    ``None`` when ``|x[0]| < floor`` or any sample is non-finite; 0 when it never crosses.
    """
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        return None
    x0 = float(x[0])
    if abs(x0) < floor:
        return None
    excursion = float(np.max(-math.copysign(1.0, x0) * x))
    return max(0.0, excursion) / abs(x0)


def thrust_effort(t: np.ndarray, force: np.ndarray) -> float:
    """``int |F| dt`` (trapezoid) of an (N, 2) or (N, 3) force history (N s)."""
    mag = np.linalg.norm(np.asarray(force, dtype=float), axis=1)
    t = np.asarray(t, dtype=float)
    if mag.size < 2:
        return 0.0
    return float(np.sum(0.5 * (mag[1:] + mag[:-1]) * np.diff(t)))


def azimuth_travel(azimuth: np.ndarray) -> float:
    """Total variation ``sum |diff(azimuth)|`` of an unwrapped angle series (rad), summed over
    the columns of an (N, k) series (one per azimuth unit)."""
    a = np.asarray(azimuth, dtype=float)
    return float(np.sum(np.abs(np.diff(a, axis=0)))) if a.shape[0] > 1 else 0.0


def sign_changes(level: np.ndarray, deadband: float) -> int:
    """Number of sign changes of ``level`` among the samples with ``|level| > deadband``."""
    level = np.asarray(level, dtype=float)
    signs = np.sign(level[np.abs(level) > deadband])
    return int(np.count_nonzero(signs[1:] != signs[:-1])) if signs.size > 1 else 0


# ---- the metrics dict -------------------------------------------------------------------------
def _column(traj: Trajectory, name: str, shape_tail: tuple[int, ...], n: int) -> np.ndarray:
    try:
        arr = np.asarray(getattr(traj, name), dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"trajectory field {name!r} is not numeric: {exc}") from None
    if arr.shape != (n, *shape_tail):
        raise InputError(
            f"trajectory field {name!r} must have shape {(n, *shape_tail)}, got {arr.shape}"
        )
    return arr


def _finite(arr: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(arr)))


def compute_metrics(
    traj: Trajectory,
    controller: str,
    cycle_s: float | None,
    *,
    diverged: bool = False,
    band: SettlingBand = DEFAULT_BAND,
    deadband: ReversalDeadband = DEFAULT_DEADBAND,
    held: Sequence[str] = POSE_STATES,
    settle_dwell: float | None = None,
) -> dict[str, object]:
    """Score one run. See the module docstring for every definition.

    Parameters
    ----------
    traj : Trajectory
        The run; uses ``t``, ``pose``, ``applied_force``, ``thrust_actual`` (with
        ``unit_thrusters``) and ``azimuth``.
    controller : str
        Controller name (reported as given).
    cycle_s : float or None
        Cycle time ``Delta t`` (s, > 0), ``None`` for a continuous-time controller.
    diverged : bool
        The simulator's divergence flag; forced ``True`` on any non-finite scored series.
    band : SettlingBand
        Settling band (default :data:`DEFAULT_BAND`).
    deadband : ReversalDeadband
        Thrust-reversal deadband (default :data:`DEFAULT_DEADBAND`).
    held : the DOFs scored (the vehicle's ``held_dofs``; default ``X``, ``Z``, ``theta``).
    settle_dwell : float or None
        Settling dwell ``T_d`` (s, >= 0); ``None`` (default) is ``DWELL_FRACTION`` of the
        run's duration (module docstring).

    Returns
    -------
    dict
        Exactly the keys :data:`METRIC_KEYS`; plain Python values, ``None`` instead of NaN.

    Raises
    ------
    InputError
        Empty trajectory, wrong array shapes, non-finite or non-increasing times, a bad
        controller name or cycle time.
    """
    if not isinstance(controller, str) or not controller:
        raise InputError(f"controller name must be a non-empty string, got {controller!r}")
    if cycle_s is not None:
        cycle_s = _check_nonneg(cycle_s, "cycle_s", positive=True)
    if not isinstance(band, SettlingBand):
        raise InputError(f"band must be a SettlingBand, got {band!r}")
    if not isinstance(deadband, ReversalDeadband):
        raise InputError(f"deadband must be a ReversalDeadband, got {deadband!r}")

    t = np.asarray(traj.t, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise InputError(f"trajectory time must be a non-empty 1-D array, got shape {t.shape}")
    if not _finite(t) or np.any(np.diff(t) <= 0):
        raise InputError("trajectory time must be finite and strictly increasing")
    n = t.size
    duration = float(t[-1] - t[0])
    if settle_dwell is None:
        dwell = DWELL_FRACTION * duration
    else:
        dwell = _check_nonneg(settle_dwell, "settle_dwell")
    unknown = [s for s in held if s not in _POSE_COLUMNS]
    if unknown or not held:
        raise InputError(f"held DOFs must be among {POSE_NAMES}, got {tuple(held)!r}")
    pose = _column(traj, "pose", (6,), n)
    force = np.asarray(traj.applied_force, dtype=float)
    if force.ndim != 2 or force.shape[0] != n or force.shape[1] not in (2, 3):
        raise InputError(
            f"trajectory field 'applied_force' must have shape ({n}, 3), got {force.shape}"
        )
    thrust = np.asarray(traj.thrust_actual, dtype=float)
    if thrust.ndim != 2 or thrust.shape[0] != n:
        raise InputError(f"trajectory field 'thrust_actual' must have {n} rows, got {thrust.shape}")
    azimuth = np.asarray(traj.azimuth, dtype=float)
    if azimuth.shape[0] != n:
        raise InputError(f"trajectory field 'azimuth' must have {n} rows, got {azimuth.shape}")

    force_ok, thrust_ok, azimuth_ok = _finite(force), _finite(thrust), _finite(azimuth)
    state_ok = _finite(pose[:, [_POSE_COLUMNS[s] for s in held]]) and _finite(traj.state)
    div = bool(diverged) or not (state_ok and force_ok and thrust_ok and azimuth_ok)

    settling: dict[str, float | None] = {}
    over: dict[str, float | None] = {}
    final: dict[str, float | None] = {}
    holding: dict[str, float | None] = {}
    iae: dict[str, float | None] = {}
    ise: dict[str, float | None] = {}
    last_half = t >= t[0] + 0.5 * (t[-1] - t[0])
    for name in held:
        x = pose[:, _POSE_COLUMNS[name]]
        settling[name] = None if div else settling_time(t, x, band.width(name, x[0]), dwell)
        over[name] = overshoot(x, band.floor(name))
        final[name] = float(abs(x[-1])) if math.isfinite(x[-1]) else None
        tail = x[last_half]
        holding[name] = None if div else float(np.sqrt(np.mean(tail * tail)))
        iae[name], ise[name] = (None, None) if div else integral_errors(t, x)

    # thrust reversals: sign changes of each unit's total thrust level, summed over the units
    groups = getattr(traj, "unit_thrusters", None) or (tuple(range(thrust.shape[1])),)
    reversals = 0
    for cols in groups:
        level = thrust[:, list(cols)].sum(axis=1)
        reversals += sign_changes(level, deadband.width(level))
    return {
        "controller": controller,
        "cycle_s": cycle_s,
        "duration_s": duration,
        "settling_time_s": settling,
        "overshoot": over,
        "peak_thrust_N": float(np.max(np.linalg.norm(force, axis=1))) if force_ok else None,
        "thrust_effort_Ns": thrust_effort(t, force) if force_ok else None,
        "azimuth_travel_rad": azimuth_travel(azimuth) if azimuth_ok else None,
        "thrust_reversals": reversals if thrust_ok else None,
        "final_error": final,
        "diverged": div,
        "holding_rms": holding,
        "settle_dwell_s": dwell,
        "iae": iae,
        "ise": ise,
    }


def _pose_dict(metrics: Mapping[str, object], key: str) -> Mapping[str, object]:
    value = metrics.get(key)
    if not isinstance(value, Mapping) or not value or any(s not in POSE_NAMES for s in value):
        raise InputError(f"metrics {key!r} must be a mapping with keys among {POSE_NAMES}")
    return value


def acceptable(metrics: Mapping[str, object], *, max_settling_s: float | None = None) -> bool:
    """Whether a run counts as "acceptable" (the cycle-time sweep's pass/fail rule).

    ``True`` iff the run did not diverge and every held DOF (each key of ``settling_time_s``:
    ``X``, ``Z``, ``theta`` for the paper's vehicle) settled within the run (not ``None``; the
    settling times carry the dwell ``settle_dwell_s``), and — when ``max_settling_s`` is
    given — each settling time is ``<= max_settling_s``. Reference-free by design (module
    docstring); the verdict with the effort bound is
    :func:`odyssey_sim.closed_loop.verdict.acceptable`.
    """
    if metrics["diverged"]:
        return False
    times = _pose_dict(metrics, "settling_time_s")
    for name in times:
        ts = times[name]
        if ts is None:
            return False
        if max_settling_s is not None and float(ts) > max_settling_s:
            return False
    return True
