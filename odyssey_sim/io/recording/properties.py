"""Recording properties: the run description stored under ``/__properties/<group>``.

``run`` holds every top-level scalar of ``traj.meta`` merged with the caller's ``properties``
(``controller``, ``vehicle``, ``scenario``, ``seed``, ...) plus ``odyssey_sim_version``,
``git_revision`` (when the package is a git checkout), ``n_samples``, ``t_start_s``,
``t_end_s``, ``arrow_scale_m_per_N`` and ``timeline``. Every top-level mapping (or dataclass)
becomes its own group with nested keys joined by ``.``; an array is stored flattened, with its
shape under ``<key>.shape`` when it has ``ndim > 1``; complex arrays as ``.real``/``.imag``.

Flattening is strict: each value becomes a bool, int64, float64 or string array, and values are
sent as ``pyarrow`` arrays, never Python values (see :func:`to_arrow`).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import subprocess
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr

import odyssey_sim
from odyssey_sim.closed_loop.trajectory import Trajectory

__all__ = ["flatten", "git_revision", "property_groups", "send_properties", "to_arrow"]

_PACKAGE_DIR = Path(odyssey_sim.__file__).resolve().parent


@functools.lru_cache(maxsize=8)
def git_revision(package_dir: str | Path = _PACKAGE_DIR) -> str | None:
    """``git rev-parse HEAD`` when ``package_dir`` (the installed package) sits directly in the
    top folder of a git checkout (a source or editable install), else None. Asked once per
    process and folder (a subprocess costs a few ms, a sweep records many runs)."""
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


def flatten(key: str, value: Any, out: dict[str, Any]) -> None:
    """Flatten ``value`` under ``key`` into AnyValues-compatible entries of ``out``."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = dataclasses.asdict(value)
    if isinstance(value, Mapping):
        for k, v in value.items():
            flatten(f"{key}.{k}" if key else str(k), v, out)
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
        _flatten_array(key, value, out)
    else:
        out[key] = str(value)


def _flatten_array(key: str, value: Any, out: dict[str, Any]) -> None:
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


def to_arrow(value: Any) -> pa.Array:
    """A flattened property value as a ``pyarrow`` array.

    Passing arrays (not Python values) to ``rr.AnyValues`` bypasses Rerun's process-global
    "first type wins" registry, in which a key logged once as ``int`` silently drops a later
    ``float`` or ``str`` value of the same key (e.g. across the runs of a sweep).
    """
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


def property_groups(
    traj: Trajectory,
    properties: Mapping[str, object] | None,
    *,
    application_id: str,
    arrow_scale: float,
    timeline: str,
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
            flatten("", value, flat)
            groups[str(key)] = flat
        else:
            flatten(str(key), value, run)
    run["odyssey_sim_version"] = odyssey_sim.__version__
    rev = git_revision()
    if rev is not None:
        run["git_revision"] = rev
    run["application_id"] = application_id
    run["n_samples"] = len(traj)
    run["t_start_s"] = float(traj.t[0])
    run["t_end_s"] = float(traj.t[-1])
    run["arrow_scale_m_per_N"] = arrow_scale
    run["timeline"] = timeline
    return {"run": run, **{k: v for k, v in groups.items() if v and k != "run"}}


def send_properties(rec: rr.RecordingStream, groups: Mapping[str, Mapping[str, Any]]) -> None:
    """Send every group as ``rr.AnyValues`` of arrow arrays."""
    for name, values in groups.items():
        rec.send_property(name, rr.AnyValues(**{k: to_arrow(v) for k, v in values.items()}))
