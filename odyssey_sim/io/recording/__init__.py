"""Rerun recordings of a run: 3-D scene, time series, layout and properties, for any vehicle.

A run is written to one ``.rrd`` file (:func:`save_recording`; view it with ``rerun PATH``) or
streamed live to a Rerun viewer or server while it runs (:mod:`odyssey_sim.io.recording.live`).
Both send the same entities, blueprint and properties, generated from the compiled MuJoCo
model and the trajectory's actuator names — nothing here is specific to one vehicle.

Modules, one responsibility each:

* :mod:`~odyssey_sim.io.recording.scene` — geometry archetypes, hull and unit poses, one force
  arrow per thruster (and the ideal wrench), FLU view coordinates;
* :mod:`~odyssey_sim.io.recording.series` — the time-series columns, running metrics,
  sampling (max rate; held signals at change points, step-after) and the blueprint;
* :mod:`~odyssey_sim.io.recording.properties` — property groups (strict flattening) and the
  git revision;
* :mod:`~odyssey_sim.io.recording.writer` — :class:`RecordingWriter` and the atomic
  :func:`save_recording` (through :mod:`odyssey_sim.io.outputs`);
* :mod:`~odyssey_sim.io.recording.live` — :class:`LiveStream`, the runner's observer that
  streams rows as they are simulated (``--connect`` / ``--serve``).
"""

from odyssey_sim.io.recording import _preflight  # noqa: F401  (first: before Rerun loads)
from odyssey_sim.io.recording.properties import git_revision
from odyssey_sim.io.recording.scene import ARROW_SCALE, scene_layout
from odyssey_sim.io.recording.series import (
    DEFAULT_MAX_RATE_HZ,
    TIMELINE,
    Series,
    change_indices,
    recording_blueprint,
    running_metrics,
    sample_indices,
    series_specs,
    series_values,
    time_ns,
)
from odyssey_sim.io.recording.writer import (
    RecordingWriter,
    check_trajectory,
    check_writable,
    save_recording,
)

__all__ = [
    "ARROW_SCALE",
    "DEFAULT_MAX_RATE_HZ",
    "TIMELINE",
    "RecordingWriter",
    "Series",
    "change_indices",
    "check_trajectory",
    "check_writable",
    "git_revision",
    "recording_blueprint",
    "running_metrics",
    "sample_indices",
    "save_recording",
    "scene_layout",
    "series_specs",
    "series_values",
    "time_ns",
]
