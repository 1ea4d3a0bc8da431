"""Acceptability of a run, judged against an ideal-actuator reference run.

The reference
-------------
:func:`ideal_reference` is the metrics dict of the direct continuous LQR (``direct-lqr``) on
the vehicle's ideal-wrench actuator — a body force of any direction, delivered through the
thrust lag alone, with no azimuth to turn — run on the *same* vehicle, scenario, duration and
seed (truth state: the best any controller could do with the vehicle's thrust limit). It is
cached per ``(vehicle, scenario, duration, seed)`` in the process (a vehicle given as a
:class:`~odyssey_sim.vehicles.spec.VehicleSpec` is keyed by its content, so a perturbed vehicle
of the same name is a different key). It is ``None`` when the direct LQR cannot be built for
the vehicle (it is designed in the vertical plane: a surface vessel such as ``csad`` has no
such design), when it does not hold every DOF the judged run holds, or when it diverges.

The verdict
-----------
:func:`verdict` (and its boolean :func:`acceptable`) of a run with metrics ``m`` and reference
metrics ``r``::

    acceptable  <=>  not m.diverged
                and  every held DOF has a settling time (m.settling_time_s[i] is not None:
                     it entered its band and stayed there for the dwell m.settle_dwell_s)
                and  E = m.thrust_effort_Ns / r.thrust_effort_Ns <= k    (when r exists)

with ``k = EFFORT_FACTOR = 2``. Why 2: a single azimuthing unit spinning at a constant rate
cannot deliver a mean force ``F`` with the impulse ``|F| T`` of the ideal actuator: with the
thrust modulated sinusoidally in the azimuth it spends ``4/pi = 1.27`` times that, and with
the paper's four piecewise-constant levels per turn (split-ZOH, ``n = 4``) ``sinc``-weighted
quarters give between ``pi/(2 sqrt 2) = 1.11`` (force along a quarter's centre) and
``pi/2 = 1.57`` times (force between two quarters). ``k`` is that geometric worst case rounded
up to the next integer, leaving room for the transient (which the steady argument does not
cover): an actuator that spends more than twice the ideal actuator's impulse on the same task
is spending as much again on itself. It is fixed by this argument, not by any run's result.
Where no reference exists the effort bound is not applied (``effort_checked`` is ``False``)
and the verdict is the settling rule alone.

The peak force ratio ``P = m.peak_thrust_N / r.peak_thrust_N`` is reported but is not a
criterion: both runs are capped by the same force limit (200 N for Odyssey IV), so the peak
ratio saturates near 1–1.6 and says little.

:func:`odyssey_sim.closed_loop.metrics.acceptable` (used by the sweeps and the Monte Carlo
study) is the settling part of this rule without the reference run.
"""

from __future__ import annotations

import hashlib
import math
import pickle
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from odyssey_sim.errors import InputError

__all__ = [
    "EFFORT_FACTOR",
    "REFERENCE_CONTROLLER",
    "Verdict",
    "acceptable",
    "clear_reference_cache",
    "ideal_reference",
    "judge",
    "verdict",
]

#: Effort bound ``k``: a run may spend at most k x the reference's thrust impulse (docstring).
EFFORT_FACTOR = 2.0
#: The ideal-actuator reference controller (registry name).
REFERENCE_CONTROLLER = "direct-lqr"

_CACHE: dict[tuple[Any, ...], dict[str, Any] | None] = {}
_LOCK = threading.Lock()


def _vehicle_key(vehicle: object) -> object:
    from odyssey_sim.vehicles.spec import VehicleSpec

    if isinstance(vehicle, str):
        return vehicle
    if isinstance(vehicle, VehicleSpec):
        digest = hashlib.sha256(pickle.dumps(vehicle, protocol=4)).hexdigest()
        return ("spec", vehicle.name, digest)
    raise InputError(f"vehicle must be a name or a VehicleSpec, got {vehicle!r}", "vehicle")


def clear_reference_cache() -> None:
    """Forget every cached reference run (tests; a changed plant in the same process)."""
    with _LOCK:
        _CACHE.clear()


def ideal_reference(
    vehicle: object = "odyssey4",
    scenario: str = "default",
    *,
    duration: float = 30.0,
    seed: int = 0,
    held: Sequence[str] | None = None,
) -> dict[str, Any] | None:
    """Metrics of the ideal-actuator reference run (module docstring), cached.

    Parameters
    ----------
    vehicle : str or VehicleSpec
        The vehicle (a registered name, ``module:function``, or a spec).
    scenario : str
        Scenario name (:mod:`odyssey_sim.closed_loop.scenarios`).
    duration : float
        Run length (s).
    seed : int
        Noise seed of the scenario.
    held : sequence of str, optional
        The DOFs the judged run holds; the reference is ``None`` unless it holds all of them.

    Returns
    -------
    dict or None
        The reference's metrics dict, or ``None`` when there is no usable reference.
    """
    if isinstance(duration, bool) or not isinstance(duration, (int, float)):
        raise InputError(f"duration must be a number of seconds, got {duration!r}", "duration")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise InputError(f"seed must be an int, got {seed!r}", "seed")
    key = (_vehicle_key(vehicle), str(scenario), float(duration), int(seed))
    with _LOCK:
        cached = key in _CACHE
        ref = _CACHE.get(key)
    if not cached:
        ref = _run_reference(vehicle, scenario, float(duration), int(seed))
        with _LOCK:
            _CACHE[key] = ref
    if ref is None:
        return None
    if held is not None and not set(held) <= set(ref["settling_time_s"]):
        return None
    return ref


def _run_reference(
    vehicle: object, scenario: str, duration: float, seed: int
) -> dict[str, Any] | None:
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    try:
        controller = make_controller(REFERENCE_CONTROLLER, vehicle=vehicle)
    except InputError:
        # no direct LQR for this vehicle (e.g. not stabilisable in its vertical-plane model)
        return None
    result = run_closed_loop(controller, scenario, duration=duration, seed=seed)
    metrics = result.metrics
    if metrics["diverged"] or not metrics["thrust_effort_Ns"]:
        return None
    return metrics


@dataclass(frozen=True)
class Verdict:
    """The judgement of one run (module docstring).

    Attributes
    ----------
    acceptable : bool
        The verdict.
    diverged : bool
        The run diverged.
    settled : dict
        Per held DOF: settled with the dwell (``settling_time_s`` not ``None``).
    effort_ratio : float or None
        ``E`` = run effort / reference effort; ``None`` without a reference.
    peak_ratio : float or None
        ``P`` = run peak force / reference peak force (reported, not a criterion).
    effort_factor : float
        The bound ``k`` used.
    effort_checked : bool
        Whether the effort bound was applied (a reference existed).
    reasons : tuple of str
        Why it is not acceptable (empty when it is).
    """

    acceptable: bool
    diverged: bool
    settled: dict[str, bool]
    effort_ratio: float | None
    peak_ratio: float | None
    effort_factor: float
    effort_checked: bool
    reasons: tuple[str, ...] = field(default=())

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict of the fields."""
        return {
            "acceptable": self.acceptable,
            "diverged": self.diverged,
            "settled": dict(self.settled),
            "effort_ratio": self.effort_ratio,
            "peak_ratio": self.peak_ratio,
            "effort_factor": self.effort_factor,
            "effort_checked": self.effort_checked,
            "reasons": list(self.reasons),
        }


def _ratio(num: object, den: object) -> float | None:
    if not isinstance(num, (int, float)) or not isinstance(den, (int, float)):
        return None
    if isinstance(num, bool) or isinstance(den, bool) or not den:
        return None
    out = float(num) / float(den)
    return out if math.isfinite(out) else None


def verdict(
    metrics: Mapping[str, Any],
    reference: Mapping[str, Any] | None = None,
    *,
    effort_factor: float = EFFORT_FACTOR,
) -> Verdict:
    """Judge one run's ``metrics`` against the ``reference`` metrics (module docstring).

    ``reference=None`` applies the settling rule alone (``effort_checked`` False).
    """
    if not isinstance(metrics, Mapping) or "settling_time_s" not in metrics:
        raise InputError("metrics must be a metrics mapping with 'settling_time_s'", "metrics")
    if isinstance(effort_factor, bool) or not isinstance(effort_factor, (int, float)):
        raise InputError(f"effort_factor must be a number, got {effort_factor!r}")
    if not (math.isfinite(effort_factor) and effort_factor > 0):
        raise InputError(f"effort_factor must be finite and > 0, got {effort_factor!r}")
    times = metrics["settling_time_s"]
    if not isinstance(times, Mapping) or not times:
        raise InputError("metrics 'settling_time_s' must be a non-empty mapping", "metrics")
    diverged = bool(metrics.get("diverged"))
    settled = {dof: (not diverged and ts is not None) for dof, ts in times.items()}
    reasons: list[str] = []
    if diverged:
        reasons.append("diverged")
    missing = [d for d, ok in settled.items() if not ok]
    if missing and not diverged:
        reasons.append("not settled within the run (with the dwell): " + ", ".join(missing))
    effort_ratio = peak_ratio = None
    checked = reference is not None
    if reference is not None:
        effort_ratio = _ratio(metrics.get("thrust_effort_Ns"), reference.get("thrust_effort_Ns"))
        peak_ratio = _ratio(metrics.get("peak_thrust_N"), reference.get("peak_thrust_N"))
        if effort_ratio is None:
            if not diverged:
                reasons.append("no finite effort ratio to the reference")
        elif effort_ratio > effort_factor:
            reasons.append(
                f"effort {effort_ratio:.3g} x the ideal-actuator reference's (> {effort_factor:g})"
            )
    return Verdict(
        acceptable=not reasons,
        diverged=diverged,
        settled=settled,
        effort_ratio=effort_ratio,
        peak_ratio=peak_ratio,
        effort_factor=float(effort_factor),
        effort_checked=checked,
        reasons=tuple(reasons),
    )


def acceptable(
    metrics: Mapping[str, Any],
    reference: Mapping[str, Any] | None = None,
    *,
    effort_factor: float = EFFORT_FACTOR,
) -> bool:
    """``verdict(metrics, reference, effort_factor=...).acceptable``."""
    return verdict(metrics, reference, effort_factor=effort_factor).acceptable


def judge(
    metrics: Mapping[str, Any],
    vehicle: object = "odyssey4",
    scenario: str = "default",
    *,
    seed: int = 0,
    effort_factor: float = EFFORT_FACTOR,
) -> Verdict:
    """:func:`verdict` of a run against :func:`ideal_reference` of its own vehicle, scenario,
    duration (``round(metrics["duration_s"], 6)``) and seed, for the DOFs it holds."""
    duration = metrics.get("duration_s")
    if isinstance(duration, bool) or not isinstance(duration, (int, float)):
        raise InputError("metrics must carry a numeric 'duration_s'", "metrics")
    held = list(metrics.get("settling_time_s") or ())
    ref = ideal_reference(
        vehicle, scenario, duration=round(float(duration), 6), seed=seed, held=held
    )
    return verdict(metrics, ref, effort_factor=effort_factor)
