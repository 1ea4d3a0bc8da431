"""Monte Carlo robustness study: every controller, designed once on the nominal parameters, run
in MuJoCo on perturbed plants, and the runs compared with the design-time prediction.

The plants are drawn by :class:`~odyssey_sim.studies.uncertainty.UncertaintyModel`; the
design-time figures (split-ZOH stability radius, direct-LQR margins) come from
:mod:`odyssey_sim.studies.margin_prediction`; this module builds the picklable jobs
(:class:`MonteCarloJob`, :func:`run_job`), spreads them over the cores
(:func:`run_monte_carlo`), summarises each controller (:func:`summarize`) and gathers
everything in :class:`MonteCarloResult` (``to_json``, ``comparison``). The text report is
:func:`odyssey_sim.io.tables.format_summary`. Measured results and the command that reproduces
them: ``docs/findings.md`` ("Monte Carlo robustness").

Entry points: :func:`run_monte_carlo` (returns :class:`MonteCarloResult`) and the
``odyssey-sim robustness`` command (:mod:`odyssey_sim.cli.robustness`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import spearmanr

from odyssey_sim.closed_loop.metrics import POSE_STATES, acceptable
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller
from odyssey_sim.plant import compiled_step
from odyssey_sim.registry import controller_class, list_controllers, make_controller
from odyssey_sim.studies.margin_prediction import (
    DEFAULT_SCALE,
    DirectLQRPrediction,
    SplitZOHPrediction,
    direct_lqr_prediction,
    split_zoh_prediction,
    split_zoh_sensitivity,
)
from odyssey_sim.studies.parallel import default_workers, parallel_map
from odyssey_sim.studies.uncertainty import (
    FACTOR_NAMES,
    ParameterSample,
    UncertaintyModel,
    check_count,
    check_seed,
    check_vehicle,
)
from odyssey_sim.validation import real_number
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE
from odyssey_sim.vehicles.params import DEFAULT_PARAMS

__all__ = [
    "DEFAULT_CONTROLLERS",
    "ControllerSummary",
    "MonteCarloJob",
    "MonteCarloResult",
    "run_job",
    "run_monte_carlo",
    "summarize",
]

DEFAULT_CONTROLLERS: tuple[str, ...] = ("direct-lqr", "nonlinear-thruster", "split-zoh")


# ---- runs ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MonteCarloJob:
    """One closed-loop run (picklable): a registry controller name, designed on nominal
    parameters in the worker, against the plant ``DEFAULT_PARAMS.replace(**changes)``."""

    controller: str
    sample_index: int
    changes: tuple[tuple[str, float], ...]
    scenario: str
    duration: float
    seed: int
    #: Controller options (e.g. ``(("lag_in_design", True),)``), the same for every sample.
    options: tuple[tuple[str, Any], ...] = ()
    #: What the controller sees (``"truth"`` or ``"kalman"``, :func:`run_closed_loop`).
    estimator: str = "truth"


def run_job(job: MonteCarloJob, controller: Controller | None = None) -> dict[str, Any]:
    """Metrics of one Monte Carlo run (runs in a worker process).

    ``controller``: the nominal design of ``job`` already built (a batch shares one; every
    run starts with its ``reset``, so the run is the same as with a fresh one). The plant is
    stepped through the compiled loop when numba is installed (bitwise the same run).
    """
    if controller is None:
        controller = make_controller(job.controller, **dict(job.options))  # nominal design
    plant = DEFAULT_PARAMS.replace(**dict(job.changes))
    return run_closed_loop(
        controller,
        job.scenario,
        params=plant,
        duration=job.duration,
        seed=job.seed,
        estimator=job.estimator,
        compiled=compiled_step.AVAILABLE,
    ).metrics


#: Most runs in one batch (a worker's unit of work; the progress bar advances per batch).
MAX_BATCH = 25


def run_batch(jobs: tuple[MonteCarloJob, ...]) -> list[dict[str, Any]]:
    """Metrics of consecutive runs in one worker call: one nominal design per controller and
    options for the whole batch, one compiled-loop load per process; each run is exactly
    :func:`run_job` of its job (``tests/test_batch.py``)."""
    designs: dict[tuple[str, tuple[tuple[str, Any], ...]], Controller] = {}
    out = []
    for job in jobs:
        key = (job.controller, job.options)
        if key not in designs:
            designs[key] = make_controller(job.controller, **dict(job.options))
        out.append(run_job(job, designs[key]))
    return out


def batches(jobs: Sequence[MonteCarloJob], workers: int) -> list[tuple[MonteCarloJob, ...]]:
    """``jobs`` cut, in order, into batches of at most :data:`MAX_BATCH`, at least four per
    worker (so the cores stay balanced when runs differ in length)."""
    size = max(1, min(MAX_BATCH, math.ceil(len(jobs) / (4 * max(1, workers)))))
    return [tuple(jobs[i : i + size]) for i in range(0, len(jobs), size)]


# ---- summary ------------------------------------------------------------------------------------
def _percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


@dataclass(frozen=True)
class ControllerSummary:
    """Monte Carlo statistics of one controller.

    ``settling`` per pose state: ``n_settled`` and the median, 10th and 90th percentile (s)
    over the runs in which that state settled (``None`` if none did). The worst sample ranks
    runs by (diverged, number of unsettled states, largest settling time, final error norm in
    scaled units ``|X|/0.3 m, |Z|/0.3 m, |θ|/5°``), lowest index on ties.
    """

    controller: str
    n_runs: int
    fraction_acceptable: float
    fraction_diverged: float
    settling: dict[str, dict[str, float | int | None]]
    worst_index: int
    worst_metrics: dict[str, Any]
    factor_rank_correlation: dict[str, float | None]


def _severity(m: Mapping[str, Any]) -> tuple[float, ...]:
    ts = m["settling_time_s"]
    unsettled = sum(ts[s] is None for s in POSE_STATES)
    settled = [ts[s] for s in POSE_STATES if ts[s] is not None]
    fe = m["final_error"]
    scale = {"X": DEFAULT_SCALE[0], "Z": DEFAULT_SCALE[1], "theta": DEFAULT_SCALE[2]}
    err = math.sqrt(
        sum((fe[s] / scale[s]) ** 2 if fe[s] is not None else math.inf for s in POSE_STATES)
    )
    return (float(bool(m["diverged"])), float(unsettled), max(settled, default=0.0), err)


def _worst_settling(m: Mapping[str, Any], duration: float) -> float:
    """Largest settling time (s), an unsettled or diverged run counted as ``duration``."""
    if m["diverged"]:
        return duration
    ts = m["settling_time_s"]
    return max(duration if ts[s] is None else float(ts[s]) for s in POSE_STATES)


def summarize(
    controller: str,
    metrics: Sequence[Mapping[str, Any]],
    samples: Sequence[ParameterSample],
    duration: float,
) -> ControllerSummary:
    """Statistics of one controller's runs (``metrics[i]`` ran on ``samples[i]``).

    ``factor_rank_correlation``: Spearman rank correlation between each uncertain parameter
    (the 12 factors, ``thrust_gain``, ``thrust_time_constant``) and the run's worst settling
    time (:func:`_worst_settling`); ``None`` if either is constant.
    """
    n = len(metrics)
    settling: dict[str, dict[str, float | int | None]] = {}
    for s in POSE_STATES:
        vals = [
            float(m["settling_time_s"][s])
            for m in metrics
            if not m["diverged"] and m["settling_time_s"][s] is not None
        ]
        settling[s] = {
            "n_settled": len(vals),
            "median": _percentile(vals, 50),
            "p10": _percentile(vals, 10),
            "p90": _percentile(vals, 90),
        }
    worst = min(range(n), key=lambda i: tuple(-v for v in _severity(metrics[i])) + (i,))
    worst_t = np.array([_worst_settling(m, duration) for m in metrics])
    corr: dict[str, float | None] = {}
    columns = {name: [smp.factor(name) for smp in samples] for name in FACTOR_NAMES}
    columns["thrust_gain"] = [smp.thrust_gain for smp in samples]
    columns["thrust_time_constant"] = [smp.thrust_time_constant for smp in samples]
    for name, col in columns.items():
        if n < 3 or np.ptp(col) == 0 or np.ptp(worst_t) == 0:
            corr[name] = None
        else:
            corr[name] = float(spearmanr(col, worst_t).statistic)
    return ControllerSummary(
        controller,
        n,
        sum(acceptable(m) for m in metrics) / n,
        sum(bool(m["diverged"]) for m in metrics) / n,
        settling,
        samples[worst].index,
        dict(metrics[worst]),
        corr,
    )


# ---- the study ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class MonteCarloResult:
    """Everything one study found. ``metrics[c][i]`` is controller ``c`` on ``samples[i]``."""

    controllers: tuple[str, ...]
    n_samples: int
    seed: int
    scenario: str
    duration: float
    uncertainty: UncertaintyModel
    samples: tuple[ParameterSample, ...]
    metrics: dict[str, list[dict[str, Any]]]
    summaries: dict[str, ControllerSummary]
    split_zoh: SplitZOHPrediction | None
    direct_lqr: DirectLQRPrediction | None
    split_zoh_sensitivity: dict[str, Any] | None = None
    vehicle: str = DEFAULT_VEHICLE

    def acceptable(self, controller: str) -> np.ndarray:
        return np.array([acceptable(m) for m in self.metrics[controller]])

    def diverged(self, controller: str) -> np.ndarray:
        return np.array([bool(m["diverged"]) for m in self.metrics[controller]])

    def comparison(self) -> dict[str, Any]:
        """Design-time prediction vs Monte Carlo, as fractions of the samples."""
        out: dict[str, Any] = {}
        if self.split_zoh is not None:
            p = self.split_zoh
            entry: dict[str, Any] = {
                "radius_raw": p.radius,
                "radius_scaled": p.radius_scaled,
                "theta_star_rad": p.theta_star,
                "theta_star_scaled_rad": p.theta_star_scaled,
                "nominal_spectral_radius": p.nominal_spectral_radius,
                "scale": list(p.scale),
                "dG_norm_raw": _spread(p.dG_norm),
                "dG_norm_scaled": _spread(p.dG_norm_scaled),
                "spectral_radius_Gp": _spread(p.spectral_radius),
                "fraction_inside_ball_raw": float(np.mean(p.inside_ball)),
                "fraction_inside_ball_scaled": float(np.mean(p.inside_ball_scaled)),
                "fraction_Gp_schur_stable": float(np.mean(p.schur_stable)),
            }
            if "split-zoh" in self.metrics:
                ok, div = self.acceptable("split-zoh"), self.diverged("split-zoh")
                entry["fraction_mc_acceptable"] = float(np.mean(ok))
                entry["fraction_mc_not_diverged"] = float(np.mean(~div))
                entry["confusion_schur_vs_acceptable"] = _confusion(p.schur_stable, ok)
                entry["confusion_schur_vs_not_diverged"] = _confusion(p.schur_stable, ~div)
            out["split-zoh"] = entry
        if self.direct_lqr is not None:
            d = self.direct_lqr
            m = d.margins
            entry = {
                "phase_margin_deg": _floats(m.phase_margin_deg),
                "gain_margin": _floats(m.gain_margin),
                "disk_margin": _floats(m.disk_margin),
                "disk_gain_margin_db": _floats(m.disk_gain_margin_db),
                "disk_phase_margin_deg": _floats(m.disk_phase_margin_deg),
                "sensitivity_peak": _float(m.sensitivity_peak),
                "bandwidth_rad_s": _float(m.bandwidth),
                "nominal_max_real_eig": d.nominal_max_real,
                "max_real_eig_perturbed": _spread(d.max_real),
                "fraction_hurwitz": float(np.mean(d.hurwitz)),
            }
            if "direct-lqr" in self.metrics:
                ok, div = self.acceptable("direct-lqr"), self.diverged("direct-lqr")
                entry["fraction_mc_acceptable"] = float(np.mean(ok))
                entry["fraction_mc_not_diverged"] = float(np.mean(~div))
                entry["confusion_hurwitz_vs_acceptable"] = _confusion(d.hurwitz, ok)
            out["direct-lqr"] = entry
        return out

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (no NaN/inf: non-finite numbers become ``None``)."""
        payload = {
            "controllers": list(self.controllers),
            "vehicle": self.vehicle,
            "n_samples": self.n_samples,
            "seed": self.seed,
            "scenario": self.scenario,
            "duration_s": self.duration,
            "uncertainty": self.uncertainty.describe(),
            "samples": [s.as_dict(self.uncertainty.nominal) for s in self.samples],
            "summary": {c: dataclasses.asdict(s) for c, s in self.summaries.items()},
            "prediction_vs_monte_carlo": self.comparison(),
            "split_zoh_one_at_a_time": self.split_zoh_sensitivity,
            "metrics": self.metrics,
        }
        return _clean(payload)


def _float(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _floats(a: Any) -> list[float | None]:
    return [_float(v) for v in np.asarray(a, dtype=float).ravel()]


def _spread(a: np.ndarray) -> dict[str, float]:
    return {
        "min": float(np.min(a)),
        "median": float(np.median(a)),
        "max": float(np.max(a)),
    }


def _confusion(pred: np.ndarray, actual: np.ndarray) -> dict[str, int]:
    pred, actual = np.asarray(pred, bool), np.asarray(actual, bool)
    return {
        "pred_true_actual_true": int(np.sum(pred & actual)),
        "pred_true_actual_false": int(np.sum(pred & ~actual)),
        "pred_false_actual_true": int(np.sum(~pred & actual)),
        "pred_false_actual_false": int(np.sum(~pred & ~actual)),
    }


def _clean(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _float(obj)
    return obj


def _validate_controllers(controllers: object) -> tuple[str, ...]:
    if isinstance(controllers, str) or not isinstance(controllers, Sequence) or not controllers:
        raise InputError(f"controllers must be a non-empty list of names, got {controllers!r}")
    known = list_controllers()
    for name in controllers:
        if not isinstance(name, str):
            raise InputError(f"controllers must be names, got {name!r}", "controllers")
        if name not in known and ":" not in name:
            raise InputError(
                f"unknown controller {name!r}; known controllers: {', '.join(known)}, or a "
                "user's package.module:ClassName",
                "controllers",
            )
        if name not in known:
            controller_class(name)  # a user's class: it must import and be a Controller
    if len(set(controllers)) != len(controllers):
        raise InputError(f"controllers must not repeat, got {list(controllers)!r}")
    return tuple(controllers)


def run_monte_carlo(
    controllers: Sequence[str],
    n_samples: int,
    seed: int,
    scenario: str = "default",
    duration: float = 30.0,
    workers: int | None = None,
    progress: bool = True,
    uncertainty: UncertaintyModel | None = None,
    options: Mapping[str, Mapping[str, Any]] | None = None,
    estimator: str = "truth",
    scheduler: str | None = None,
    vehicle: str = DEFAULT_VEHICLE,
) -> MonteCarloResult:
    """Run every controller (designed once, on nominal parameters) on ``n_samples`` perturbed
    plants drawn by ``uncertainty.sample(n_samples, seed)``, all runs spread over ``workers``
    processes in batches (:func:`run_batch`, :func:`odyssey_sim.studies.parallel.parallel_map`;
    default all cores; or the Dask cluster at ``scheduler``), then summarise
    and compute the design-time prediction for ``split-zoh`` and ``direct-lqr`` (over the same
    samples, whichever of them is in ``controllers``).

    ``seed`` also seeds the scenario's sensor noise (the same noise in every run). ``duration``
    in s. ``options[name]`` are controller ``name``'s options (its design and the design-time
    prediction both use them; a lag-aware split-ZOH's scaled radius takes 100 N for its force
    state, as for the delay state). ``vehicle``: a registered vehicle built from
    :class:`~odyssey_sim.vehicles.params.VehicleParams` (Odyssey IV or its twin-assembly
    variant), the one every controller is designed for and every plant rebuilt from; the
    uncertainty model perturbs those parameters, so a vehicle described otherwise (CSAD) is
    refused. All input is checked (:class:`InputError`) before any run starts. The result is the
    same for any ``workers`` (jobs are deterministic, results come back in order).
    """
    names = _validate_controllers(controllers)
    n = check_count(n_samples, "n_samples")
    seed = check_seed(seed)
    if isinstance(scenario, bool) or not isinstance(scenario, str):
        raise InputError(f"scenario must be a scenario name, got {scenario!r}", "scenario")
    get_scenario(scenario)
    duration = real_number(duration, "duration", low=0.0, low_open=True)
    if workers is not None:
        workers = check_count(workers, "workers")
    unc = UncertaintyModel() if uncertainty is None else uncertainty
    if not isinstance(unc, UncertaintyModel):
        raise InputError(f"uncertainty must be an UncertaintyModel, got {unc!r}")
    if unc.nominal != DEFAULT_PARAMS:
        raise InputError("run_monte_carlo perturbs DEFAULT_PARAMS; uncertainty.nominal differs")
    vehicle = check_vehicle(vehicle)

    opts = {name: dict((options or {}).get(name, {})) for name in names}
    if vehicle != DEFAULT_VEHICLE:
        for name in names:
            opts[name]["vehicle"] = vehicle
    if estimator not in ("truth", "kalman"):
        raise InputError(f"estimator must be truth or kalman, got {estimator!r}", "estimator")
    for name in names:
        make_controller(name, **opts[name])  # bad options fail here, before any run
    samples = unc.sample(n, seed)
    jobs = [
        MonteCarloJob(
            name,
            s.index,
            tuple(s.changes(unc.nominal).items()),
            scenario,
            duration,
            seed,
            tuple(sorted(opts[name].items())),
            estimator,
        )
        for name in names
        for s in samples
    ]
    # the design-time predictions build their own (nominal and perturbed) vehicles
    sz = {k: v for k, v in opts.get("split-zoh", {}).items() if k != "vehicle"}
    n_workers = default_workers() if workers is None else workers
    runs = [
        m
        for batch in parallel_map(
            run_batch,
            batches(jobs, n_workers),
            workers=workers,
            label="robustness (batches)",
            progress=progress,
            scheduler=scheduler,
        )
        for m in batch
    ]
    metrics = {name: runs[k * n : (k + 1) * n] for k, name in enumerate(names)}
    summaries = {name: summarize(name, metrics[name], samples, duration) for name in names}
    return MonteCarloResult(
        controllers=names,
        n_samples=n,
        seed=seed,
        scenario=scenario,
        duration=duration,
        uncertainty=unc,
        samples=tuple(samples),
        metrics=metrics,
        summaries=summaries,
        split_zoh=(
            split_zoh_prediction(samples, vehicle=vehicle, **sz) if "split-zoh" in names else None
        ),
        direct_lqr=(
            direct_lqr_prediction(samples, vehicle=vehicle) if "direct-lqr" in names else None
        ),
        split_zoh_sensitivity=(
            split_zoh_sensitivity(unc, vehicle=vehicle, **sz) if "split-zoh" in names else None
        ),
        vehicle=vehicle,
    )
