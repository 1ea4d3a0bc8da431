"""The recording's time series: which columns, how they are sampled, and the stored layout.

Every entity is a ``Scalars`` column group under ``/plots`` on the timeline :data:`TIMELINE`
(simulation time, duration semantics); column ``i`` is named ``names[i]`` of its
:class:`Series`. For ``k`` azimuth units and ``m`` thrusters::

    /plots/position            [X, Y, Z] (m, Fossen: Z down)   + /setpoint (2 rows at 0)
    /plots/attitude            [phi, theta, psi] (deg)         + /setpoint (2 rows at 0)
    /plots/velocity            [u, v, w] (m/s, body frame)
    /plots/angular_velocity    [p, q, r] (rad/s)
    /plots/units/<unit>        [angle wrapped to (-pi, pi], angle accumulated] (rad), one per
                               unit, + /reference (the drive's reference; NaN rows not sent)
    /plots/unit_rate           [one column per unit] (rad/s, relative to the hull)
    /plots/thrust/cmd          [one column per thruster] (N, held)
    /plots/thrust/actual       [one column per thruster] (N, delivered)
    /plots/ideal_force/cmd     [X, Y, Z] (N, held)      /plots/ideal_force/actual    (N)
    /plots/ideal_moment/cmd    [K, M, N] (N m, held)    /plots/ideal_moment/actual   (N m)
    /plots/applied_force       [F_x, F_y, F_z] (N, body frame, all actuators)
    /plots/control_force       [one column per control fin and propeller] (N: a fin's lift,
                               a propeller's thrust, along its axis; only with such actuators)
    /plots/split_zoh           [sub-interval index] (held; -1: not applicable)
    /plots/metrics             [running RMS of each held DOF] (m or deg)
    /plots/effort              [running int |F| dt (N s), running azimuth travel (rad)]

Sampling. Held (zero-order-hold) signals are recorded at their change points (plus the first
and last sample) and drawn step-after: lossless (:func:`change_indices`). The other signals
and the 3-D poses are recorded at every ``k``-th sample plus the last, so that their rate is
at most ``max_rate_hz`` (:func:`sample_indices`). Recorded values are the trajectory's
values at those samples, unchanged (float64).

Running metrics are computed at full rate before sampling, and can be continued over
successive blocks of rows (live streaming) with a :class:`RunningTotals` carry:

* RMS of DOF ``x``: ``sqrt(int_{t0}^t x^2 dt / (t - t0))`` (trapezoid; ``|x(t0)|`` at ``t0``),
  angles in degrees;
* effort: ``int |F| dt`` with ``F`` the 3-D applied force (trapezoid);
* azimuth travel: ``sum_units sum |d azimuth|``.

The last two end at :func:`odyssey_sim.closed_loop.metrics.compute_metrics`'
``thrust_effort_Ns`` and ``azimuth_travel_rad``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from odyssey_sim.closed_loop.trajectory import POSE_NAMES, Trajectory
from odyssey_sim.conventions import wrap_angle

__all__ = [
    "DEFAULT_MAX_RATE_HZ",
    "TIMELINE",
    "RunningTotals",
    "Series",
    "change_indices",
    "recording_blueprint",
    "running_metrics",
    "sample_indices",
    "series_specs",
    "series_values",
    "time_ns",
]

#: The simulation-time timeline name (duration semantics, seconds).
TIMELINE = "sim_time"
#: Default highest recorded rate of smooth signals and 3-D poses (Hz): about a display frame rate,
#: >3 samples per 68 ms thrust lag, and keeps recording < 10 % of a bare 60 000-step simulation
#: (benchmarks/bench_recording.py); held (ZOH) signals are recorded losslessly anyway.
DEFAULT_MAX_RATE_HZ = 50.0
#: DOFs scored when a trajectory does not say (the paper's surge, heave, pitch).
DEFAULT_HELD: tuple[str, ...] = ("X", "Z", "theta")
_ANGLES = ("phi", "theta", "psi")

_RED, _GREEN, _BLUE = (220, 40, 40), (40, 180, 60), (40, 90, 220)
_ORANGE, _PURPLE, _TEAL = (240, 140, 20), (150, 60, 200), (20, 170, 170)
_PALETTE = (_RED, _GREEN, _BLUE, _ORANGE, _PURPLE, _TEAL)
SETPOINT_COLOR = (140, 140, 140)


@dataclass(frozen=True)
class Series:
    """One ``/plots/<entity>`` column group: legend names, colours, held (change points)."""

    entity: str
    names: tuple[str, ...]
    colors: tuple[tuple[int, int, int], ...]
    held: bool = False


def _colors(n: int, light: bool = False) -> tuple[tuple[int, int, int], ...]:
    out = [_PALETTE[i % len(_PALETTE)] for i in range(n)]
    if light:  # commands drawn paler than the delivered values
        out = [tuple(int(c + (255 - c) * 0.45) for c in rgb) for rgb in out]
    return tuple(out)  # type: ignore[return-value]


def held_dofs(traj: Trajectory) -> tuple[str, ...]:
    """The DOFs whose running RMS is plotted: ``traj.meta["held_dofs"]`` (else X, Z, theta)."""
    held = traj.meta.get("held_dofs") if isinstance(traj.meta, dict) else None
    return tuple(str(d) for d in held) if held else DEFAULT_HELD


def series_specs(
    unit_names: Sequence[str],
    thruster_names: Sequence[str],
    held: Sequence[str],
    control_names: Sequence[str] = (),
) -> tuple[Series, ...]:
    """Every ``/plots`` column group for this actuator layout (see the module docstring)."""
    thr = tuple(thruster_names)
    ctl = tuple(control_names)
    controls = (Series("control_force", tuple(f"{n} (N)" for n in ctl), _colors(len(ctl))),)
    rms_names = tuple(f"rms {d} ({'deg' if d in _ANGLES else 'm'})" for d in held)
    return (
        Series("position", ("X (m)", "Y (m)", "Z (m, down)"), (_RED, _GREEN, _BLUE)),
        Series(
            "attitude", ("phi (deg)", "theta (deg, nose-up)", "psi (deg)"), (_RED, _GREEN, _BLUE)
        ),
        Series("velocity", ("u (m/s)", "v (m/s)", "w (m/s)"), (_RED, _GREEN, _BLUE)),
        Series("angular_velocity", ("p (rad/s)", "q (rad/s)", "r (rad/s)"), (_RED, _GREEN, _BLUE)),
        *(
            Series(
                f"units/{u}",
                (f"{u} wrapped (rad)", f"{u} accumulated (rad)"),
                (_ORANGE, _BLUE),
            )
            for u in unit_names
        ),
        Series("unit_rate", tuple(f"{u} (rad/s)" for u in unit_names), _colors(len(unit_names))),
        Series("thrust/cmd", tuple(f"{n} cmd (N)" for n in thr), _colors(len(thr), True), True),
        Series("thrust/actual", tuple(f"{n} (N)" for n in thr), _colors(len(thr))),
        Series("ideal_force/cmd", ("X cmd (N)", "Y cmd (N)", "Z cmd (N)"), _colors(3, True), True),
        Series("ideal_force/actual", ("X (N)", "Y (N)", "Z (N)"), _colors(3)),
        Series(
            "ideal_moment/cmd",
            ("K cmd (N m)", "M cmd (N m)", "N cmd (N m)"),
            _colors(3, True),
            True,
        ),
        Series("ideal_moment/actual", ("K (N m)", "M (N m)", "N (N m)"), _colors(3)),
        Series("applied_force", ("F_x fwd (N)", "F_y stbd (N)", "F_z down (N)"), _colors(3)),
        *(controls if ctl else ()),
        Series("split_zoh", ("sub-interval index",), (_PURPLE,), True),
        Series("metrics", rms_names, _colors(len(held))),
        Series("effort", ("thrust effort (N s)", "azimuth travel (rad)"), (_ORANGE, _PURPLE)),
    )


# ---- running metrics ---------------------------------------------------------------------------
@dataclass(frozen=True)
class RunningTotals:
    """Where the running metrics stand after a block of rows (to continue with the next)."""

    t0: float
    t: float
    x: np.ndarray  # held-DOF values at t (m or deg)
    square_integral: np.ndarray  # int x^2 dt
    force: float  # |F| at t
    effort: float
    azimuth: np.ndarray  # (k,) at t
    travel: float


def _cumtrapz(t: np.ndarray, y: np.ndarray, y_prev: float | np.ndarray | None, t_prev: float):
    """Cumulative trapezoid of ``y`` over ``t``, starting from the previous sample if given."""
    if y_prev is None:
        steps = 0.5 * (y[1:] + y[:-1]) * np.diff(t).reshape(-1, *([1] * (y.ndim - 1)))
        return np.concatenate([np.zeros((1, *y.shape[1:])), np.cumsum(steps, axis=0)])
    tt = np.concatenate([[t_prev], t])
    yy = np.concatenate([np.asarray(y_prev, dtype=float)[None], y])
    steps = 0.5 * (yy[1:] + yy[:-1]) * np.diff(tt).reshape(-1, *([1] * (y.ndim - 1)))
    return np.cumsum(steps, axis=0)


def running_totals(
    traj: Trajectory, held: Sequence[str], carry: RunningTotals | None = None
) -> tuple[dict[str, np.ndarray], RunningTotals]:
    """Running metrics at every row of ``traj`` (continuing ``carry``), and the new carry.

    Returns ``{"rms": (N, len(held)), "thrust_effort": (N,), "azimuth_travel": (N,)}``.
    """
    t = np.asarray(traj.t, dtype=float)
    pose = np.asarray(traj.pose, dtype=float)
    cols = [POSE_NAMES.index(d) for d in held]
    x = pose[:, cols].copy()
    angles = [i for i, d in enumerate(held) if d in _ANGLES]
    x[:, angles] = np.degrees(x[:, angles])
    mag = np.linalg.norm(np.asarray(traj.applied_force, dtype=float), axis=1)
    az = np.asarray(traj.azimuth, dtype=float).reshape(len(t), -1)
    if carry is None:
        t0 = float(t[0])
        sq = _cumtrapz(t, x * x, None, t0)
        effort = _cumtrapz(t, mag, None, t0)
        jumps = np.abs(np.diff(az, axis=0)).sum(axis=1)
        travel = np.concatenate([[0.0], np.cumsum(jumps)])
    else:
        t0 = carry.t0
        sq = carry.square_integral + _cumtrapz(t, x * x, carry.x * carry.x, carry.t)
        effort = carry.effort + _cumtrapz(t, mag, carry.force, carry.t)
        prev = np.concatenate([carry.azimuth[None], az])
        travel = carry.travel + np.cumsum(np.abs(np.diff(prev, axis=0)).sum(axis=1))
    elapsed = (t - t0)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        rms = np.sqrt(sq / elapsed)
    first = elapsed[:, 0] <= 0
    rms[first] = np.abs(x[first])
    new = RunningTotals(
        t0=t0,
        t=float(t[-1]),
        x=x[-1].copy(),
        square_integral=sq[-1].copy(),
        force=float(mag[-1]),
        effort=float(effort[-1]),
        azimuth=az[-1].copy(),
        travel=float(travel[-1]),
    )
    return {"rms": rms, "thrust_effort": effort, "azimuth_travel": travel}, new


def running_metrics(traj: Trajectory) -> dict[str, np.ndarray]:
    """Running metrics at every trajectory sample (full rate, before any decimation).

    ``rms_<dof>`` for each held DOF (m; deg for angles), ``thrust_effort`` (N s) and
    ``azimuth_travel`` (rad); see the module docstring.
    """
    held = held_dofs(traj)
    values, _ = running_totals(traj, held)
    out = {f"rms_{d}": values["rms"][:, i] for i, d in enumerate(held)}
    out["thrust_effort"] = values["thrust_effort"]
    out["azimuth_travel"] = values["azimuth_travel"]
    return out


def series_values(
    traj: Trajectory, carry: RunningTotals | None = None
) -> tuple[dict[str, np.ndarray], RunningTotals]:
    """Full-rate ``(N, c)`` float64 arrays of every :func:`series_specs` entity, and the
    running-metrics carry (pass it back with the next block of rows of the same run)."""
    pose = np.asarray(traj.pose, dtype=float)
    nu = np.asarray(traj.nu, dtype=float)
    angle = np.asarray(traj.unit_angle, dtype=float).reshape(len(traj), -1)
    wrench_cmd = np.asarray(traj.ideal_wrench_cmd, dtype=float)
    wrench = np.asarray(traj.ideal_wrench_actual, dtype=float)
    running, carry = running_totals(traj, held_dofs(traj), carry)
    values = {
        "position": pose[:, 0:3],
        "attitude": np.degrees(pose[:, 3:6]),
        "velocity": nu[:, 0:3],
        "angular_velocity": nu[:, 3:6],
        **{
            f"units/{u}": np.column_stack([wrap_angle(angle[:, k]), angle[:, k]])
            for k, u in enumerate(traj.unit_names)
        },
        "unit_rate": np.asarray(traj.unit_rate, dtype=float).reshape(len(traj), -1),
        "thrust/cmd": np.asarray(traj.thrust_cmd, dtype=float),
        "thrust/actual": np.asarray(traj.thrust_actual, dtype=float),
        "ideal_force/cmd": wrench_cmd[:, :3],
        "ideal_force/actual": wrench[:, :3],
        "ideal_moment/cmd": wrench_cmd[:, 3:],
        "ideal_moment/actual": wrench[:, 3:],
        "applied_force": np.asarray(traj.applied_force, dtype=float),
        "control_force": np.asarray(traj.control_force, dtype=float).reshape(len(traj), -1),
        "split_zoh": np.asarray(traj.subinterval, dtype=float)[:, None],
        "metrics": running["rms"],
        "effort": np.column_stack([running["thrust_effort"], running["azimuth_travel"]]),
    }
    return values, carry


# ---- sampling ----------------------------------------------------------------------------------
def sample_indices(t: np.ndarray, max_rate_hz: float | None) -> np.ndarray:
    """Indices of the samples recorded for smooth signals: every ``k``-th one plus the last.

    ``k = max(1, floor(mean_dt_target / mean_dt))`` with the target spacing ``1/max_rate_hz``;
    ``None`` (or a trajectory already at or below the rate) keeps every sample.
    """
    n = len(t)
    if max_rate_hz is None or n < 3:
        return np.arange(n)
    mean_dt = (float(t[-1]) - float(t[0])) / (n - 1)
    if not (np.isfinite(mean_dt) and mean_dt > 0):
        return np.arange(n)
    k = max(1, int(np.floor((1.0 / max_rate_hz) / mean_dt * (1 + 1e-9))))
    idx = np.arange(0, n, k)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def change_indices(values: np.ndarray) -> np.ndarray:
    """First sample, every sample where any column changes (NaN equals NaN), and the last.

    Lossless for a held (zero-order-hold) signal drawn with step-after interpolation.
    """
    v = np.asarray(values, dtype=float).reshape(len(values), -1)
    n = len(v)
    if n < 3:
        return np.arange(n)
    changed = v[1:] != v[:-1]  # NaN != NaN, so NaN pairs are cleared below (only if any)
    nan = np.isnan(v)
    if nan.any():
        changed &= ~(nan[1:] & nan[:-1])
    idx = np.flatnonzero(changed.any(axis=1)) + 1  # sorted, in [1, n - 1]
    tail = [] if len(idx) and idx[-1] == n - 1 else [n - 1]
    return np.concatenate(([0], idx, tail)).astype(np.int64)


def time_ns(t: np.ndarray) -> np.ndarray:
    """Simulation times (s) as ``timedelta64[ns]``, rounded to the nearest nanosecond.

    Rerun converts float seconds to nanoseconds by truncation (2.05 s -> 2049999999 ns), so
    the conversion is done here, with rounding.
    """
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64).astype("timedelta64[ns]")


def time_index(t: np.ndarray) -> list[rr.TimeColumn]:
    """The ``indexes`` argument of ``send_columns`` for times ``t`` (s)."""
    return [rr.TimeColumn(TIMELINE, duration=time_ns(t))]


def scalars(values: np.ndarray) -> rr.ComponentColumnList:
    """``Scalars`` columns of an (N, c) array (float64, contiguous)."""
    v = np.ascontiguousarray(values, dtype=np.float64).reshape(len(values), -1)
    return rr.Scalars.columns(scalars=v[:, 0] if v.shape[1] == 1 else v)


def log_series_styles(rec: rr.RecordingStream, specs: Sequence[Series], units: Sequence[str]):
    """Static ``SeriesLines`` (names, colours, step-after for held signals) of every entity."""
    step_after = rr.components.InterpolationMode.StepAfter
    for s in specs:
        rec.log(
            f"plots/{s.entity}",
            rr.SeriesLines(
                names=list(s.names),
                colors=list(s.colors),
                widths=[1.5] * len(s.names),
                interpolation_mode=[step_after] * len(s.names) if s.held else None,
            ),
            static=True,
        )
    extra = [("position/setpoint", "set-point"), ("attitude/setpoint", "set-point")]
    extra += [(f"units/{u}/reference", f"{u} reference (rad)") for u in units]
    for entity, name in extra:
        rec.log(
            f"plots/{entity}",
            rr.SeriesLines(names=name, colors=[SETPOINT_COLOR], widths=1.0),
            static=True,
        )


def send_series(
    rec: rr.RecordingStream,
    specs: Sequence[Series],
    traj: Trajectory,
    values: dict[str, np.ndarray],
    idx: np.ndarray,
) -> None:
    """Every series column: held ones at their change points, the others at ``idx``; each
    unit's reference at ``idx`` where it is finite."""
    t = np.asarray(traj.t, dtype=float)
    for s in specs:
        full = values[s.entity]
        rows = change_indices(full) if s.held else idx
        rec.send_columns(
            f"plots/{s.entity}", indexes=time_index(t[rows]), columns=scalars(full[rows])
        )
    refs = np.asarray(traj.unit_angle_ref, dtype=float).reshape(len(traj), -1)[idx]
    for k, u in enumerate(traj.unit_names):
        finite = np.isfinite(refs[:, k])
        if finite.any():
            rec.send_columns(
                f"plots/units/{u}/reference",
                indexes=time_index(t[idx][finite]),
                columns=scalars(refs[finite, k]),
            )


def send_setpoints(rec: rr.RecordingStream, t_start: float, t_end: float) -> None:
    """The hover set-point (zero) as two rows spanning the run, for position and attitude."""
    ends = np.array([t_start, t_end], dtype=float)
    for entity in ("position/setpoint", "attitude/setpoint"):
        rec.send_columns(f"plots/{entity}", indexes=time_index(ends), columns=scalars(np.zeros(2)))


# ---- blueprint ---------------------------------------------------------------------------------
def recording_blueprint(
    vehicle: str = "vehicle", unit_names: Sequence[str] = (), control_names: Sequence[str] = ()
) -> rrb.Blueprint:
    """The stored layout: the 3-D view (named after ``vehicle``) beside tabs of time series
    (the control fins' and propellers' forces when ``control_names`` has some)."""

    def ts(origin: str, name: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin=f"/plots/{origin}", name=name)

    units = [ts(f"units/{u}", f"{u} angle (rad)") for u in unit_names]
    tabs = rrb.Tabs(
        rrb.Vertical(
            ts("position", "Position X, Y, Z (m)"),
            ts("attitude", "Attitude phi, theta, psi (deg)"),
            name="States",
        ),
        rrb.Vertical(
            ts("velocity", "Body velocity u, v, w (m/s)"),
            ts("angular_velocity", "Body rate p, q, r (rad/s)"),
            name="Velocities",
        ),
        rrb.Vertical(*units, ts("unit_rate", "Unit rates (rad/s)"), name="Units"),
        rrb.Vertical(
            ts("thrust", "Thrust per thruster (N)"),
            ts("ideal_force", "Ideal force (N)"),
            ts("ideal_moment", "Ideal moment (N m)"),
            ts("applied_force", "Applied body force (N)"),
            *([ts("control_force", "Fin lift and propeller thrust (N)")] if control_names else []),
            name="Thrust",
        ),
        rrb.Vertical(
            ts("split_zoh", "Split-ZOH sub-interval"),
            ts("metrics", "Running RMS error of the held DOFs (m, deg)"),
            ts("effort", "Effort (N s) and azimuth travel (rad)"),
            name="Split-ZOH & metrics",
        ),
        name="Time series",
    )
    view3d = rrb.Spatial3DView(origin="/world", name=vehicle)
    return rrb.Blueprint(
        rrb.Horizontal(view3d, tabs, column_shares=[3, 2]),
        rrb.TimePanel(state="expanded"),
        collapse_panels=False,
    )
