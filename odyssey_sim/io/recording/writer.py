"""Write a run to a Rerun ``.rrd`` file atomically, or stream it block by block.

:class:`RecordingWriter` sends one run to any ``rr.RecordingStream`` (a file, a gRPC
connection, a served stream) in three steps: :meth:`~RecordingWriter.begin` (static scene and
series styles), :meth:`~RecordingWriter.rows` (every time-varying signal of a block of rows as
columns, with ``send_columns``: never a per-sample ``log`` loop) and
:meth:`~RecordingWriter.end` (set-points, CG trail, properties). :func:`save_recording` does
all three for a whole trajectory; :mod:`odyssey_sim.io.recording.live` calls ``rows`` as the
run goes. Both therefore send the same entities.

Atomic write: the file is written to a hidden staged file of
:class:`odyssey_sim.io.outputs.OutputSet` in the destination folder and renamed onto ``path``
only after the stream is flushed and closed; on any error the staged file is removed, so an
interrupted run never leaves a partial ``.rrd``. A destination that cannot be written raises
:class:`~odyssey_sim.errors.InputError` before any work (:func:`check_writable`). A path that
is already a staged file of a caller's output set (``run``, ``figures``) is written directly.

Isolation: Rerun writes the file from its own threads, and two of its failures cannot be
caught in this process: out of memory (e.g. under ``ulimit -v``) it *aborts* the process
(SIGABRT, observed in 4 of 5 ``run --rrd`` tries at ``ulimit -v 1500000``), and after a write
error (full disk, file size limit, folder removed) it only logs the error, and ``flush`` and
Rerun's own exit hook then wait forever. The file is therefore written by a forked child
process (:func:`_write_in_child`; Rerun supports fork) that this process supervises: it reads
the child's stderr, kills the child as soon as Rerun reports a write error, and turns the
child's end into one error — :class:`~odyssey_sim.errors.ResourceError` for a full disk, a file
size limit or an abort for want of memory, :class:`~odyssey_sim.io.outputs.OutputError` for
anything else — never a hang: the child also gives up when the file has not grown for
:data:`STALL_S` while a flush is pending. The child dies with its parent (``PR_SET_PDEATHSIG``)
and is killed by the interrupt watchdog.
"""

from __future__ import annotations

import base64
import ctypes
import errno
import os
import pickle
import re
import select
import signal
import sys
import time
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import rerun as rr

from odyssey_sim import interrupts
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.errors import InputError, ResourceError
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
        "control_force": (n, len(traj.control_names)),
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
    control_names : its control fins and propellers (``Trajectory.control_names``).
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
        control_names: tuple[str, ...] = (),
    ) -> None:
        self.rec = rec
        self.model = model
        self.layout = scene.scene_layout(model, unit_names, thruster_names)
        self.specs = series.series_specs(unit_names, thruster_names, held, control_names)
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
        str(traj.meta.get("vehicle", "vehicle")), traj.unit_names, traj.control_names
    )

    def write(file: Path) -> None:
        rec = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
        done = False
        try:
            writer = RecordingWriter(
                rec,
                model,
                tuple(traj.unit_names),
                tuple(traj.thruster_names),
                held,
                max_rate_hz,
                tuple(traj.control_names),
            )
            rec.save(file, default_blueprint=blueprint)
            writer.begin()
            writer.rows(traj)
            rate = "every sample" if max_rate_hz is None else float(max_rate_hz)
            groups["run"]["max_rate_hz"] = rate
            groups["run"]["n_samples_recorded"] = writer.samples_sent
            writer.end(traj.pos_mj, groups)
            _flush(rec, file)
            done = True
        finally:
            # closes the file sink (writes its footer); after a failure only in this process
            # (a child just exits: a disconnect after a write error can wait forever)
            if done or os.getpid() == parent:
                rec.disconnect()

    parent = os.getpid()

    owner = outputs.staged_file(path)
    if owner is not None:  # a caller's staged file: it renames or removes it
        _write_recording(write, dest, f"{owner.what} {owner.shown}")
        return dest
    with outputs.OutputSet() as out:
        staged = out.file(dest, "recording")
        _write_recording(write, staged.staged, f"recording {dest}")
        out.commit()
    return dest


#: Seconds without the file growing while a flush is pending before the writer gives up.
STALL_S = 30.0
#: Seconds without the file growing before this process kills a stuck writer child (it gives
#: up by itself after :data:`STALL_S` when the stall is in a flush).
PARENT_STALL_S = 120.0
#: How long one flush waits before the writer looks at the file again.
_FLUSH_STEP_S = 0.5
#: Rerun's log line for a failed write of its file sink (rerun-sdk 0.41), and its errno.
_SINK_ERROR = re.compile(rb"file_sink.*?Failed to write[^\n]*?(?:os error (\d+))?\)?\s*$", re.M)
_ENCODER_ERROR = re.compile(rb"encoder couldn't be finished[^\n]*?(?:os error (\d+))?\)?\s*$", re.M)


def _flush(rec: rr.RecordingStream, file: Path) -> None:
    """Flush ``rec`` to ``file``, giving up (:class:`OutputError`) when the file stops growing
    for :data:`STALL_S` (a write error Rerun only logged)."""
    last, since = -1, time.monotonic()
    while True:
        try:
            rec.flush(timeout_sec=_FLUSH_STEP_S)
            return
        except RuntimeError:  # "Flush timed out": see whether the file still grows
            pass
        try:
            size = os.stat(file).st_size
        except OSError as exc:
            raise outputs.OutputError(f"cannot write recording {file}: {exc.strerror}") from None
        if size != last:
            last, since = size, time.monotonic()
        elif time.monotonic() - since > STALL_S:
            raise outputs.OutputError(
                f"cannot write recording {file}: Rerun stopped writing it (no progress in "
                f"{STALL_S:g} s)"
            )


def _write_recording(write: Callable[[Path], None], file: Path, shown: str) -> None:
    """``write(file)`` in a supervised child process where ``fork`` exists, else (or when no
    pipe or process can be had: too few file descriptors, no memory to fork) here."""
    if not hasattr(os, "fork") or not _write_in_child(write, file, shown):
        write(file)
    _check_nonempty(file)


def _check_nonempty(file: Path) -> None:
    try:
        empty = os.stat(file).st_size == 0
    except OSError as exc:
        raise outputs.OutputError(f"cannot write recording {file}: {exc.strerror}") from None
    if empty:
        raise outputs.OutputError(f"Rerun did not write the recording to {file}")


def _die_with_parent() -> None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


#: Starts the child's report of its exception on its stderr (base64 of the pickle follows).
_REPORT = b"\n\x00odyssey-sim writer report\x00"


def _child(write: Callable[[Path], None], file: Path, err_w: int) -> None:
    code = 1
    try:
        try:
            for s in (signal.SIGINT, signal.SIGTERM):
                signal.signal(s, signal.SIG_DFL)
        except ValueError:  # forked from a thread other than the main one
            pass
        _die_with_parent()
        os.dup2(err_w, 2)
        os.close(err_w)
        try:
            # a batch Rerun cannot serialise (out of memory) raises instead of a warning and a
            # recording with a hole
            rr.set_strict_mode(True)
            write(file)
            code = 0
        except BaseException as exc:  # reported to the parent, which raises it
            try:
                payload = pickle.dumps(exc)
            except Exception:
                payload = pickle.dumps(RuntimeError(f"{type(exc).__name__}: {exc}"))
            os.write(2, _REPORT + base64.b64encode(payload[:60000]) + b"\n")
    finally:
        os._exit(code)


def _read_some(fd: int, into: bytearray, limit: int = 1 << 18) -> bool:
    """Read what ``fd`` has into ``into`` (keeping the last ``limit`` bytes); False at EOF."""
    try:
        chunk = os.read(fd, 65536)
    except BlockingIOError:
        return True
    except OSError:
        return False
    if not chunk:
        return False
    into.extend(chunk)
    del into[:-limit]
    return True


def _sink_failure(text: bytes, shown: str) -> Exception | None:
    """The error Rerun's log reports for a failed write of the file, if any."""
    m = _SINK_ERROR.search(text) or _ENCODER_ERROR.search(text)
    if m is None:
        return None
    if m.group(1):
        failure = _os_error_text(f"os error {int(m.group(1))}", shown)
        if failure is not None:
            return failure
    doing = f"cannot write {shown}"
    line = text[m.start() : m.end()].decode("utf-8", "replace").strip()
    return outputs.OutputError(f"{doing}: {line[-200:]}")


def _write_in_child(write: Callable[[Path], None], file: Path, shown: str) -> bool:
    """Run ``write(file)`` in a forked child and wait for it, bounded (module docstring).
    False when no child could be started (too few file descriptors, no memory to fork)."""
    try:
        err_r, err_w = os.pipe()
    except OSError:
        return False
    pid = None
    try:
        os.set_blocking(err_r, False)
        sys.stdout.flush()
        sys.stderr.flush()
        with interrupts.deferred():  # the child is recorded for the watchdog, or not started
            try:
                pid = os.fork()
            except OSError:
                return False
            if pid == 0:
                os.close(err_r)
                _child(write, file, err_w)
            outputs.track_child(pid)
        os.close(err_w)
        err_w = -1
        log = bytearray()
        status, failure, open_ = None, None, True
        size, grown = -1, time.monotonic()
        while status is None:
            if open_:
                select.select([err_r], [], [], 0.05)
                open_ = _read_some(err_r, log)
            else:
                time.sleep(0.05)
            if failure is None:
                failure = _sink_failure(bytes(log), shown)
                if failure is not None:  # Rerun would now wait forever
                    os.kill(pid, signal.SIGKILL)
            done, st = os.waitpid(pid, os.WNOHANG)
            if done:
                status = st
            elif failure is None:  # bounded: a child whose file stopped growing is stuck
                try:
                    now = os.stat(file).st_size
                except OSError:
                    now = size
                if now != size:
                    size, grown = now, time.monotonic()
                elif time.monotonic() - grown > PARENT_STALL_S:
                    failure = outputs.OutputError(
                        f"cannot write {shown}: the recording writer made no progress in "
                        f"{PARENT_STALL_S:g} s; nothing written"
                    )
                    os.kill(pid, signal.SIGKILL)
        while open_:
            open_ = _read_some(err_r, log)
        outputs.untrack_child(pid)
        pid = None
        text, _, report = bytes(log).partition(_REPORT)
        if failure is None:
            failure = _sink_failure(text, shown)
        if failure is not None:
            raise failure
        if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0:
            if text:
                os.write(2, text)  # Rerun's warnings, as an in-process write shows them
            return True
        if report:
            raise _reported(report, shown)
        raise _crash(status, text, shown)
    finally:
        if pid is not None:  # interrupted: the child must not outlive the staged file
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except OSError:
                pass
            outputs.untrack_child(pid)
        for fd in (err_r, err_w):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass


def _reported(payload: bytes, shown: str) -> BaseException:
    try:
        # the report's own line: Rerun's threads may still log after it
        exc = pickle.loads(base64.b64decode(payload.lstrip().split(b"\n", 1)[0]))
    except Exception as exc:  # e.g. an exception class whose module cannot be imported here
        return outputs.OutputError(
            f"cannot write {shown}: the writer failed and its report is unreadable "
            f"({type(exc).__name__}: {exc})"[:300]
        )
    if isinstance(exc, (MemoryError, OSError)):
        res = outputs.resource_error(exc, f"cannot write {shown}")
        if res is not None:
            return res
    if isinstance(exc, OSError):
        return outputs.OutputError(f"cannot write {shown}: {exc.strerror or exc}")
    if isinstance(exc, RuntimeError) and not isinstance(exc, outputs.OutputError):
        # Rerun's own I/O errors ("Failed to create file: ... (os error 2)")
        failure = _os_error_text(str(exc), shown)
        if failure is not None:
            return failure
    return exc


def _os_error_text(text: str, shown: str) -> Exception | None:
    m = re.search(r"os error (\d+)", text)
    if m is None:
        return None
    num = int(m.group(1))
    doing = f"cannot write {shown}"
    res = outputs.resource_error(OSError(num, os.strerror(num)), doing)
    if res is not None:
        return res
    if num == errno.ENOENT:
        return outputs.OutputError(
            f"{doing}: its folder was removed during the run; nothing written"
        )
    return outputs.OutputError(f"{doing}: {os.strerror(num)}")


def _crash(status: int, log: bytes, shown: str) -> Exception:
    doing = f"cannot write {shown}"
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        if b"memory allocation of" in log or sig == signal.SIGKILL:
            return ResourceError(f"{doing}: out of memory (Rerun aborted)")
        return outputs.OutputError(
            f"{doing}: the recording writer died of {signal.Signals(sig).name}"
        )
    return outputs.OutputError(f"{doing}: the recording writer exited with status {status}")
