"""Golden-baseline regression check: ``odyssey-sim check [--baseline DIR] [--update] ...``.

What is compared, and why
-------------------------
A small matrix of closed-loop runs (:data:`CASES`) is re-simulated and its metrics dict
(:func:`odyssey_sim.closed_loop.metrics.compute_metrics`, the keys of docs/design.md §9) is
compared, metric by metric, with the committed golden baseline
``odyssey_sim/studies/baselines/<case>.json``. The metrics are
what the paper's claims are stated in (settling, overshoot, thrust, azimuth travel), so a change
in the plant, a controller design, the runner's timing or the metrics code that moves them shows
up here as a named drift instead of passing silently.

Nested metrics are flattened with dots (``settling_time_s.X``, ``overshoot.theta``,
``final_error.Z``). Each flattened metric is compared as follows:

* **exact** — the baseline value is ``None`` (e.g. "never settled"), a ``bool`` (``diverged``)
  or a string (``controller``), or the metric is an identity field (``cycle_s``): the new value
  must be equal and of the same kind. Settled vs never settled, diverged vs not, never pass on
  a tolerance.
* **numeric** — ``|now - baseline| <= tolerance`` (``now`` must be a finite number).
* a metric present on one side only is a regression (the metrics contract changed: re-baseline
  deliberately with ``--update``).

Each case is one run at the nominal settings (physics step
:data:`odyssey_sim.plant.simulator.DEFAULT_TIMESTEP` = 2 ms, every step logged, the case's
seed), which is bitwise deterministic, so on the machine that wrote the baseline every numeric
difference is exactly 0.

How the tolerances are chosen (``--update``)
--------------------------------------------
From *measured* variation, not guessed. For each case, besides the nominal run, ``--update``
re-runs it under perturbations that must not count as a regression (:data:`VARIANTS`):

* ``timestep_1ms`` — physics step 1 ms instead of 2 ms (a numerical-integration change much
  larger than last-bit differences between platforms/BLAS/compilers, which we cannot measure
  on one machine; it stands in for them, conservatively);
* ``log_every_2`` — log every 2nd physics step (the sample-quantisation of the metrics:
  settling time, peaks and integrals are all computed on the logged samples).

Per numeric metric ``m``: ``variation_m = max over variants |m_variant - m_nominal|`` and::

    tolerance_m = max(TOLERANCE_FACTOR * variation_m, floor_m),   TOLERANCE_FACTOR = 3

with the absolute floors of :data:`FLOORS` (so an insensitive metric does not get a zero
tolerance that the next platform's last bit would break):

=====================  =================  ==================================================
metric                 floor              why
=====================  =================  ==================================================
``settling_time_s.*``  0.004 s            2 log samples at 2 ms: settling is quantised by
                                          samples
``overshoot.*``        0.001              0.1 % of the initial offset (0.3 mm in X, Z)
``peak_thrust_N``      0.1 N              0.05 % of the 200 N thrust limit
``thrust_effort_Ns``   0.1 N s
``azimuth_travel_rad`` 0.01 rad
``thrust_reversals``   1                  an integer; one marginal deadband crossing
``final_error.X/Z``    1e-4 m             1 % of the 1 cm settling-band floor
``final_error.theta``  1.745e-5 rad       1 % of the 0.1 deg settling-band floor
``duration_s``         1e-6 s             float accumulation of the time grid only
=====================  =================  ==================================================

A variant in which a numeric metric becomes ``None`` (e.g. a state settles at 2 ms but not at
1 ms) is recorded in the provenance as a *status flip* and reported by ``--update``; the
tolerance then comes from the remaining variants and the check still requires a number.

Noise: the ``noisy`` case pins ``seed``; its noise stream is bitwise reproducible
(:mod:`odyssey_sim.closed_loop.scenarios`). ``--update`` also runs it with seed + 1 and records that
spread as ``seed_spread`` in the provenance, but does **not** fold it into the tolerance: a
different noise realisation moves e.g. the heave settling time by ~15 s of a 30 s run, and
3 x that would make the case vacuous. A change of the noise stream at a fixed seed is a
regression here on purpose.

Every baseline file records all of this in ``provenance``: the rule, the factor, the floors,
the per-variant differences, the maximum, the package/MuJoCo/NumPy/Python versions, the
platform and the date.

Baseline file (``<case>.json``)
-------------------------------
``{"case": {name, controller, options, scenario, seed, duration_s, description},
"metrics": {... the metrics dict ...}, "tolerances": {flattened metric: number or "exact"},
"provenance": {...}}``. Files are written atomically (temp file + ``os.replace``).

Command line
------------
``odyssey-sim check`` (:mod:`odyssey_sim.cli.check`) recomputes every case of the matrix (or
``--case NAME ...``) in parallel over the cores
(:func:`odyssey_sim.studies.parallel.parallel_map`, progress bar on stderr), prints the
drifting rows of the drift table (case, metric, baseline, now, ``|diff|``, tolerance,
OK/REGRESSION; every row with ``--verbose``) and a summary line, and exits 0 when everything
is within tolerance, 1 on any regression, 2 on bad input (missing or unreadable baseline
folder, a missing baseline for a selected case, malformed JSON, a baseline whose case spec
differs from the matrix, a ``*.json`` that is not a known case, an unknown ``--case``).
``--update`` rewrites the selected baselines (creating the folder if its parent exists) with
fresh metrics and tolerances; every output path is checked before the first run and the
files are written all or nothing, each keeping its mode (:class:`odyssey_sim.io.outputs.OutputSet`).
"""

from __future__ import annotations

import json
import math
import os
import platform
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from odyssey_sim.errors import InputError
from odyssey_sim.resources import baseline_dir

__all__ = [
    "CASES",
    "FLOORS",
    "TOLERANCE_FACTOR",
    "VARIANTS",
    "Case",
    "CheckRow",
    "DEFAULT_BASELINE_DIR",
    "compare",
    "flatten_metrics",
    "format_drift_table",
    "load_baselines",
    "run_check",
    "tolerances_from_variation",
    "update_baselines",
]

#: Tolerance = max(TOLERANCE_FACTOR x measured variation, floor).
TOLERANCE_FACTOR = 3.0

#: Perturbations that must not count as a regression (run_closed_loop keyword arguments).
VARIANTS: dict[str, dict[str, Any]] = {
    "timestep_1ms": {"timestep": 0.001},
    "log_every_2": {"log_every": 2},
}

#: Absolute tolerance floors, by flattened metric name or by its top-level key.
FLOORS: dict[str, float] = {
    "duration_s": 1e-6,
    "settling_time_s": 0.004,
    "overshoot": 1e-3,
    "peak_thrust_N": 0.1,
    "thrust_effort_Ns": 0.1,
    "azimuth_travel_rad": 0.01,
    "thrust_reversals": 1.0,
    "final_error.X": 1e-4,
    "final_error.Z": 1e-4,
    "final_error.theta": math.radians(0.1) / 100.0,
    # RMS holding error over the last half, as final_error
    "holding_rms": 1e-4,
    "holding_rms.theta": math.radians(0.1) / 100.0,
    # the settling dwell is a fraction of the duration: as duration_s
    "settle_dwell_s": 1e-6,
    # integral errors: 1 % of the band floor (IAE) or of its square (ISE) held for 1 s
    "iae": 1e-4,
    "iae.theta": math.radians(0.1) / 100.0,
    "ise": 1e-6,
    "ise.theta": (math.radians(0.1) / 10.0) ** 2,
}

#: Metrics compared exactly whatever their value (identity of the run).
EXACT_METRICS: frozenset[str] = frozenset({"controller", "cycle_s", "diverged"})

#: The committed baselines, shipped as package data (:func:`odyssey_sim.resources.baseline_dir`).
DEFAULT_BASELINE_DIR = baseline_dir()

_SPEC_KEYS = ("name", "controller", "options", "scenario", "seed", "duration_s")


@dataclass(frozen=True)
class Case:
    """One closed-loop run of the matrix (picklable; options as sorted key/value pairs)."""

    name: str
    controller: str
    options: tuple[tuple[str, Any], ...] = ()
    scenario: str = "default"
    seed: int = 0
    duration_s: float = 30.0
    description: str = ""
    #: What the controller sees: ``"truth"`` or ``"kalman"``.
    estimator: str = "truth"

    def spec(self) -> dict[str, Any]:
        """The JSON ``case`` object (``estimator`` only when it is not the truth, so the
        files of the cases without an estimator keep their earlier form)."""
        out: dict[str, Any] = {
            "name": self.name,
            "controller": self.controller,
            # JSON's own form (a tuple option such as a weight vector reads back as a list)
            "options": json.loads(json.dumps(dict(self.options))),
            "scenario": self.scenario,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "description": self.description,
        }
        if self.estimator != "truth":
            out["estimator"] = self.estimator
        return out


def _case(name: str, controller: str, description: str, **kw: Any) -> Case:
    options = tuple(sorted(kw.pop("options", {}).items()))
    return Case(name, controller, options, description=description, **kw)


#: The case matrix: the three controllers at Δt = 1.0 s on the default scenario,
#: the two thruster controllers at 1.1 s, split-ZOH without the thrust-change penalty, in a
#: current, and with sensor noise.
CASES: tuple[Case, ...] = (
    _case("direct-lqr", "direct-lqr", "ideal-force LQR (continuous), default scenario"),
    _case(
        "nonlinear-thruster-dt1.0",
        "nonlinear-thruster",
        "nonlinear thruster control at the paper's Δt = 1.0 s (Fig. 2)",
        options={"cycle": 1.0},
    ),
    _case(
        "split-zoh-dt1.0",
        "split-zoh",
        "split-ZOH LQR at Δt = 1.0 s (Fig. 4)",
        options={"cycle": 1.0},
    ),
    _case(
        "nonlinear-thruster-dt1.1",
        "nonlinear-thruster",
        "nonlinear thruster control at Δt = 1.1 s (pitch no longer settles)",
        options={"cycle": 1.1},
    ),
    _case(
        "split-zoh-dt1.1",
        "split-zoh",
        "split-ZOH LQR at Δt = 1.1 s",
        options={"cycle": 1.1},
    ),
    _case(
        "split-zoh-dt1.0-b0",
        "split-zoh",
        "split-ZOH LQR at Δt = 1.0 s without the thrust-change penalty (b = 0)",
        options={"cycle": 1.0, "b": 0.0},
    ),
    _case(
        "split-zoh-dt1.0-current",
        "split-zoh",
        "split-ZOH LQR at Δt = 1.0 s in a 0.1 m/s surge current",
        options={"cycle": 1.0},
        scenario="current",
    ),
    _case(
        "split-zoh-dt1.0-noisy",
        "split-zoh",
        "split-ZOH LQR at Δt = 1.0 s with sensor noise, seed 0",
        options={"cycle": 1.0},
        scenario="noisy",
        seed=0,
    ),
    # ---- k azimuth units and the DP separation (each vehicle's default case) ----
    _case(
        "split-zoh-twin",
        "split-zoh",
        "split-ZOH LQR on odyssey4-twin (two units, stagger pi/2) at Δt = 1.0 s",
        options={"cycle": 1.0, "vehicle": "odyssey4-twin"},
    ),
    _case(
        "dp-allocation-twin",
        "dp-allocation",
        "vessel LQR + constrained QP allocation on odyssey4-twin",
        options={"vehicle": "odyssey4-twin"},
    ),
    _case(
        "dp-allocation-odyssey4",
        "dp-allocation",
        "vessel LQR + constrained QP allocation on odyssey4 (one assembly)",
        options={"vehicle": "odyssey4"},
    ),
    # ---- the thrust lag in the design, and the Kalman filter in the loop ----
    _case(
        "split-zoh-dt1.0-lag-in-design",
        "split-zoh",
        "split-ZOH LQR at Δt = 1.0 s designed with the thrust-lag state (not in the paper)",
        options={"cycle": 1.0, "lag_in_design": True},
    ),
    _case(
        "split-zoh-lag-kalman-noisy",
        "split-zoh",
        "lag-aware split-ZOH LQR on a Kalman estimate of the navigation sensors, seed 0",
        options={"cycle": 1.0, "lag_in_design": True},
        scenario="noisy",
        estimator="kalman",
    ),
    _case(
        "direct-lqr-kalman-noisy",
        "direct-lqr",
        "ideal-force LQR on a Kalman estimate of the navigation sensors, seed 0",
        scenario="noisy",
        estimator="kalman",
    ),
    # ---- the surface DP vessel and Odyssey IV held in six DOFs ----
    _case(
        "split-zoh-csad",
        "split-zoh",
        "split-ZOH LQR on csad (six units, X, Y, psi; default 4 s cycle), surface-dp scenario",
        options={"vehicle": "csad"},
        scenario="surface-dp",
        duration_s=60.0,
    ),
    _case(
        "dp-allocation-csad",
        "dp-allocation",
        "vessel LQR + constrained QP allocation on csad, surface-dp scenario",
        options={"vehicle": "csad"},
        scenario="surface-dp",
        duration_s=60.0,
    ),
    _case(
        "split-zoh-odyssey4-6dof",
        "split-zoh",
        "split-ZOH LQR holding all six DOFs of odyssey4 (cross-body thrusters for sway and "
        "yaw; the vectored pair's differential thrust for roll), station-keeping scenario",
        options={"dofs": "all"},
        scenario="station-keeping",
        duration_s=60.0,
    ),
    # ---- Fossen's full-scale DP vessels (docs/vehicles.md) ----
    _case(
        "dp-allocation-supply",
        "dp-allocation",
        "the vehicle's default: vessel LQR with integral action + constrained QP allocation "
        "on Fossen's supply vessel, ship-dp scenario",
        options={"vehicle": "supply", "integral": True},
        scenario="ship-dp",
        duration_s=600.0,
    ),
    _case(
        "dp-allocation-semisub",
        "dp-allocation",
        "the vehicle's default: vessel LQR with integral action + constrained QP allocation "
        "on Fossen's semi-submersible, ship-dp scenario",
        options={"vehicle": "semisub", "integral": True},
        scenario="ship-dp",
        duration_s=600.0,
    ),
    # ---- Fossen's Otter USV: two fixed propellers, held in X and psi (docs/vehicles.md) ----
    _case(
        "dp-allocation-otter",
        "dp-allocation",
        "the vehicle's default: vessel LQR with integral action + constrained QP allocation "
        "on Fossen's Otter USV (differential thrust; X and psi, free in sway), otter-hold "
        "scenario",
        options={"vehicle": "otter", "integral": True},
        scenario="otter-hold",
        duration_s=60.0,
    ),
    # REMUS 100 (Fossen's AUV: fins and one propeller, a transit vehicle)
    _case(
        "transit-lqr-remus100",
        "transit-lqr",
        "depth and heading LQR on the fins about the cruise trim, Fossen's REMUS 100 at 1525 "
        "rpm, transit scenario",
        options={"vehicle": "remus100"},
        scenario="transit",
        duration_s=60.0,
    ),
)

_CASES_BY_NAME = {c.name: c for c in CASES}


# ---- metrics handling ---------------------------------------------------------------------------
def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested metrics dict -> ``{"settling_time_s.X": ..., "peak_thrust_N": ...}`` (in order)."""
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_metrics(value, f"{name}."))
        else:
            out[name] = value
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _floor(metric: str) -> float:
    if metric in FLOORS:
        return FLOORS[metric]
    return FLOORS.get(metric.split(".", 1)[0], 0.0)


def _exact(metric: str, baseline: Any) -> bool:
    return metric in EXACT_METRICS or not _is_number(baseline)


def tolerances_from_variation(
    nominal: Mapping[str, Any], variants: Mapping[str, Mapping[str, Any]]
) -> tuple[dict[str, float | str], dict[str, Any]]:
    """Per-metric tolerances from the nominal metrics and the variants' metrics (nested dicts).

    Returns ``(tolerances, evidence)``: tolerances by flattened name (a number, or ``"exact"``)
    and the evidence for the provenance (per-variant ``|diff|``, their max, the floor used,
    and the status flips).
    """
    base = flatten_metrics(nominal)
    flat = {name: flatten_metrics(m) for name, m in variants.items()}
    tolerances: dict[str, float | str] = {}
    per_variant: dict[str, dict[str, float | None]] = {}
    maxima: dict[str, float] = {}
    floors: dict[str, float] = {}
    flips: list[dict[str, Any]] = []
    for metric, value in base.items():
        if _exact(metric, value):
            tolerances[metric] = "exact"
            for vname, vm in flat.items():
                if vm.get(metric) != value:
                    flips.append({"metric": metric, "variant": vname, "value": vm.get(metric)})
            continue
        diffs: dict[str, float | None] = {}
        for vname, vm in flat.items():
            other = vm.get(metric)
            if _is_number(other) and math.isfinite(other):
                diffs[vname] = abs(float(other) - float(value))
            else:
                diffs[vname] = None
                flips.append({"metric": metric, "variant": vname, "value": other})
        variation = max((d for d in diffs.values() if d is not None), default=0.0)
        floor = _floor(metric)
        per_variant[metric] = diffs
        maxima[metric] = variation
        floors[metric] = floor
        tolerances[metric] = max(TOLERANCE_FACTOR * variation, floor)
    evidence = {
        "variation": per_variant,
        "max_variation": maxima,
        "floors": floors,
        "status_flips": flips,
    }
    return tolerances, evidence


@dataclass(frozen=True)
class CheckRow:
    """One line of the drift table."""

    case: str
    metric: str
    baseline: Any
    now: Any
    diff: float | None
    tolerance: float | str
    ok: bool
    note: str = ""


_MISSING = object()


def compare(
    case: str, baseline: Mapping[str, Any], tolerances: Mapping[str, Any], now: Mapping[str, Any]
) -> list[CheckRow]:
    """Drift rows of one case: baseline metrics (nested) vs new metrics (nested)."""
    base = flatten_metrics(baseline)
    new = flatten_metrics(now)
    rows: list[CheckRow] = []
    for metric, bval in base.items():
        tol = tolerances[metric]
        nval = new.get(metric, _MISSING)
        if nval is _MISSING:
            rows.append(CheckRow(case, metric, bval, None, None, tol, False, "missing now"))
            continue
        if tol == "exact" or not _is_number(bval):
            same = type(nval) is type(bval) or (_is_number(nval) and _is_number(bval))
            ok = same and nval == bval
            diff = abs(nval - bval) if _is_number(nval) and _is_number(bval) else None
            rows.append(CheckRow(case, metric, bval, nval, diff, "exact", ok))
            continue
        if not (_is_number(nval) and math.isfinite(nval)):
            rows.append(CheckRow(case, metric, bval, nval, None, tol, False, "not a number"))
            continue
        diff = abs(float(nval) - float(bval))
        rows.append(CheckRow(case, metric, bval, nval, diff, tol, diff <= float(tol)))
    for metric, nval in new.items():
        if metric not in base:
            rows.append(CheckRow(case, metric, None, nval, None, "-", False, "not in baseline"))
    return rows


# ---- running -------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Job:
    case: Case
    variant: str  # "nominal", a VARIANTS key, or "seed+1"
    run_kwargs: tuple[tuple[str, Any], ...] = ()


def _run_job(job: _Job) -> dict[str, Any]:
    """Metrics (and the physics step used) of one run; top level so worker processes can run it."""
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    case = job.case
    kwargs: dict[str, Any] = {"seed": case.seed, "duration": case.duration_s}
    if case.estimator != "truth":
        kwargs["estimator"] = case.estimator
    kwargs.update(dict(job.run_kwargs))
    controller = make_controller(case.controller, **dict(case.options))
    result = run_closed_loop(controller, case.scenario, **kwargs)
    meta = result.trajectory.meta
    return {
        "metrics": result.metrics,
        "timestep_s": meta["timestep_s"],
        "log_every": meta["log_every"],
        "seed": meta["seed"],
    }


def _run_jobs(jobs: Sequence[_Job], workers: int | None, label: str) -> list[dict[str, Any]]:
    from odyssey_sim.studies.parallel import parallel_map

    return parallel_map(_run_job, jobs, workers=workers, label=label)


def select_cases(names: Sequence[str] | None, name: str = "--case") -> list[Case]:
    """The matrix cases named (all when ``names`` is empty/None); unknown -> InputError."""
    if not names:
        return list(CASES)
    unknown = [n for n in names if n not in _CASES_BY_NAME]
    if unknown:
        known = ", ".join(_CASES_BY_NAME)
        raise InputError(f"{name} must be one of {known}; got {unknown[0]!r}", name)
    seen: dict[str, Case] = {}
    for n in names:
        seen.setdefault(n, _CASES_BY_NAME[n])
    return list(seen.values())


# ---- baseline files ------------------------------------------------------------------------
def _check_dir(path: Path) -> None:
    if not path.exists():
        raise InputError(f"baseline folder does not exist: {path}")
    if not path.is_dir():
        raise InputError(f"baseline path is not a folder: {path}")
    if not os.access(path, os.R_OK | os.X_OK):
        raise InputError(f"baseline folder is not readable: {path}")


def _validate_tolerance(file: Path, metric: str, tol: Any, bval: Any) -> None:
    if tol == "exact":
        return
    if not (_is_number(tol) and math.isfinite(tol) and tol >= 0):
        raise InputError(f"{file}: tolerance of {metric!r} must be 'exact' or a number >= 0")
    if _exact(metric, bval):
        raise InputError(f"{file}: metric {metric!r} = {bval!r} must have tolerance 'exact'")


def _load_one(file: Path, case: Case) -> dict[str, Any]:
    from odyssey_sim.io.outputs import read_text

    try:
        # never blocks: a FIFO or device named <case>.json is refused, naming it
        text = read_text(file, "baseline")
    except FileNotFoundError:
        raise InputError(
            f"no baseline for case {case.name!r}: {file} (write it with --update)"
        ) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"malformed JSON in {file}: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"{file}: baseline must be a JSON object")
    for key in ("case", "metrics", "tolerances"):
        if not isinstance(data.get(key), dict):
            raise InputError(f"{file}: missing or non-object {key!r}")
    spec = data["case"]
    expected = case.spec()
    diffs = [k for k in _SPEC_KEYS if spec.get(k, _MISSING) != expected[k]]
    if spec.get("estimator", "truth") != expected.get("estimator", "truth"):
        diffs.append("estimator")
    if diffs:
        raise InputError(
            f"{file}: case spec differs from the case matrix in {', '.join(diffs)} "
            "(re-baseline deliberately with --update)"
        )
    flat = flatten_metrics(data["metrics"])
    tols = data["tolerances"]
    missing = [m for m in flat if m not in tols]
    if missing:
        raise InputError(f"{file}: no tolerance for metric {missing[0]!r}")
    extra = [m for m in tols if m not in flat]
    if extra:
        raise InputError(f"{file}: tolerance for unknown metric {extra[0]!r}")
    for metric, bval in flat.items():
        _validate_tolerance(file, metric, tols[metric], bval)
    return data


def load_baselines(directory: str | Path, cases: Sequence[Case]) -> dict[str, dict[str, Any]]:
    """Read and validate the baselines of ``cases`` from ``directory`` (InputError if bad)."""
    path = Path(directory).expanduser()
    _check_dir(path)
    stray = sorted(p.stem for p in path.glob("*.json") if p.stem not in _CASES_BY_NAME)
    if stray:
        raise InputError(
            f"unknown case {stray[0]!r} in {path} (not in the case matrix: "
            f"{', '.join(_CASES_BY_NAME)})"
        )
    return {c.name: _load_one(path / f"{c.name}.json", c) for c in cases}


def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in ("odyssey-sim", "mujoco", "numpy", "scipy"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # pragma: no cover
            out[dist] = "unknown"
    return out


def _rule_text() -> str:
    variants = ", ".join(f"{k} {v}" for k, v in VARIANTS.items())
    return (
        "tolerance = max(3 x max_variation, floor); max_variation = max over variants "
        f"({variants}) of |metric(variant) - metric(nominal)|; None/bool/str metrics, "
        "controller and cycle_s compared exactly"
    )


def update_baselines(
    directory: str | Path, cases: Sequence[Case], *, workers: int | None = None
) -> tuple[list[Path], list[str]]:
    """Re-run ``cases`` (nominal + :data:`VARIANTS`, + seed+1 for noisy cases) and rewrite
    their baselines in ``directory`` atomically. Returns (written paths, warnings)."""
    from odyssey_sim.io.outputs import OutputSet

    path = Path(directory).expanduser()
    with OutputSet() as outputs:
        # every path checked before any run; all files written or none
        folder = outputs.folder(path, "baseline folder", file_what="baseline")
        files = {case.name: folder.file(f"{case.name}.json") for case in cases}
        warnings = _update(cases, workers, files)
        return outputs.commit(), warnings


def _update(cases: Sequence[Case], workers: int | None, files: Mapping[str, Any]) -> list[str]:
    from odyssey_sim.closed_loop.scenarios import get_scenario

    jobs: list[_Job] = []
    for case in cases:
        jobs.append(_Job(case, "nominal"))
        jobs.extend(_Job(case, v, tuple(sorted(kw.items()))) for v, kw in VARIANTS.items())
        if get_scenario(case.scenario).has_noise:
            jobs.append(_Job(case, "seed+1", (("seed", case.seed + 1),)))
    results = _run_jobs(jobs, workers, "update baselines")
    by_case: dict[str, dict[str, dict[str, Any]]] = {}
    for job, res in zip(jobs, results, strict=True):
        by_case.setdefault(job.case.name, {})[job.variant] = res

    versions = _versions()
    today = datetime.now(timezone.utc).date().isoformat()
    warnings: list[str] = []
    for case in cases:
        runs = by_case[case.name]
        nominal = runs["nominal"]
        tolerances, evidence = tolerances_from_variation(
            nominal["metrics"], {v: runs[v]["metrics"] for v in VARIANTS}
        )
        for flip in evidence["status_flips"]:
            warnings.append(
                f"{case.name}: {flip['metric']} becomes {flip['value']!r} under "
                f"{flip['variant']} (fragile: compared exactly / numerically as baselined)"
            )
        provenance: dict[str, Any] = {
            "method": (
                "nominal run (physics step nominal.timestep_s, every step logged, case seed) "
                "re-run under each variant; per numeric metric the largest |difference| from "
                "the nominal is max_variation"
            ),
            "rule": _rule_text(),
            "factor": TOLERANCE_FACTOR,
            "nominal": {
                "timestep_s": nominal["timestep_s"],
                "log_every": nominal["log_every"],
                "seed": nominal["seed"],
            },
            "variants": VARIANTS,
            **evidence,
            "versions": versions,
            "date": today,
            "command": "odyssey-sim check --update",
        }
        if "seed+1" in runs:
            spread = tolerances_from_variation(
                nominal["metrics"], {"seed+1": runs["seed+1"]["metrics"]}
            )[1]
            provenance["seed_spread"] = {
                "seed": case.seed + 1,
                "abs_diff": spread["max_variation"],
                "status_flips": spread["status_flips"],
                "used_in_tolerance": False,
                "why": (
                    "the case pins its seed and the noise stream is bitwise reproducible; "
                    "a different realisation is not a benign perturbation, and 3 x this "
                    "spread would make the case vacuous"
                ),
            }
        payload = {
            "case": case.spec(),
            "metrics": nominal["metrics"],
            "tolerances": tolerances,
            "provenance": provenance,
        }
        files[case.name].write_json(payload)
    return warnings


def run_check(
    directory: str | Path, cases: Sequence[Case], *, workers: int | None = None
) -> list[CheckRow]:
    """Recompute ``cases`` and compare with the baselines in ``directory`` (validated first)."""
    baselines = load_baselines(directory, cases)
    results = _run_jobs([_Job(c, "nominal") for c in cases], workers, "check")
    rows: list[CheckRow] = []
    for case, res in zip(cases, results, strict=True):
        base = baselines[case.name]
        rows.extend(compare(case.name, base["metrics"], base["tolerances"], res["metrics"]))
    return rows


# ---- output --------------------------------------------------------------------------------
def _fmt(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


_COLUMNS = (("case", 26), ("metric", 22), ("baseline", 13), ("now", 13), ("|diff|", 10))


def format_drift_table(rows: Sequence[CheckRow]) -> str:
    """Fixed-width drift table: case, metric, baseline, now, |diff|, tolerance, status."""
    header = (
        f"{'case':<26} {'metric':<22} {'baseline':>13} {'now':>13} {'|diff|':>10} "
        f"{'tolerance':>10}  status"
    )
    lines = [header, "-" * (len(header) + 6)]
    for r in rows:
        status = "OK" if r.ok else "REGRESSION"
        if r.note:
            status += f" ({r.note})"
        diff = "-" if r.diff is None else f"{r.diff:.3g}"
        lines.append(
            f"{r.case:<26} {r.metric:<22} {_fmt(r.baseline):>13} {_fmt(r.now):>13} "
            f"{diff:>10} {_fmt(r.tolerance):>10}  {status}"
        )
    return "\n".join(lines)
