"""Write a run to a Rerun ``.rrd`` file atomically, or stream it block by block.

:class:`RecordingWriter` sends one run to any ``rr.RecordingStream`` (a file, a gRPC
connection, a served stream) in three steps: :meth:`~RecordingWriter.begin` (static scene and
series styles), :meth:`~RecordingWriter.rows` (every time-varying signal of a block of rows as
columns, with ``send_columns``: never a per-sample ``log`` loop) and
:meth:`~RecordingWriter.end` (set-points, CG trail, properties). :func:`save_recording` does
all three for a whole trajectory; :mod:`odyssey_sim.io.recording.live` calls ``rows`` as the
run goes. Both therefore send the same entities.

Atomic write: the file is written to a hidden temporary file staged by
:class:`odyssey_sim.io.outputs.OutputSet` in the destination folder and renamed onto ``path``
only after the stream is flushed and closed; on any error the staged file is removed, so an
interrupted run never leaves a partial ``.rrd``. A destination that cannot be written raises
:class:`~odyssey_sim.errors.InputError` before any work (:func:`check_writable`).
"""

from __future__ import annotations

import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import rerun as rr

from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.errors import InputError
from odyssey_sim.io import outputs
from odyssey_sim.io.recording import scene, series
from odyssey_sim.io.recording.properties import property_groups, send_properties
from odyssey_sim.plant.simulator import load_model
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle

__all__ = ["RecordingWriter", "check_trajectory", "check_writable", "save_recording"]


def check_writable(path: str | Path) -> Path:
    """Check that a recording can be written at ``path`` (see
    :func:`odyssey_sim.io.outputs.check_writable`); raises :class:`InputError`."""
    return outputs.check_writable(path, "recording")


def check_trajectory(traj: Trajectory) -> None:
    """:class:`InputError` unless ``traj`` is a Trajectory whose every field has the shape its
    names imply."""
    if not isinstance(traj, Trajectory):
        raise InputError(
            f"traj must be an odyssey_sim.closed_loop.trajectory.Trajectory, got "
            f"{type(traj).__name__}",
            "traj",
        )
    n = len(traj)
    if n < 1:
        raise InputError("cannot record an empty trajectory (no samples)", "traj")
    k, m = len(traj.unit_names), len(traj.thruster_names)
    shapes = {
        "state": (n, 6),
        "pose": (n, 6),
        "nu": (n, 6),
        "pos_mj": (n, 3),
        "quat_mj": (n, 4),
        "unit_angle": (n, k),
        "unit_angle_ref": (n, k),
        "unit_rate": (n, k),
        "thrust_cmd": (n, m),
        "thrust_actual": (n, m),
        "ideal_wrench_cmd": (n, 6),
        "ideal_wrench_actual": (n, 6),
        "applied_force": (n, 3),
        "subinterval": (n,),
    }
    if np.shape(traj.t) != (n,):
        raise InputError(f"trajectory field 't' must be 1-D, got shape {np.shape(traj.t)}", "traj")
    for name, shape in shapes.items():
        got = np.shape(getattr(traj, name))
        if got != shape:
            raise InputError(f"trajectory field {name!r} has shape {got}, expected {shape}", "traj")
    if np.shape(traj.azimuth)[:1] != (n,):
        raise InputError(f"trajectory field 'azimuth' must have {n} rows", "traj")


def model_for(traj: Trajectory) -> mujoco.MjModel:
    """The model a trajectory ran on, rebuilt from ``traj.meta["vehicle"]`` (default vehicle
    if absent), with the ideal-wrench actuators when the trajectory used them."""
    spec = get_vehicle(str(traj.meta.get("vehicle", DEFAULT_VEHICLE)))
    used = bool(np.any(traj.ideal_wrench_cmd != 0) or np.any(traj.ideal_wrench_actual != 0))
    return load_model(spec, ideal_wrench=used and spec.ideal_wrench is not None)


class RecordingWriter:
    """One run sent to ``rec``: :meth:`begin`, then :meth:`rows` per block, then :meth:`end`.

    Parameters
    ----------
    rec : the stream (its sinks decide where the data go).
    model : the compiled MuJoCo model of the run (geometry, sites, gears, hinges).
    unit_names, thruster_names : the trajectory's actuator columns.
    held : the held DOFs whose running RMS is plotted.
    max_rate_hz : highest rate of the smooth signals and poses (``None``: every sample).
    """

    def __init__(
        self,
        rec: rr.RecordingStream,
        model: mujoco.MjModel,
        unit_names: tuple[str, ...],
        thruster_names: tuple[str, ...],
        held: tuple[str, ...],
        max_rate_hz: float | None,
    ) -> None:
        self.rec = rec
        self.model = model
        self.layout = scene.scene_layout(model, unit_names, thruster_names)
        self.specs = series.series_specs(unit_names, thruster_names, held)
        self.unit_names = unit_names
        self.max_rate_hz = max_rate_hz
        self.carry: series.RunningTotals | None = None
        self.t_first: float | None = None
        self.t_last: float | None = None
        self.rows_sent = 0
        self.samples_sent = 0

    def begin(self) -> None:
        """The static scene (geometry, arrow origins) and the series' names and colours."""
        scene.log_static_scene(self.rec, self.model, self.layout)
        series.log_series_styles(self.rec, self.specs, self.unit_names)

    def rows(self, traj: Trajectory) -> None:
        """Send a block of consecutive rows of the run (the whole run, or the rows since the
        last block); running metrics continue from the previous block."""
        if len(traj) == 0:
            return
        if tuple(traj.unit_names) != self.unit_names:
            raise InputError("a block of rows has other azimuth units than the recording", "traj")
        t = np.asarray(traj.t, dtype=float)
        idx = series.sample_indices(t, self.max_rate_hz)
        values, self.carry = series.series_values(traj, self.carry)
        index = series.time_index(t[idx])
        scene.send_poses_and_arrows(self.rec, self.layout, traj, idx, index)
        series.send_series(self.rec, self.specs, traj, values, idx)
        if self.t_first is None:
            self.t_first = float(t[0])
        self.t_last = float(t[-1])
        self.rows_sent += len(traj)
        self.samples_sent += len(idx)

    def end(self, pos_mj: np.ndarray, groups: Mapping[str, Mapping[str, Any]]) -> None:
        """Set-points over the run, the CG trail of the whole run, the property groups."""
        if self.t_first is not None and self.t_last is not None:
            series.send_setpoints(self.rec, self.t_first, self.t_last)
        scene.log_trail(self.rec, pos_mj)
        send_properties(self.rec, groups)


def save_recording(
    traj: Trajectory,
    path: str | Path,
    *,
    model: mujoco.MjModel | None = None,
    properties: Mapping[str, object] | None = None,
    application_id: str = "odyssey-sim",
    max_rate_hz: float | None = series.DEFAULT_MAX_RATE_HZ,
) -> Path:
    """Write ``traj`` to the Rerun recording ``path`` atomically; return ``path``.

    Parameters
    ----------
    traj : the run to record (entities: :mod:`odyssey_sim.io.recording`).
    path : destination ``.rrd``; its folder must exist and be writable (:class:`InputError`
        otherwise, raised before any work).
    model : the compiled MuJoCo model the run used (``RunResult.model``); ``None`` rebuilds it
        from ``traj.meta["vehicle"]`` (:func:`model_for`).
    properties : run description stored as recording properties (metrics, parameters, ...),
        merged over ``traj.meta``; nested mappings and arrays are flattened. The package
        version and git revision are added.
    application_id : Rerun application id.
    max_rate_hz : highest sample rate of the smooth signals and the 3-D poses (every k-th
        sample plus the last); held signals are always lossless. ``None`` records every sample.

    Raises
    ------
    InputError : unwritable/missing destination folder, malformed trajectory, or a model
        without the trajectory's bodies, hinges, sites and actuators.
    """
    check_trajectory(traj)
    if not isinstance(path, (str, Path)) or not str(path).strip():
        raise InputError(f"path must be a file path (str or Path), got {path!r}", "path")
    if model is not None and not isinstance(model, mujoco.MjModel):
        raise InputError(
            f"model must be a mujoco.MjModel or None, got {type(model).__name__}", "model"
        )
    if properties is not None and not isinstance(properties, Mapping):
        raise InputError(
            f"properties must be a mapping or None, got {type(properties).__name__}", "properties"
        )
    dest = check_writable(path)
    if max_rate_hz is not None and not (
        isinstance(max_rate_hz, (int, float)) and np.isfinite(max_rate_hz) and max_rate_hz > 0
    ):
        raise InputError(
            f"max_rate_hz must be a positive number or None, got {max_rate_hz!r}", "max_rate_hz"
        )
    if model is None:
        model = model_for(traj)
    held = series.held_dofs(traj)
    groups = property_groups(
        traj,
        properties,
        application_id=application_id,
        arrow_scale=scene.ARROW_SCALE,
        timeline=series.TIMELINE,
    )
    blueprint = series.recording_blueprint(
        str(traj.meta.get("vehicle", "vehicle")), traj.unit_names
    )
    with outputs.OutputSet() as out:
        staged = out.file(dest, "recording")
        rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        try:
            writer = RecordingWriter(
                rec,
                model,
                tuple(traj.unit_names),
                tuple(traj.thruster_names),
                held,
                max_rate_hz,
            )
            rec.save(staged.staged, default_blueprint=blueprint)
            writer.begin()
            writer.rows(traj)
            groups["run"]["max_rate_hz"] = (
                "every sample" if max_rate_hz is None else float(max_rate_hz)
            )
            groups["run"]["n_samples_recorded"] = writer.samples_sent
            writer.end(traj.pos_mj, groups)
            rec.flush()
        finally:
            rec.disconnect()  # closes the file sink (writes its footer) on success and failure
        if staged.staged.stat().st_size == 0:
            raise OSError(f"Rerun did not write the recording to {staged.staged}")
        out.commit()
    return dest
