"""Write a run to a Rerun ``.rrd`` recording: 3-D scene, time series, layout, properties.

:func:`save_recording` turns a :class:`~odyssey_sim.closed_loop.trajectory.Trajectory` into one
``.rrd`` file for offline viewing (``rerun PATH``). Every time-varying signal is sent as whole
columns with ``send_columns`` (one call per entity, never a per-sample ``log`` loop), so recording a
run costs a small fraction of simulating it (``benchmarks/bench_recording.py``).

Entity layout (timeline ``sim_time``: simulation time, duration semantics, seconds)
----------------------------------------------------------------------------------
3-D scene (MuJoCo world frame, ``x`` forward, ``y`` port, ``z`` up: right-handed, z up)::

    /world                       ViewCoordinates FLU (static; see below)
    /world/setpoint              Points3D at the origin: the hover set-point (static)
    /world/trail                 LineStrips3D: the CG path of the whole run (static)
    /world/hull                  Transform3D columns: translation = pos_mj, quaternion = quat_mj
    /world/hull/geom/<name>      the hull body's geoms at their MJCF size (ellipsoid, fins)
    /world/hull/ideal_force      Arrows3D columns: delivered ideal force (u_U, 0, -u_V) * scale
                                 (MuJoCo hull frame: body z down is MuJoCo -z), static origin
    /world/hull/assembly         Transform3D columns: body pose * hinge rotation by alpha
    /world/hull/assembly/geom/<name>      shaft and pods (rotate with the assembly)
    /world/hull/assembly/thrust_<side>    Arrows3D columns along the assembly x axis,
                                          length = thrust_actual * ARROW_SCALE

Time series (``Scalars``, float64; one entity per panel group, column ``i`` = ``SERIES`` name
``i``)::

    /plots/position              [X, Z] (m)          /plots/position/setpoint  [0] (2 rows)
    /plots/pitch                 [theta] (deg)       /plots/pitch/setpoint     [0] (2 rows)
    /plots/velocity              [u, v, w] (m/s, body frame, Fossen)
    /plots/angular_velocity      [p, q, r] (rad/s)
    /plots/assembly              [alpha wrapped to (-pi, pi], alpha accumulated] (rad)
    /plots/assembly/reference    [alpha reference] (rad; NaN rows are not sent)
    /plots/assembly_rate         [rate] (rad/s)
    /plots/thrust/cmd            [port, starboard] (N, held)
    /plots/thrust/actual         [port, starboard] (N)
    /plots/ideal_force/cmd       [u_U, u_V] (N, held)
    /plots/ideal_force/actual    [u_U, u_V] (N)
    /plots/applied_force         [F_x forward, F_z down] (N)
    /plots/split_zoh             [sub-interval index] (held; -1: not applicable)
    /plots/metrics               [running RMS of X (m), Z (m), theta (deg)]
    /plots/effort                [running int |F| dt (N s), running azimuth travel (rad)]

View coordinates. The MuJoCo world is x Forward, y Left (port), z Up: ``rr.ViewCoordinates.FLU``.
It is a right-handed z-up system, but Rerun's constant ``RIGHT_HAND_Z_UP`` means RFU (x right,
y forward); both give the same up axis and handedness, FLU also names the forward axis right.

Sampling. Held (zero-order-hold) signals — commands and the sub-interval index — are
recorded at their change points (plus first and last sample) and drawn step-after: lossless.
The smooth signals and the 3-D poses are recorded at every ``k``-th sample (plus the last) so
that their rate is at most ``max_rate_hz`` (default :data:`DEFAULT_MAX_RATE_HZ`; ``None`` = every
sample); a trajectory logged at or below that rate is recorded sample for sample. Recorded
values are the trajectory's values at those samples, unchanged (float64 for scalars; Rerun
stores translations and quaternions as float32). Running metrics are computed at full rate
before sampling; their last samples equal :mod:`odyssey_sim.closed_loop.metrics`'
``thrust_effort_Ns`` and ``azimuth_travel_rad``. The running RMS error is ``sqrt(int_0^t x^2 dt /
t)`` (trapezoid, ``|x(t_0)|`` at ``t_0``).

Properties (``/__properties/<group>``, ``rr.AnyValues``)
--------------------------------------------------------
``run``: every top-level scalar of ``traj.meta`` merged with ``properties`` (``controller``,
``scenario``, ``seed``, ...), plus ``odyssey_sim_version``, ``git_revision`` (when the package
is a git checkout), ``n_samples``, ``t_start_s``, ``t_end_s``, ``arrow_scale_m_per_N``.
Every top-level mapping (e.g. ``parameters``) becomes its own group with nested keys joined by
``.``; an array is stored flattened, with its shape under ``<key>.shape`` when it has ``ndim > 1``.

Atomic write
------------
The file is written to a hidden temporary file in the destination folder and renamed onto
``path`` (``os.replace``) only after the stream is flushed and closed; on any error the
temporary file is removed and the exception re-raised, so an interrupted run never leaves a
partial ``.rrd``. A destination folder that is missing or not writable raises
:class:`~odyssey_sim.errors.InputError` before any work (:func:`check_writable`).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import odyssey_sim
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.conventions import wrap_angle
from odyssey_sim.errors import InputError
from odyssey_sim.io import outputs

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

__all__ = [
    "ARROW_SCALE",
    "DEFAULT_MAX_RATE_HZ",
    "SERIES",
    "TIMELINE",
    "change_indices",
    "check_writable",
    "git_revision",
    "recording_blueprint",
    "running_metrics",
    "sample_indices",
    "save_recording",
    "series_values",
    "time_ns",
]

#: The simulation-time timeline name (duration semantics, seconds).
TIMELINE = "sim_time"
#: Thrust-arrow length per newton (m/N): 100 N draws a 1 m arrow.
ARROW_SCALE = 0.01
#: At most this many points in the static CG trail (evenly decimated, last point kept).
MAX_TRAIL_POINTS = 20_000
#: Default highest recorded rate of smooth signals and 3-D poses (Hz): about a display frame rate,
#: >3 samples per 68 ms thrust lag, and keeps recording < 10 % of a bare 60 000-step simulation
#: (benchmarks/bench_recording.py); held (ZOH) signals are recorded losslessly anyway.
DEFAULT_MAX_RATE_HZ = 50.0

_PACKAGE_DIR = Path(odyssey_sim.__file__).resolve().parent
_THRUSTERS = (
    ("port", "thruster_port", (220, 40, 40)),
    ("starboard", "thruster_starboard", (40, 180, 60)),
)
_IDEAL_COLOR = (220, 40, 220)
_SETPOINT_COLOR = (140, 140, 140)


# ---- paths -------------------------------------------------------------------------------------
def check_writable(path: str | Path) -> Path:
    """Check that a recording can be written at ``path`` (see
    :func:`odyssey_sim.io.outputs.check_writable`); raises :class:`InputError`."""
    return outputs.check_writable(path, "recording")


def git_revision(package_dir: str | Path = _PACKAGE_DIR) -> str | None:
    """``git rev-parse HEAD`` when ``package_dir`` (the installed package) sits directly in the
    top folder of a git checkout (a source or editable install), else None."""
    repo_dir = Path(package_dir).parent
    try:
        out = subprocess.run(
            ["git", "-C", str(repo_dir), "rev-parse", "--show-toplevel", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    lines = out.stdout.split()
    if out.returncode != 0 or len(lines) != 2:
        return None
    try:
        if Path(lines[0]).resolve() != Path(repo_dir).resolve():
            return None  # the package sits inside some other repository (e.g. a vendored copy)
    except OSError:
        return None
    return lines[1]


# ---- properties --------------------------------------------------------------------------------
def _flatten(key: str, value: Any, out: dict[str, Any]) -> None:
    """Flatten ``value`` under ``key`` into AnyValues-compatible entries of ``out``."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    if isinstance(value, Mapping):
        for k, v in value.items():
            _flatten(f"{key}.{k}" if key else str(k), v, out)
        return
    if value is None:
        out[key] = "None"
    elif isinstance(value, (bool, np.bool_)):
        out[key] = bool(value)
    elif isinstance(value, (int, np.integer)):
        out[key] = int(value)
    elif isinstance(value, (float, np.floating)):
        out[key] = float(value)
    elif isinstance(value, str):
        out[key] = value
    elif isinstance(value, os.PathLike):
        out[key] = os.fspath(value)
    elif isinstance(value, (np.ndarray, list, tuple)):
        try:
            arr = np.asarray(value)
        except ValueError:  # ragged
            arr = np.asarray([str(v) for v in value])
        if arr.dtype == object:
            arr = np.asarray([str(v) for v in arr.ravel()])
        if arr.dtype.kind == "c":
            out[f"{key}.real"] = arr.real.ravel().astype(float)
            out[f"{key}.imag"] = arr.imag.ravel().astype(float)
        elif arr.dtype.kind in "biuf":
            kind = {"b": bool, "i": np.int64, "u": np.int64, "f": np.float64}[arr.dtype.kind]
            out[key] = arr.ravel().astype(kind)
        else:
            out[key] = [str(v) for v in arr.ravel()]
        if arr.ndim > 1:
            out[f"{key}.shape"] = np.asarray(arr.shape, dtype=np.int64)
    else:
        out[key] = str(value)


def _arrow(value: Any) -> Any:
    """A flattened property value as a ``pyarrow`` array.

    Passing arrays (not Python values) to ``rr.AnyValues`` bypasses Rerun's process-global
    "first type wins" registry, in which a key logged once as ``int`` silently drops a later
    ``float`` or ``str`` value of the same key (e.g. across the runs of a sweep).
    """
    import pyarrow as pa

    if isinstance(value, bool):
        return pa.array([value], type=pa.bool_())
    if isinstance(value, int):
        return pa.array([value], type=pa.int64())
    if isinstance(value, float):
        return pa.array([value], type=pa.float64())
    if isinstance(value, str):
        return pa.array([value], type=pa.string())
    if isinstance(value, np.ndarray):
        return pa.array(value)
    return pa.array([str(v) for v in value], type=pa.string())


def _property_groups(
    traj: Trajectory, properties: Mapping[str, object] | None, application_id: str
) -> dict[str, dict[str, Any]]:
    """Recording properties, ``{group: {key: value}}`` (values become arrays when sent)."""
    merged: dict[str, object] = {**traj.meta, **(properties or {})}
    run: dict[str, Any] = {}
    groups: dict[str, dict[str, Any]] = {}
    for key, value in merged.items():
        if isinstance(value, Mapping) or (
            dataclasses.is_dataclass(value) and not isinstance(value, type)
        ):
            flat: dict[str, Any] = {}
            _flatten("", value, flat)
            groups[str(key)] = flat
        else:
            _flatten(str(key), value, run)
    run["odyssey_sim_version"] = odyssey_sim.__version__
    rev = git_revision()
    if rev is not None:
        run["git_revision"] = rev
    run["application_id"] = application_id
    run["n_samples"] = len(traj)
    run["t_start_s"] = float(traj.t[0])
    run["t_end_s"] = float(traj.t[-1])
    run["arrow_scale_m_per_N"] = ARROW_SCALE
    run["timeline"] = TIMELINE
    return {"run": run, **{k: v for k, v in groups.items() if v and k != "run"}}


# ---- model geometry ----------------------------------------------------------------------------
def _default_model() -> mujoco.MjModel:
    import mujoco

    from odyssey_sim.plant.mjcf import build_odyssey_mjcf

    return mujoco.MjModel.from_xml_string(build_odyssey_mjcf())


def _wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return q[..., [1, 2, 3, 0]]


def _quat_rotate(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector(s) ``v`` by unit quaternion(s) ``q`` (MuJoCo order), broadcasting."""
    w = q_wxyz[..., :1]
    u = q_wxyz[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of MuJoCo-order quaternions, broadcasting."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def _rgb(model: mujoco.MjModel, gid: int) -> list[int]:
    mat = int(model.geom_matid[gid])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[gid]
    return [int(round(255 * float(c))) for c in rgba[:4]]


def _geom_archetype(model: mujoco.MjModel, gid: int, fill_mode: Any) -> Any | None:
    """A Rerun archetype drawing MuJoCo geom ``gid`` in its body frame (None if unsupported)."""
    import mujoco
    import rerun as rr

    gtype = int(model.geom_type[gid])
    size = np.asarray(model.geom_size[gid], dtype=float)
    pos = np.asarray(model.geom_pos[gid], dtype=float)
    quat = np.asarray(model.geom_quat[gid], dtype=float)
    color = [_rgb(model, gid)]
    xyzw = [_wxyz_to_xyzw(quat)]
    g = mujoco.mjtGeom
    if gtype == g.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(
            half_sizes=[size], centers=[pos], quaternions=xyzw, colors=color, fill_mode=fill_mode
        )
    if gtype == g.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(
            half_sizes=[[size[0]] * 3],
            centers=[pos],
            quaternions=xyzw,
            colors=color,
            fill_mode=fill_mode,
        )
    if gtype == g.mjGEOM_BOX:
        return rr.Boxes3D(
            half_sizes=[size], centers=[pos], quaternions=xyzw, colors=color, fill_mode=fill_mode
        )
    if gtype == g.mjGEOM_CYLINDER:  # both: axis = local z, centred
        return rr.Cylinders3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            centers=[pos],
            quaternions=xyzw,
            colors=color,
            fill_mode=fill_mode,
        )
    if gtype == g.mjGEOM_CAPSULE:  # Rerun's capsule starts at its origin and extends along +z
        start = pos - _quat_rotate(quat, np.array([0.0, 0.0, size[1]]))
        return rr.Capsules3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            translations=[start],
            quaternions=xyzw,
            colors=color,
        )
    return None


def _body_id(model: mujoco.MjModel, name: str) -> int:
    import mujoco

    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if bid < 0:
        raise InputError(f"the MuJoCo model has no body named {name!r} (not an Odyssey model?)")
    return int(bid)


def _site_pos(model: mujoco.MjModel, name: str, body: int) -> np.ndarray:
    """Site position in ``body``'s frame (the site must sit on that body)."""
    import mujoco

    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    if sid < 0 or int(model.site_bodyid[sid]) != body:
        raise InputError(f"the MuJoCo model has no site {name!r} on the expected body")
    return np.asarray(model.site_pos[sid], dtype=float)


def _geom_name(model: mujoco.MjModel, gid: int) -> str:
    import mujoco

    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, gid)
    return name if name else f"geom_{gid}"


# ---- trajectory checks and derived series ------------------------------------------------------
def _check_trajectory(traj: Trajectory) -> None:
    n = len(traj)
    if n < 1:
        raise InputError("cannot record an empty trajectory (no samples)")
    shapes = {
        "state": (n, 6),
        "nu": (n, 6),
        "pos_mj": (n, 3),
        "quat_mj": (n, 4),
        "assembly_angle": (n,),
        "assembly_angle_ref": (n,),
        "assembly_rate": (n,),
        "thrust_cmd": (n, 2),
        "thrust_actual": (n, 2),
        "ideal_force_cmd": (n, 2),
        "ideal_force_actual": (n, 2),
        "applied_force": (n, 2),
        "azimuth": (n,),
        "subinterval": (n,),
    }
    if np.shape(traj.t) != (n,):
        raise InputError(f"trajectory field 't' must be 1-D, got shape {np.shape(traj.t)}")
    for name, shape in shapes.items():
        got = np.shape(getattr(traj, name))
        if got != shape:
            raise InputError(f"trajectory field {name!r} has shape {got}, expected {shape}")


def _cumtrapz(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    out = np.zeros_like(y, dtype=float)
    if len(y) > 1:
        out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))
    return out


def _running_rms(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    elapsed = t - t[0]
    integral = _cumtrapz(t, x * x)
    with np.errstate(divide="ignore", invalid="ignore"):
        rms = np.sqrt(integral / elapsed)
    rms[elapsed <= 0] = np.abs(x[elapsed <= 0])
    return rms


def running_metrics(traj: Trajectory) -> dict[str, np.ndarray]:
    """Running metrics at every trajectory sample (full rate, before any decimation).

    ``rms_X``, ``rms_Z`` (m), ``rms_theta`` (deg): ``sqrt(int_0^t x^2 dt / t)``;
    ``thrust_effort`` (N s): ``int |F| dt`` (trapezoid); ``azimuth_travel`` (rad):
    ``sum |d azimuth|`` — the last two end at :mod:`odyssey_sim.closed_loop.metrics`' values.
    """
    t = np.asarray(traj.t, dtype=float)
    state = np.asarray(traj.state, dtype=float)
    force = np.asarray(traj.applied_force, dtype=float)
    azimuth = np.asarray(traj.azimuth, dtype=float)
    travel = np.zeros_like(azimuth)
    if len(azimuth) > 1:
        travel[1:] = np.cumsum(np.abs(np.diff(azimuth)))
    return {
        "rms_X": _running_rms(t, state[:, 0]),
        "rms_Z": _running_rms(t, state[:, 1]),
        "rms_theta": _running_rms(t, np.degrees(state[:, 2])),
        "thrust_effort": _cumtrapz(t, np.hypot(force[:, 0], force[:, 1])),
        "azimuth_travel": travel,
    }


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
    same = (v[1:] == v[:-1]) | (np.isnan(v[1:]) & np.isnan(v[:-1]))
    idx = np.flatnonzero(~np.all(same, axis=1)) + 1  # sorted, in [1, n - 1]
    tail = [] if len(idx) and idx[-1] == n - 1 else [n - 1]
    return np.concatenate(([0], idx, tail)).astype(np.int64)


# ---- blueprint ---------------------------------------------------------------------------------
def recording_blueprint() -> Any:
    """The stored layout: the 3-D view beside tabs of grouped time-series panels."""
    import rerun.blueprint as rrb

    def ts(origin: str, name: str) -> Any:
        return rrb.TimeSeriesView(origin=f"/plots/{origin}", name=name)

    tabs = rrb.Tabs(
        rrb.Vertical(
            ts("position", "Position X, Z (m)"), ts("pitch", "Pitch (deg)"), name="States"
        ),
        rrb.Vertical(
            ts("velocity", "Body velocity u, v, w (m/s)"),
            ts("angular_velocity", "Body rate p, q, r (rad/s)"),
            name="Velocities",
        ),
        rrb.Vertical(
            ts("assembly", "Assembly angle (rad)"),
            ts("assembly_rate", "Assembly rate (rad/s)"),
            name="Assembly",
        ),
        rrb.Vertical(
            ts("thrust", "Vectored thrust (N)"),
            ts("ideal_force", "Ideal force (N)"),
            ts("applied_force", "Applied body force (N)"),
            name="Thrust",
        ),
        rrb.Vertical(
            ts("split_zoh", "Split-ZOH sub-interval"),
            ts("metrics", "Running RMS error (m, m, deg)"),
            ts("effort", "Effort (N s) and azimuth travel (rad)"),
            name="Split-ZOH & metrics",
        ),
        name="Time series",
    )
    view3d = rrb.Spatial3DView(origin="/world", name="Odyssey IV")
    return rrb.Blueprint(
        rrb.Horizontal(view3d, tabs, column_shares=[3, 2]),
        rrb.TimePanel(state="expanded"),
        collapse_panels=False,
    )


# ---- the writer --------------------------------------------------------------------------------
_RED, _GREEN, _BLUE = (220, 40, 40), (40, 180, 60), (40, 90, 220)
_ORANGE, _PURPLE = (240, 140, 20), (150, 60, 200)

#: Time-series entities under ``/plots``: (entity, legend names, colours, held signal).
#: A held (zero-order-hold) signal is recorded at its change points only and drawn step-after;
#: the others at the :func:`sample_indices` rate. Column ``i`` of an entity is ``names[i]``.
SERIES: tuple[tuple[str, tuple[str, ...], tuple[tuple[int, int, int], ...], bool], ...] = (
    ("position", ("X (m)", "Z (m, down)"), (_RED, _BLUE), False),
    ("pitch", ("theta (deg, nose-up)",), (_GREEN,), False),
    ("velocity", ("u (m/s)", "v (m/s)", "w (m/s)"), (_RED, _GREEN, _BLUE), False),
    ("angular_velocity", ("p (rad/s)", "q (rad/s)", "r (rad/s)"), (_RED, _GREEN, _BLUE), False),
    ("assembly", ("alpha wrapped (rad)", "alpha accumulated (rad)"), (_ORANGE, _BLUE), False),
    ("assembly_rate", ("rate (rad/s)",), (_BLUE,), False),
    ("thrust/cmd", ("port cmd (N)", "starboard cmd (N)"), ((240, 150, 150), (150, 220, 160)), True),
    ("thrust/actual", ("port actual (N)", "starboard actual (N)"), (_RED, _GREEN), False),
    ("ideal_force/cmd", ("u_U cmd (N)", "u_V cmd (N)"), ((240, 150, 150), (150, 170, 240)), True),
    ("ideal_force/actual", ("u_U actual (N)", "u_V actual (N)"), (_RED, _BLUE), False),
    ("applied_force", ("F_x fwd (N)", "F_z down (N)"), (_RED, _BLUE), False),
    ("split_zoh", ("sub-interval index",), (_PURPLE,), True),
    ("metrics", ("rms X (m)", "rms Z (m)", "rms theta (deg)"), (_RED, _BLUE, _GREEN), False),
    ("effort", ("thrust effort (N s)", "azimuth travel (rad)"), (_ORANGE, _PURPLE), False),
)


def series_values(traj: Trajectory) -> dict[str, np.ndarray]:
    """Full-rate ``(N, k)`` value arrays of every :data:`SERIES` entity (float64)."""
    state = np.asarray(traj.state, dtype=float)
    nu = np.asarray(traj.nu, dtype=float)
    alpha = np.asarray(traj.assembly_angle, dtype=float)
    m = running_metrics(traj)
    return {
        "position": state[:, 0:2],
        "pitch": np.degrees(state[:, 2:3]),
        "velocity": nu[:, 0:3],
        "angular_velocity": nu[:, 3:6],
        "assembly": np.column_stack([wrap_angle(alpha), alpha]),
        "assembly_rate": np.asarray(traj.assembly_rate, dtype=float)[:, None],
        "thrust/cmd": np.asarray(traj.thrust_cmd, dtype=float),
        "thrust/actual": np.asarray(traj.thrust_actual, dtype=float),
        "ideal_force/cmd": np.asarray(traj.ideal_force_cmd, dtype=float),
        "ideal_force/actual": np.asarray(traj.ideal_force_actual, dtype=float),
        "applied_force": np.asarray(traj.applied_force, dtype=float),
        "split_zoh": np.asarray(traj.subinterval, dtype=float)[:, None],
        "metrics": np.column_stack([m["rms_X"], m["rms_Z"], m["rms_theta"]]),
        "effort": np.column_stack([m["thrust_effort"], m["azimuth_travel"]]),
    }


def time_ns(t: np.ndarray) -> np.ndarray:
    """Simulation times (s) as ``timedelta64[ns]``, rounded to the nearest nanosecond.

    Rerun converts float seconds to nanoseconds by truncation (2.05 s -> 2049999999 ns), so
    the conversion is done here, with rounding.
    """
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64).astype("timedelta64[ns]")


def _scalars(values: np.ndarray) -> Any:
    import rerun as rr

    v = np.ascontiguousarray(values, dtype=np.float64)
    return rr.Scalars.columns(scalars=v[:, 0] if v.shape[1] == 1 else v)


def _write(
    rec: Any,
    traj: Trajectory,
    model: mujoco.MjModel,
    groups: dict[str, dict[str, Any]],
    idx: np.ndarray,
) -> None:
    import mujoco
    import rerun as rr

    t_all = np.asarray(traj.t, dtype=float)
    t = t_all[idx]
    n = len(idx)
    time_col = [rr.TimeColumn(TIMELINE, duration=time_ns(t))]

    def send(entity: str, columns: Any) -> None:
        rec.send_columns(entity, indexes=time_col, columns=columns)

    # -- properties
    for name, values in groups.items():
        rec.send_property(name, rr.AnyValues(**{k: _arrow(v) for k, v in values.items()}))

    # -- static scene
    hull_id = _body_id(model, "hull")
    asm_id = _body_id(model, "assembly")
    rec.log("world", rr.ViewCoordinates.FLU, static=True)  # right-handed, z up, x forward
    rec.log(
        "world/setpoint",
        rr.Points3D(
            [[0.0, 0.0, 0.0]], radii=0.04, colors=[_SETPOINT_COLOR], labels=["hover set-point"]
        ),
        static=True,
    )
    pos_all = np.asarray(traj.pos_mj, dtype=float)
    trail = pos_all
    if len(trail) > MAX_TRAIL_POINTS:  # evenly decimated, first and last points kept
        trail = trail[np.linspace(0, len(trail) - 1, MAX_TRAIL_POINTS).round().astype(int)]
    trail = trail[np.all(np.isfinite(trail), axis=1)]
    rec.log(
        "world/trail",
        rr.LineStrips3D([trail], radii=0.005, colors=[(60, 160, 255)], labels=["CG path"]),
        static=True,
    )
    hull_fill = rr.components.FillMode.TransparentFillMajorWireframe
    solid = rr.components.FillMode.Solid
    for gid in range(model.ngeom):
        body = int(model.geom_bodyid[gid])
        if body == hull_id:
            # the hull shell is see-through so the assembly inside it stays visible
            is_shell = int(model.geom_type[gid]) == mujoco.mjtGeom.mjGEOM_ELLIPSOID
            base, fill = "world/hull/geom", hull_fill if is_shell else solid
        elif body == asm_id:
            base, fill = "world/hull/assembly/geom", solid
        else:
            continue
        arch = _geom_archetype(model, gid, fill)
        if arch is not None:
            rec.log(f"{base}/{_geom_name(model, gid)}", arch, static=True)

    # -- hull pose (MuJoCo wxyz -> Rerun xyzw)
    send(
        "world/hull",
        rr.Transform3D.columns(
            translation=pos_all[idx], quaternion=_wxyz_to_xyzw(np.asarray(traj.quat_mj)[idx])
        ),
    )

    # -- assembly pose in the hull frame: body pose * rotation by (alpha - qpos0) about the hinge
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "assembly")
    if jid < 0 or int(model.jnt_bodyid[jid]) != asm_id:
        raise InputError("the MuJoCo model has no hinge joint 'assembly' on body 'assembly'")
    axis = np.asarray(model.jnt_axis[jid], dtype=float)
    anchor = np.asarray(model.jnt_pos[jid], dtype=float)
    qpos0 = float(model.qpos0[model.jnt_qposadr[jid]])
    angle = np.asarray(traj.assembly_angle, dtype=float)[idx] - qpos0
    q_hinge = np.column_stack(
        [np.cos(angle / 2), np.outer(np.sin(angle / 2), axis / np.linalg.norm(axis))]
    )
    body_q = np.asarray(model.body_quat[asm_id], dtype=float)
    body_p = np.asarray(model.body_pos[asm_id], dtype=float)
    q_asm = _quat_mul(body_q[None, :], q_hinge)
    p_asm = body_p + _quat_rotate(body_q, anchor - _quat_rotate(q_hinge, anchor))
    send(
        "world/hull/assembly",
        rr.Transform3D.columns(translation=p_asm, quaternion=_wxyz_to_xyzw(q_asm)),
    )

    # -- force arrows: origins static, vectors as columns
    zeros = np.zeros(n)
    thrust = np.asarray(traj.thrust_actual, dtype=float)[idx]
    arrows = [
        (
            f"world/hull/assembly/thrust_{side}",
            _site_pos(model, site, asm_id),
            np.column_stack([ARROW_SCALE * thrust[:, i], zeros, zeros]),
            color,
            f"thrust {side}",
        )
        for i, (side, site, color) in enumerate(_THRUSTERS)
    ]
    ideal = np.asarray(traj.ideal_force_actual, dtype=float)[idx]
    arrows.append(
        (
            "world/hull/ideal_force",
            _site_pos(model, "ideal_force", hull_id),
            ARROW_SCALE * np.column_stack([ideal[:, 0], zeros, -ideal[:, 1]]),  # body z down
            _IDEAL_COLOR,
            "ideal force",
        )
    )
    for entity, origin, vectors, color, label in arrows:
        rec.log(
            entity,
            rr.Arrows3D.from_fields(
                origins=[origin], radii=[0.015], colors=[color], labels=[label]
            ),
            static=True,
        )
        send(entity, rr.Arrows3D.columns(vectors=vectors))

    # -- time series
    t_ends = np.array([t_all[0], t_all[-1]])
    for entity in ("position/setpoint", "pitch/setpoint"):
        rec.log(
            f"plots/{entity}",
            rr.SeriesLines(names="set-point", colors=[_SETPOINT_COLOR], widths=1.0),
            static=True,
        )
        rec.send_columns(
            f"plots/{entity}",
            indexes=[rr.TimeColumn(TIMELINE, duration=time_ns(t_ends))],
            columns=rr.Scalars.columns(scalars=np.zeros(2)),
        )
    step_mode = rr.components.InterpolationMode.StepAfter
    values = series_values(traj)
    for entity, names, colors, held in SERIES:
        full = values[entity]
        rec.log(
            f"plots/{entity}",
            rr.SeriesLines(
                names=list(names),
                colors=list(colors),
                widths=[1.5] * len(names),
                interpolation_mode=[step_mode] * len(names) if held else None,
            ),
            static=True,
        )
        rows = change_indices(full) if held else idx
        rec.send_columns(
            f"plots/{entity}",
            indexes=[rr.TimeColumn(TIMELINE, duration=time_ns(t_all[rows]))],
            columns=_scalars(full[rows]),
        )
    ref = np.asarray(traj.assembly_angle_ref, dtype=float)[idx]
    finite = np.isfinite(ref)
    rec.log(
        "plots/assembly/reference",
        rr.SeriesLines(names="alpha reference (rad)", colors=[_SETPOINT_COLOR], widths=1.0),
        static=True,
    )
    if finite.any():
        rec.send_columns(
            "plots/assembly/reference",
            indexes=[rr.TimeColumn(TIMELINE, duration=time_ns(t[finite]))],
            columns=rr.Scalars.columns(scalars=ref[finite]),
        )


def save_recording(
    traj: Trajectory,
    path: str | Path,
    *,
    model: mujoco.MjModel | None = None,
    properties: Mapping[str, object] | None = None,
    application_id: str = "odyssey-sim",
    max_rate_hz: float | None = DEFAULT_MAX_RATE_HZ,
) -> Path:
    """Write ``traj`` to the Rerun recording ``path`` atomically; return ``path``.

    Parameters
    ----------
    traj : the run to record (see the module docstring for what is drawn and plotted).
    path : destination ``.rrd``; its folder must exist and be writable (:class:`InputError`
        otherwise, raised before any work).
    model : the compiled Odyssey MuJoCo model the run used (for the geometry at real size);
        ``None`` compiles the default :func:`~odyssey_sim.plant.mjcf.build_odyssey_mjcf`.
    properties : run description stored as recording properties (controller, parameters,
        scenario, seed, ...), merged over ``traj.meta``; nested mappings and arrays are
        flattened. The package version and git revision are added.
    application_id : Rerun application id.
    max_rate_hz : highest sample rate of the smooth signals and the 3-D poses (every k-th
        sample plus the last, see :func:`sample_indices`); held signals are always lossless
        (change points). ``None`` records every sample.

    Raises
    ------
    InputError : unwritable/missing destination folder, malformed trajectory, or a model
        without the Odyssey bodies, joint and sites.
    """
    dest = check_writable(path)
    _check_trajectory(traj)
    if max_rate_hz is not None and not (np.isfinite(max_rate_hz) and max_rate_hz > 0):
        raise InputError(f"max_rate_hz must be a positive number or None, got {max_rate_hz!r}")
    import rerun as rr

    if model is None:
        model = _default_model()
    idx = sample_indices(np.asarray(traj.t, dtype=float), max_rate_hz)
    groups = _property_groups(traj, properties, application_id)
    groups["run"]["max_rate_hz"] = "every sample" if max_rate_hz is None else float(max_rate_hz)
    groups["run"]["n_samples_recorded"] = len(idx)
    blueprint = recording_blueprint()
    tmp = dest.parent / f".{dest.name}.{uuid.uuid4().hex[:12]}.rrd.tmp"
    rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    try:
        rec.save(tmp, default_blueprint=blueprint)
        _write(rec, traj, model, groups, idx)
        rec.flush()
        rec.disconnect()
        if not tmp.is_file() or tmp.stat().st_size == 0:
            raise OSError(f"Rerun did not write the recording to {tmp}")
        os.replace(tmp, dest)
    except BaseException:
        try:
            rec.disconnect()
        finally:
            tmp.unlink(missing_ok=True)
        raise
    return dest
