"""The single-failure study: which controllers ride through which single actuator failure.

Dynamic-positioning practice's single-failure criterion: after any single failure the vessel
must still hold position. For one vehicle, every single failure — each thruster dead
(``THRUSTER:dead``), each azimuth unit stuck at its angle (``UNIT:stuck``) — happens at a fixed
time ``T_f`` after the controllers have settled, on the vehicle's study scenario
(:data:`VEHICLE_SCENARIOS`: a standing load, so that holding takes thrust), and each controller
runs told of it (``fault_aware``) and not told. The run lasts ``2 T_f``, so its metrics'
``holding_rms`` (:mod:`odyssey_sim.closed_loop.metrics`: the RMS over the run's last half) is
the post-failure holding RMS.

A cell *rides through* when the run does not diverge and every held DOF stays within the band
(:data:`BAND_POSITION_M`, :data:`BAND_ANGLE_RAD`) of the set-point at every sample after the
failure. A row ``none`` gives each controller's intact run on the same scenario.

Jobs run over the cores (:func:`odyssey_sim.studies.parallel.parallel_map`); each builds its
own controller and plant, so the parallel table equals the serial one.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from odyssey_sim.errors import InputError

__all__ = [
    "BAND_ANGLE_RAD",
    "BAND_POSITION_M",
    "CONTROLLERS",
    "VEHICLE_SCENARIOS",
    "failure_study",
    "format_table",
    "single_failures",
]

#: The study's scenario, its steady current (m/s, paper axes; ``None``: the scenario's) and the
#: failure time ``T_f`` (s) per vehicle: the ``current`` offset start in a 0.05 m/s surge current
#: for the Odyssey vehicles (the scenario's 0.10 m/s is more than the intact split-zoh holds on
#: odyssey4-twin; at 0.05 m/s both controllers hold it within 4 mm RMS), whose split-zoh settles
#: within ~21 s; ``surface-dp`` (its weak current) for csad, whose split-zoh settles within
#: ~34 s.
VEHICLE_SCENARIOS: dict[str, tuple[str, tuple[float, ...] | None, float]] = {
    "odyssey4": ("current", (0.05, 0.0), 30.0),
    "odyssey4-twin": ("current", (0.05, 0.0), 30.0),
    "csad": ("surface-dp", None, 60.0),
}
#: The controllers compared (both command the physical thrusters and can be told).
CONTROLLERS: tuple[str, ...] = ("split-zoh", "dp-allocation")
#: The holding band (m) of each held position after the failure.
BAND_POSITION_M = 0.10
#: The holding band (rad) of each held angle after the failure: 2 deg.
BAND_ANGLE_RAD = math.radians(2.0)
_ANGLES = ("phi", "theta", "psi")


def single_failures(vehicle: Any) -> list[str]:
    """Every single failure of ``vehicle`` as ``NAME:KIND`` (each thruster dead, then each
    unit stuck)."""
    return [f"{t.name}:dead" for t in vehicle.all_thrusters] + [
        f"{u.name}:stuck" for u in vehicle.azimuth_units
    ]


def _band(dof: str) -> float:
    return BAND_ANGLE_RAD if dof in _ANGLES else BAND_POSITION_M


def study_scenario(vehicle: str) -> Any:
    """The :class:`~odyssey_sim.closed_loop.scenarios.Scenario` of ``vehicle``'s study."""
    from odyssey_sim.closed_loop.scenarios import get_scenario

    name, current, _ = VEHICLE_SCENARIOS[vehicle]
    scenario = get_scenario(name)
    return scenario if current is None else scenario.replace(current=current)


def _job(job: tuple[str, str, str | None, bool, float]) -> dict[str, Any]:
    """One run: ``(vehicle, controller, failure NAME:KIND or None, told, T_f)``."""
    from odyssey_sim.closed_loop.faults import parse_fault
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    vehicle, name, failure, told, t_fault = job
    scenario = study_scenario(vehicle)
    controller = make_controller(name, vehicle=vehicle)
    faults = () if failure is None else (parse_fault(f"{failure}@{t_fault:g}"),)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # a failed redesign is noted below
        result = run_closed_loop(
            controller,
            scenario,
            duration=2.0 * t_fault,
            faults=faults,
            fault_aware=told and failure is not None,
        )
    m = result.metrics
    traj = result.trajectory
    after = traj.t >= traj.t[0] + t_fault
    peak = {}
    for dof in m["holding_rms"]:
        col = traj.pose[after, ("X", "Y", "Z", "phi", "theta", "psi").index(dof)]
        peak[dof] = float(np.max(np.abs(col))) if col.size and np.all(np.isfinite(col)) else None
    held = not result.diverged and all(p is not None and p <= _band(d) for d, p in peak.items())
    return {
        "controller": name,
        "failure": failure or "none",
        "told": bool(told),
        "rides_through": bool(held),
        "diverged": bool(result.diverged),
        "holding_rms": m["holding_rms"],
        "peak_after": peak,
        "notes": list(getattr(controller, "redesign_notes", [])),
    }


def failure_study(
    vehicle: str,
    *,
    workers: int | None = None,
    progress: bool = False,
    controllers: Sequence[str] = CONTROLLERS,
    failures: Sequence[str] | None = None,
) -> dict[str, Any]:
    """The single-failure table of ``vehicle`` (module docstring) as a JSON-ready dict:
    ``vehicle``, ``scenario``, ``fault_time_s``, ``duration_s``, ``band`` and ``cells`` (one per
    failure x controller x told, the ``none`` row once per controller)."""
    from odyssey_sim.studies.parallel import parallel_map
    from odyssey_sim.vehicles.catalog import get_vehicle

    if vehicle not in VEHICLE_SCENARIOS:
        raise InputError(
            f"vehicle must be one of {', '.join(VEHICLE_SCENARIOS)}, got {vehicle!r}", "vehicle"
        )
    spec = get_vehicle(vehicle)
    scenario = study_scenario(vehicle)
    t_fault = VEHICLE_SCENARIOS[vehicle][2]
    rows = single_failures(spec) if failures is None else list(failures)
    jobs: list[tuple[str, str, str | None, bool, float]] = []
    for name in controllers:
        jobs.append((vehicle, name, None, False, t_fault))
        for failure in rows:
            for told in (False, True):
                jobs.append((vehicle, name, failure, told, t_fault))
    cells = parallel_map(_job, jobs, workers=workers, label="failures", progress=progress)
    return {
        "vehicle": vehicle,
        "scenario": scenario.name,
        "current_m_s": list(scenario.current),
        "fault_time_s": t_fault,
        "duration_s": 2.0 * t_fault,
        "band": {"position_m": BAND_POSITION_M, "angle_rad": BAND_ANGLE_RAD},
        "controllers": list(controllers),
        "failures": ["none", *rows],
        "cells": cells,
    }


def _rms_text(cell: dict[str, Any]) -> str:
    parts = []
    for dof, v in cell["holding_rms"].items():
        if v is None:
            parts.append(f"{dof} -")
        elif dof in _ANGLES:
            parts.append(f"{dof} {math.degrees(v):.2g}°")
        else:
            parts.append(f"{dof} {v * 100:.2g}cm")
    return " ".join(parts)


def format_table(study: dict[str, Any]) -> str:
    """The study as a Markdown table: rows = failures, columns = controller x told/not told,
    a cell ``yes``/``NO`` (rides through) with the post-failure holding RMS."""
    cols = [(c, told) for c in study["controllers"] for told in (False, True)]
    index = {(c["failure"], c["controller"], c["told"]): c for c in study["cells"]}
    head = ["failure"] + [f"{c} {'told' if t else 'not told'}" for c, t in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    notes = []
    for failure in study["failures"]:
        row = [failure]
        for c, told in cols:
            cell = index.get((failure, c, told if failure != "none" else False))
            if cell is None:
                row.append("")
                continue
            mark = "yes" if cell["rides_through"] else ("DIVERGED" if cell["diverged"] else "NO")
            if cell["notes"]:
                mark += " (no redesign)"
                notes += cell["notes"]
            row.append(f"{mark}: {_rms_text(cell)}")
        lines.append("| " + " | ".join(row) + " |")
    band = study["band"]
    lines.append("")
    lines.append(
        f"{study['vehicle']} on {study['scenario']} (current "
        f"{', '.join(f'{c:g}' for c in study['current_m_s'])} m/s), "
        f"failure at {study['fault_time_s']:g} s, "
        f"run {study['duration_s']:g} s; rides through = no divergence and every held DOF "
        f"within {band['position_m']:g} m / {math.degrees(band['angle_rad']):g} deg of the "
        "set-point after the failure; RMS = holding_rms over the post-failure half."
    )
    lines += sorted(set(notes))
    return "\n".join(lines)
