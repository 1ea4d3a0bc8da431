"""The paper's time-scale claim measured: allocation vs split-ZOH as the azimuth drive slows.

The paper's introduction says the usual separation — a vessel controller producing a body
wrench, then a quasi-static thrust allocation — needs the thruster loop to be faster than the
vessel loop by "at least three to five". This study rebuilds a vehicle with every azimuth
unit's rate limit scaled by ``f`` (``dataclasses.replace`` on the spec; nothing else changes)
and runs, at each ``f``, ``dp-allocation`` and ``split-zoh`` on tasks whose demanded force must
*turn*:

* ``rotating-disturbance`` (:mod:`odyssey_sim.closed_loop.scenarios`): a force of 10 % of the
  azimuth units' thrust turning at ``ω_d = 0.75 rad/s`` in the vehicle's plane (X–Z, or X–Y
  for ``csad``), at ``n_phases`` start phases ``2πk/n`` (the seeds of the spread);
* set-point changes of 0.3 m in ``n_directions`` directions of the same plane
  (:func:`~odyssey_sim.closed_loop.scenarios.direction_offsets`; 60 s in the X–Y plane).

Bandwidth ratio, under several normalisations
---------------------------------------------
.. math::

    ρ_{name} = \\frac{ω_{th}}{ω_{name}}, \\qquad ω_{th} = \\frac{\\min_j \\dot α_{max,j}}{π/2}

``ω_th`` (rad/s) is the inverse of the time the slowest unit needs for a quarter turn at its
rate limit. The vessel-loop rate ``ω_name`` (:data:`NORMALISATIONS`):

``fastest-pole``
    ``max_i |λ_i|`` of the ``dp-allocation`` vessel LQR (the ``ratio`` of every row, and the
    ``crossover`` key, as before);
``slowest-pole``
    ``min_i |λ_i|`` of the same LQR (4.8x smaller on Odyssey IV: ρ 4.8x larger);
``demand-rotation``
    not a bandwidth ratio but the rate the demand turns at: ``ρ = min_j \\dot α_{max,j} / ω_d``
    (rate limit over the disturbance's turning rate).

The vessel loop does not depend on ``f``, so every ``ρ`` is proportional to ``f``.

Verdict
-------
The reference of a vehicle and scenario is :func:`odyssey_sim.closed_loop.verdict.ideal_reference`
(direct LQR on the ideal wrench, the same scenario); a vehicle without one (``csad``: no
vertical-plane direct LQR) is judged against ``dp-allocation`` at the sweep's largest ``f``
(the ``reference`` field says which). A set-point run is acceptable by
:func:`odyssey_sim.closed_loop.verdict.verdict` (no divergence, every held DOF settled with the
dwell, effort ``<= k`` x the reference's, ``k = EFFORT_FACTOR = 2``). A rotating-disturbance run
never settles (the disturbance never stops, not even for the reference), so it is acceptable
when it does not diverge, its effort is ``<= k`` x the reference's and its holding error
``e = Σ_i IAE_i / floor_i`` (the integral of ``|x_i|`` over the run of each held DOF, over the
settling band's floor: 1 cm, 0.1°) is ``<= k`` x the reference's — the same ``k``, fixed before
any run. The holding RMS over the last half is reported beside it.

A point ``(f, seed)`` is acceptable when every set-point run and the rotating run of that
seed's phase are. The crossover of a controller (per normalisation, per seed) is the smallest
swept ρ from which every larger swept ρ is acceptable (``None`` if the largest is not); the
study reports each seed's, their min / median / max, and the crossover over every seed at once.

``split-zoh`` spins each unit at ``2π/Δt``, which must fit under the rate limit: at each ``f``
it uses its default cycle (:func:`odyssey_sim.controllers.split_zoh.default_cycle`).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from odyssey_sim.closed_loop.metrics import SettlingBand
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import (
    ROTATING_RATE,
    Scenario,
    direction_offsets,
    get_scenario,
    vehicle_plane,
)
from odyssey_sim.closed_loop.verdict import EFFORT_FACTOR, ideal_reference, verdict
from odyssey_sim.errors import InputError
from odyssey_sim.studies.parallel import parallel_map
from odyssey_sim.validation import real_number
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.spec import VehicleSpec

#: Vehicles of the study (the single-unit Odyssey IV, its twin, the six-unit CSAD).
VEHICLES: tuple[str, ...] = ("odyssey4", "odyssey4-twin", "csad")
#: Default rate-limit factors ``f`` (the nominal drive is ``f = 1``).
DEFAULT_FACTORS: tuple[float, ...] = (0.05, 0.07, 0.1, 0.2, 0.5, 1.0, 5.0)
#: Default number of rotating-disturbance start phases (the seeds of the spread).
DEFAULT_PHASES = 3
#: Default number of set-point directions.
DEFAULT_DIRECTIONS = 4
#: Set-point distance (m) and run length in the X-Y plane (s; X-Z runs keep their 30 s).
OFFSET_M = 0.3
XY_OFFSET_DURATION_S = 60.0
CONTROLLERS: tuple[str, ...] = ("dp-allocation", "split-zoh")
#: Names of the ρ normalisations (module docstring).
NORMALISATIONS: dict[str, str] = {
    "fastest-pole": "quarter-turn rate / fastest closed-loop pole of the dp-allocation vessel LQR",
    "slowest-pole": "quarter-turn rate / slowest closed-loop pole of the dp-allocation vessel LQR",
    "demand-rotation": "rate limit / turning rate of the rotating disturbance (rad/s over rad/s)",
}
#: Most rate-limit factors a study accepts.
MAX_FACTORS = 50
_BAND = SettlingBand()


def slowed(vehicle: VehicleSpec | str, factor: float) -> VehicleSpec:
    """``vehicle`` with every azimuth unit's rate limit multiplied by ``factor`` (> 0)."""
    spec = get_vehicle(vehicle)
    f = real_number(factor, "factor", low=0.0, low_open=True, high=1e3)
    units = tuple(dataclasses.replace(u, rate_limit=u.rate_limit * f) for u in spec.azimuth_units)
    return dataclasses.replace(spec, azimuth_units=units)


def vessel_rates(vehicle: VehicleSpec | str) -> dict[str, float]:
    """The vessel-loop rate of each normalisation (rad/s; module docstring)."""
    from odyssey_sim.registry import make_controller

    dp = make_controller("dp-allocation", vehicle=get_vehicle(vehicle))
    poles = [abs(complex(p)) for p in dp.lqr.poles]
    return {
        "fastest-pole": max(poles),
        "slowest-pole": min(poles),
        "demand-rotation": ROTATING_RATE,
    }


def ratios(vehicle: VehicleSpec, rates: dict[str, float]) -> dict[str, float]:
    """ρ of ``vehicle`` (its own rate limits) under each normalisation."""
    w_max = min(u.rate_limit for u in vehicle.azimuth_units)
    w_th = w_max / (0.5 * math.pi)
    return {
        name: (w_max if name == "demand-rotation" else w_th) / rate for name, rate in rates.items()
    }


def bandwidth_ratio(vehicle: VehicleSpec) -> tuple[float, float, float]:
    """``(ρ, ω_th, ω_v)`` of ``vehicle`` under ``fastest-pole`` (rad/s)."""
    w_v = vessel_rates(vehicle)["fastest-pole"]
    w_th = min(u.rate_limit for u in vehicle.azimuth_units) / (0.5 * math.pi)
    return w_th / w_v, w_th, w_v


def study_scenarios(
    vehicle: str, n_phases: int = DEFAULT_PHASES, n_directions: int = DEFAULT_DIRECTIONS
) -> tuple[list[Scenario], list[Scenario]]:
    """``(rotating, set-point)`` scenarios of a vehicle: the rotating disturbance at
    ``n_phases`` start phases ``2πk/n`` and ``n_directions`` set-point changes in its plane."""
    plane = vehicle_plane(get_vehicle(vehicle))
    base = get_scenario("rotating-disturbance")
    rotating = [
        base.replace(
            name=f"rotating-disturbance-phase{k}", disturbance_phase_rad=2 * math.pi * k / n_phases
        )
        for k in range(n_phases)
    ]
    offsets = list(direction_offsets(plane, n_directions, OFFSET_M))
    if plane == "XY":
        offsets = [s.replace(duration_s=XY_OFFSET_DURATION_S) for s in offsets]
    return rotating, offsets


@dataclass(frozen=True)
class Job:
    """One closed loop of the study (``controller`` None: the ideal-actuator reference)."""

    vehicle: str
    factor: float
    controller: str | None
    scenario: Scenario
    duration: float | None


def run_job(job: Job) -> dict[str, Any] | None:
    """The metrics of one run (top level: picklable for the worker processes)."""
    if job.controller is None:
        duration = job.scenario.duration_s if job.duration is None else job.duration
        return ideal_reference(job.vehicle, job.scenario, duration=float(duration))
    from odyssey_sim.registry import make_controller

    spec = slowed(job.vehicle, job.factor)
    controller = make_controller(job.controller, vehicle=spec)
    result = run_closed_loop(controller, job.scenario, duration=job.duration)
    out = dict(result.metrics)
    out["cycle_s"] = controller.cycle_s
    return out


def check_factors(factors: Sequence[float]) -> tuple[float, ...]:
    """Distinct rate-limit factors in (0, 1000], sorted ascending."""
    values = tuple(
        sorted(real_number(f, "factors", low=0.0, low_open=True, high=1e3) for f in factors)
    )
    if not values or len(values) > MAX_FACTORS or len(set(values)) != len(values):
        raise InputError(
            f"factors must be 1 to {MAX_FACTORS} distinct numbers in (0, 1000], got "
            f"{list(factors)!r}",
            "factors",
        )
    return values


def check_count(value: object, name: str, high: int) -> int:
    """An integer in [1, high]."""
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= high:
        raise InputError(f"{name} must be an integer in [1, {high}], got {value!r}", name)
    return value


def holding_error(metrics: dict[str, Any]) -> float | None:
    """``Σ_i iae_i / floor_i`` over the held DOFs (None when any is missing)."""
    rms = metrics.get("iae") or {}
    if not rms or any(v is None for v in rms.values()):
        return None
    return float(sum(float(v) / _BAND.floor(k) for k, v in rms.items()))


def judge_rotating(metrics: dict[str, Any], ref: dict[str, Any] | None) -> dict[str, Any]:
    """The rotating-disturbance rule (module docstring): effort and holding error ratios."""
    e, e_ref = holding_error(metrics), None if ref is None else holding_error(ref)
    effort = metrics["thrust_effort_Ns"]
    effort_ref = None if ref is None else ref["thrust_effort_Ns"]
    effort_ratio = effort / effort_ref if effort_ref else None
    error_ratio = e / e_ref if e is not None and e_ref else None
    reasons = []
    if metrics["diverged"]:
        reasons.append("diverged")
    if effort_ratio is None or effort_ratio > EFFORT_FACTOR:
        reasons.append(f"effort ratio {effort_ratio} > {EFFORT_FACTOR:g}")
    if error_ratio is None or error_ratio > EFFORT_FACTOR:
        reasons.append(f"holding-error ratio {error_ratio} > {EFFORT_FACTOR:g}")
    return {
        "acceptable": not reasons,
        "effort_ratio": effort_ratio,
        "error_ratio": error_ratio,
        "reasons": reasons,
    }


def timescale_study(
    vehicles: Sequence[str] = VEHICLES,
    factors: Sequence[float] = DEFAULT_FACTORS,
    *,
    n_phases: int = DEFAULT_PHASES,
    n_directions: int = DEFAULT_DIRECTIONS,
    duration: float | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run the sweep; a JSON-ready ``{"rows", "crossover", "normalisations", "settings"}``.

    Each row (one per vehicle, factor and controller): ``vehicle``, ``factor``,
    ``rate_limit_rad_s`` (slowest unit), ``ratio`` (ρ ``fastest-pole``), ``ratios`` (ρ per
    normalisation), ``thruster_bandwidth_rad_s``, ``vessel_bandwidth_rad_s`` (fastest pole),
    ``controller``, ``cycle_s``, ``reference`` (what the runs were judged against),
    ``acceptable`` (at every seed), ``acceptable_by_seed``, ``rotating`` (per seed: effort
    ratio, holding-error ratio, acceptable, reasons, effort), ``setpoints`` (per direction:
    acceptable, effort ratio, settling times, reasons), ``effort_ratio_max`` and
    ``error_ratio_max`` (worst over the seeds), ``thrust_effort_Ns`` (summed over every run),
    ``diverged``. ``crossover`` is ``{vehicle: {controller: ρ*}}`` under ``fastest-pole`` over
    every seed; ``normalisations[name]`` holds ``description``, ``vessel_rate_rad_s`` per vehicle
    and ``crossover[vehicle][controller]`` = ``{"all_seeds", "per_seed", "min", "median",
    "max"}``. ``duration`` overrides every scenario's run length.
    """
    names = list(vehicles)
    for name in names:
        if name not in VEHICLES:
            raise InputError(
                f"the time-scale study covers {', '.join(VEHICLES)}; got {name!r}", "vehicles"
            )
    values = check_factors(factors)
    n_phases = check_count(n_phases, "phases", 36)
    n_directions = check_count(n_directions, "directions", 36)
    if duration is not None:
        duration = real_number(duration, "duration", low=0.0, low_open=True, high=1e5)
    jobs: list[Job] = []
    rates: dict[str, dict[str, float]] = {}
    plan: dict[str, tuple[list[Scenario], list[Scenario]]] = {}
    for name in names:
        rates[name] = vessel_rates(name)
        plan[name] = study_scenarios(name, n_phases, n_directions)
        for sc in plan[name][0] + plan[name][1]:
            jobs.append(Job(name, 1.0, None, sc, duration))
            for f in values:
                for ctrl in CONTROLLERS:
                    jobs.append(Job(name, f, ctrl, sc, duration))
    results = parallel_map(run_job, jobs, workers=workers, label="timescale", progress=progress)
    by_key = {
        (j.vehicle, j.factor if j.controller else None, j.controller, j.scenario.name): m
        for j, m in zip(jobs, results, strict=True)
    }
    rows = []
    f_ref = values[-1]
    for name in names:
        rotating, offsets = plan[name]

        def reference(sc: Scenario, name: str = name) -> tuple[dict[str, Any] | None, str]:
            ideal = by_key[name, None, None, sc.name]
            if ideal is not None:
                return ideal, "ideal actuator (direct-lqr on the ideal wrench)"
            return by_key[name, f_ref, "dp-allocation", sc.name], f"dp-allocation at f = {f_ref:g}"

        for f in values:
            spec = slowed(name, f)
            rho = ratios(spec, rates[name])
            for ctrl in CONTROLLERS:
                rot_out, set_out, labels = [], {}, set()
                effort_total, diverged, cycle = 0.0, False, None
                for sc in offsets:
                    m = by_key[name, f, ctrl, sc.name]
                    ref, label = reference(sc)
                    labels.add(label)
                    v = verdict(m, ref)
                    set_out[sc.name] = {
                        "acceptable": v.acceptable,
                        "effort_ratio": v.effort_ratio,
                        "settling_time_s": m["settling_time_s"],
                        "reasons": list(v.reasons),
                    }
                    effort_total += m["thrust_effort_Ns"]
                    diverged |= bool(m["diverged"])
                    cycle = m["cycle_s"]
                for sc in rotating:
                    m = by_key[name, f, ctrl, sc.name]
                    ref, label = reference(sc)
                    labels.add(label)
                    judged = judge_rotating(m, ref)
                    judged["thrust_effort_Ns"] = m["thrust_effort_Ns"]
                    judged["holding_rms"] = m["holding_rms"]
                    judged["iae"] = m["iae"]
                    rot_out.append(judged)
                    effort_total += m["thrust_effort_Ns"]
                    diverged |= bool(m["diverged"])
                setpoints_ok = all(s["acceptable"] for s in set_out.values())
                by_seed = [setpoints_ok and r["acceptable"] for r in rot_out]
                rows.append(
                    {
                        "vehicle": name,
                        "factor": f,
                        "rate_limit_rad_s": min(u.rate_limit for u in spec.azimuth_units),
                        "ratio": rho["fastest-pole"],
                        "ratios": rho,
                        "thruster_bandwidth_rad_s": min(u.rate_limit for u in spec.azimuth_units)
                        / (0.5 * math.pi),
                        "vessel_bandwidth_rad_s": rates[name]["fastest-pole"],
                        "controller": ctrl,
                        "cycle_s": cycle,
                        "reference": sorted(labels),
                        "acceptable": all(by_seed),
                        "acceptable_by_seed": by_seed,
                        "rotating": rot_out,
                        "setpoints": set_out,
                        "effort_ratio_max": _worst(r["effort_ratio"] for r in rot_out),
                        "error_ratio_max": _worst(r["error_ratio"] for r in rot_out),
                        "thrust_effort_Ns": effort_total,
                        "diverged": diverged,
                    }
                )
    norms = {
        key: {
            "description": text,
            "vessel_rate_rad_s": {n: rates[n][key] for n in names},
            "crossover": crossover_spread(rows, key, n_phases),
        }
        for key, text in NORMALISATIONS.items()
    }
    return {
        "rows": rows,
        "crossover": crossovers(rows),
        "normalisations": norms,
        "settings": {
            "factors": list(values),
            "phases": n_phases,
            "directions": n_directions,
            "effort_factor": EFFORT_FACTOR,
            "duration_s": duration,
        },
    }


def _worst(values: Any) -> float | None:
    vals = list(values)
    if not vals or any(v is None for v in vals):
        return None
    return max(vals)


def _tail_start(points: list[tuple[float, bool]]) -> float | None:
    """The smallest ρ from which every larger one is acceptable (None if the largest is not)."""
    best: float | None = None
    for rho, ok in sorted(points, reverse=True):
        if not ok:
            break
        best = rho
    return best


def crossovers(
    rows: Sequence[dict[str, Any]], normalisation: str | None = None
) -> dict[str, dict[str, float | None]]:
    """``{vehicle: {controller: ρ*}}``: the smallest swept ρ (``row["ratio"]``, or
    ``row["ratios"][normalisation]``) from which every larger swept ρ is acceptable, ``None``
    when the largest is not (module docstring)."""
    out: dict[str, dict[str, float | None]] = {}
    for vehicle in dict.fromkeys(r["vehicle"] for r in rows):
        out[vehicle] = {}
        for ctrl in dict.fromkeys(r["controller"] for r in rows):
            mine = [r for r in rows if r["vehicle"] == vehicle and r["controller"] == ctrl]
            out[vehicle][ctrl] = _tail_start(
                [
                    (r["ratio"] if normalisation is None else r["ratios"][normalisation],
                     r["acceptable"])
                    for r in mine
                ]
            )  # fmt: skip
    return out


def crossover_spread(
    rows: Sequence[dict[str, Any]], normalisation: str, n_seeds: int
) -> dict[str, dict[str, dict[str, Any]]]:
    """Per vehicle and controller: the crossover under ``normalisation`` over every seed at
    once (``all_seeds``), per seed (``per_seed``; a seed is a rotating-disturbance phase), and
    the min / median / max of the per-seed values (``None`` when a seed has none)."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for vehicle in dict.fromkeys(r["vehicle"] for r in rows):
        out[vehicle] = {}
        for ctrl in dict.fromkeys(r["controller"] for r in rows):
            mine = [r for r in rows if r["vehicle"] == vehicle and r["controller"] == ctrl]
            per_seed = [
                _tail_start(
                    [(r["ratios"][normalisation], r["acceptable_by_seed"][s]) for r in mine]
                )
                for s in range(n_seeds)
            ]
            known = None if any(v is None for v in per_seed) else per_seed
            out[vehicle][ctrl] = {
                "all_seeds": _tail_start(
                    [(r["ratios"][normalisation], r["acceptable"]) for r in mine]
                ),
                "per_seed": per_seed,
                "min": None if known is None else min(known),
                "median": None if known is None else statistics.median(known),
                "max": None if known is None else max(known),
            }
    return out


def format_table(study: dict[str, Any]) -> str:
    """A plain-text table of the rows and the crossovers under every normalisation."""

    def num(v: float | None) -> str:
        return "-" if v is None else f"{v:.3g}"

    keys = list(study["normalisations"])
    head = (
        f"{'vehicle':14} {'f':>5} "
        + " ".join(f"{k[:12]:>12}" for k in keys)
        + f" {'controller':14} {'cycle':>5} {'ok':>3} {'seeds ok':8} {'E/Eref':>7} "
        f"{'e/eref':>7} {'setpoints ok':12}"
    )
    lines = [head]
    for r in study["rows"]:
        seeds = "".join("y" if ok else "n" for ok in r["acceptable_by_seed"])
        sp = sum(s["acceptable"] for s in r["setpoints"].values())
        lines.append(
            f"{r['vehicle']:14} {r['factor']:5.3g} "
            + " ".join(f"{r['ratios'][k]:12.3g}" for k in keys)
            + f" {r['controller']:14} {num(r['cycle_s']):>5} "
            f"{'yes' if r['acceptable'] else 'no':>3} {seeds:8} {num(r['effort_ratio_max']):>7} "
            f"{num(r['error_ratio_max']):>7} {sp}/{len(r['setpoints'])}"
        )
    for key, norm in study["normalisations"].items():
        for vehicle, by_ctrl in norm["crossover"].items():
            for ctrl, c in by_ctrl.items():
                lines.append(
                    f"crossover [{key}] {vehicle} {ctrl}: rho* = "
                    f"{'none' if c['all_seeds'] is None else format(c['all_seeds'], '.3g')} "
                    f"(per seed {' '.join(num(v) for v in c['per_seed'])})"
                )
    return "\n".join(lines)


__all__ = [
    "CONTROLLERS",
    "DEFAULT_FACTORS",
    "NORMALISATIONS",
    "VEHICLES",
    "bandwidth_ratio",
    "crossover_spread",
    "crossovers",
    "format_table",
    "judge_rotating",
    "ratios",
    "slowed",
    "study_scenarios",
    "timescale_study",
    "vessel_rates",
]
