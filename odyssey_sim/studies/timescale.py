"""The paper's time-scale claim measured: allocation vs split-ZOH as the azimuth drive slows.

The paper's introduction says the usual separation — a vessel controller producing a body
wrench, then a quasi-static thrust allocation — needs the thruster loop to be faster than the
vessel loop by "at least three to five". This study rebuilds a vehicle with every azimuth
unit's rate limit scaled by ``f`` (``dataclasses.replace`` on the spec; nothing else changes)
and runs, at each ``f``, ``dp-allocation`` and ``split-zoh`` on the vehicle's scenarios.

Bandwidth ratio
---------------
.. math::

    ρ = \\frac{ω_{th}}{ω_v}, \\qquad ω_{th} = \\frac{\\min_j \\dot α_{max,j}}{π/2}, \\qquad
    ω_v = \\max_i |λ_i(A - B U K)|

``ω_th`` (rad/s) is the inverse of the time the slowest unit needs for a quarter turn at its
rate limit (a quarter turn moves a thrust from one body axis to the next), ``ω_v`` (rad/s) the
fastest closed-loop pole of the ``dp-allocation`` vessel LQR on the same vehicle
(:func:`rate_ratio`). The vessel loop does not depend on ``f``, so
``ρ`` is proportional to ``f``.

``split-zoh`` spins each unit at ``2π/Δt``, which must fit under the rate limit: at each ``f``
it uses its default cycle (:func:`odyssey_sim.controllers.split_zoh.default_cycle`, the
paper's 1 s or the shortest multiple of 0.5 s spinning at most 80 % of the limit).

Scored per run (:func:`odyssey_sim.closed_loop.metrics.compute_metrics`): settling time of every
held DOF, ``holding_rms`` (RMS over the last half) in the current scenario and in the noise
scenario, ``thrust_effort_Ns`` and ``azimuth_travel_rad``. A point is *acceptable* when the
current run does not diverge and every held DOF settles
(:func:`~odyssey_sim.closed_loop.metrics.acceptable`). The crossover of a controller is the
smallest ``ρ`` of the sweep from which every larger ``ρ`` is acceptable (``None`` if the largest
is not).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from odyssey_sim.closed_loop.metrics import acceptable
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.errors import InputError
from odyssey_sim.studies.parallel import parallel_map
from odyssey_sim.validation import real_number
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.spec import VehicleSpec

#: Vehicles of the study, with (current scenario, noise scenario).
VEHICLE_SCENARIOS: dict[str, tuple[str, str]] = {
    "csad": ("surface-dp", "surface-dp-noisy"),
    "odyssey4-twin": ("current", "noisy"),
}
#: Default rate-limit factors ``f`` (the nominal drive is ``f = 1``).
DEFAULT_FACTORS: tuple[float, ...] = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
CONTROLLERS: tuple[str, ...] = ("dp-allocation", "split-zoh")
#: Most rate-limit factors a study accepts.
MAX_FACTORS = 50


def slowed(vehicle: VehicleSpec | str, factor: float) -> VehicleSpec:
    """``vehicle`` with every azimuth unit's rate limit multiplied by ``factor`` (> 0)."""
    spec = get_vehicle(vehicle)
    f = real_number(factor, "factor", low=0.0, low_open=True, high=1e3)
    units = tuple(dataclasses.replace(u, rate_limit=u.rate_limit * f) for u in spec.azimuth_units)
    return dataclasses.replace(spec, azimuth_units=units)


def rate_ratio(controller: Any) -> float:
    """Thruster-loop to vessel-loop bandwidth ratio ``(2 ω_az / π) / ω_v`` of a dp-allocation
    controller: the slowest unit's quarter-turn rate ``ω_az / (π/2)`` (rad/s) over the vessel
    LQR's fastest pole (rad/s)."""
    w_az = float(controller.problem.rate_limits.min()) / (0.5 * math.pi)
    return w_az / controller.vessel_bandwidth


def bandwidth_ratio(vehicle: VehicleSpec) -> tuple[float, float, float]:
    """``(ρ, ω_th, ω_v)`` of ``vehicle`` (module docstring; rad/s)."""
    from odyssey_sim.registry import make_controller

    dp = make_controller("dp-allocation", vehicle=vehicle)
    rho = rate_ratio(dp)
    return rho, rho * dp.vessel_bandwidth, dp.vessel_bandwidth


@dataclass(frozen=True)
class Job:
    """One closed loop of the study."""

    vehicle: str
    factor: float
    controller: str
    scenario: str
    duration: float | None


def run_job(job: Job) -> dict[str, Any]:
    """The metrics of one run (top level: picklable for the worker processes)."""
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


def timescale_study(
    vehicles: Sequence[str] = tuple(VEHICLE_SCENARIOS),
    factors: Sequence[float] = DEFAULT_FACTORS,
    *,
    duration: float | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run the sweep; a JSON-ready ``{"rows": [...], "crossover": {vehicle: {controller: ρ}}}``.

    Each row: ``vehicle``, ``factor``, ``rate_limit_rad_s`` (slowest unit), ``ratio`` (ρ),
    ``thruster_bandwidth_rad_s``, ``vessel_bandwidth_rad_s``, ``controller``, ``cycle_s``,
    ``acceptable``, ``settling_time_s`` (per held DOF), ``holding_rms_current``,
    ``holding_rms_noise`` (per held DOF), ``thrust_effort_Ns``, ``azimuth_travel_rad``,
    ``peak_thrust_N``, ``diverged``. ``duration`` overrides the scenarios' run length.
    """
    names = list(vehicles)
    for name in names:
        if name not in VEHICLE_SCENARIOS:
            raise InputError(
                f"the time-scale study covers {', '.join(VEHICLE_SCENARIOS)}; got {name!r}",
                "vehicles",
            )
    values = check_factors(factors)
    if duration is not None:
        duration = real_number(duration, "duration", low=0.0, low_open=True, high=1e5)
    jobs: list[Job] = []
    ratios: dict[tuple[str, float], tuple[float, float, float]] = {}
    for name in names:
        for f in values:
            ratios[name, f] = bandwidth_ratio(slowed(name, f))
            for ctrl in CONTROLLERS:
                for scenario in VEHICLE_SCENARIOS[name]:
                    jobs.append(Job(name, f, ctrl, scenario, duration))
    results = parallel_map(run_job, jobs, workers=workers, label="timescale", progress=progress)
    by_key = {
        (j.vehicle, j.factor, j.controller, j.scenario): m
        for j, m in zip(jobs, results, strict=True)
    }
    rows = []
    for name in names:
        current, noisy = VEHICLE_SCENARIOS[name]
        for f in values:
            rho, w_th, w_v = ratios[name, f]
            for ctrl in CONTROLLERS:
                m_c = by_key[name, f, ctrl, current]
                m_n = by_key[name, f, ctrl, noisy]
                rows.append(
                    {
                        "vehicle": name,
                        "factor": f,
                        "rate_limit_rad_s": min(
                            u.rate_limit for u in slowed(name, f).azimuth_units
                        ),
                        "ratio": rho,
                        "thruster_bandwidth_rad_s": w_th,
                        "vessel_bandwidth_rad_s": w_v,
                        "controller": ctrl,
                        "cycle_s": m_c["cycle_s"],
                        "acceptable": acceptable(m_c),
                        "settling_time_s": m_c["settling_time_s"],
                        "holding_rms_current": m_c["holding_rms"],
                        "holding_rms_noise": m_n["holding_rms"],
                        "thrust_effort_Ns": m_c["thrust_effort_Ns"],
                        "azimuth_travel_rad": m_c["azimuth_travel_rad"],
                        "peak_thrust_N": m_c["peak_thrust_N"],
                        "diverged": bool(m_c["diverged"] or m_n["diverged"]),
                    }
                )
    return {"rows": rows, "crossover": crossovers(rows)}


def crossovers(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, float | None]]:
    """``{vehicle: {controller: ρ*}}``: the smallest swept ρ from which every larger swept ρ is
    acceptable, ``None`` when the largest is not (module docstring)."""
    out: dict[str, dict[str, float | None]] = {}
    for vehicle in dict.fromkeys(r["vehicle"] for r in rows):
        out[vehicle] = {}
        for ctrl in dict.fromkeys(r["controller"] for r in rows):
            mine = sorted(
                (r for r in rows if r["vehicle"] == vehicle and r["controller"] == ctrl),
                key=lambda r: r["ratio"],
            )
            best: float | None = None
            for r in reversed(mine):
                if not r["acceptable"]:
                    break
                best = r["ratio"]
            out[vehicle][ctrl] = best
    return out


def format_table(study: dict[str, Any]) -> str:
    """A plain-text table of the rows (one line per vehicle, factor and controller)."""

    def fmt(d: dict[str, Any] | None) -> str:
        if not d:
            return "-"
        return " ".join("never" if v is None else f"{v:.3g}" for v in d.values())

    head = (
        f"{'vehicle':14} {'f':>5} {'rho':>6} {'controller':14} {'cycle':>5} {'ok':>3} "
        f"{'settling (s)':24} {'rms current':24} {'rms noise':24} {'effort':>7} {'travel':>7}"
    )
    lines = [head]
    for r in study["rows"]:
        lines.append(
            f"{r['vehicle']:14} {r['factor']:5.3g} {r['ratio']:6.3g} {r['controller']:14} "
            f"{'-' if r['cycle_s'] is None else format(r['cycle_s'], '5.3g'):>5} "
            f"{'yes' if r['acceptable'] else 'no':>3} {fmt(r['settling_time_s']):24} "
            f"{fmt(r['holding_rms_current']):24} {fmt(r['holding_rms_noise']):24} "
            f"{r['thrust_effort_Ns']:7.4g} {r['azimuth_travel_rad']:7.4g}"
        )
    for vehicle, by_ctrl in study["crossover"].items():
        for ctrl, rho in by_ctrl.items():
            text = "none (not acceptable at the largest ratio)" if rho is None else f"{rho:.3g}"
            lines.append(f"crossover {vehicle} {ctrl}: rho* = {text}")
    return "\n".join(lines)


__all__ = [
    "CONTROLLERS",
    "DEFAULT_FACTORS",
    "VEHICLE_SCENARIOS",
    "bandwidth_ratio",
    "crossovers",
    "format_table",
    "slowed",
    "timescale_study",
]
_ = math  # math appears in the docstring's formulas only
