"""A ±1 % change of the vehicle's coefficients flips no verdict of the regression matrix.

Design (one run of the matrix per perturbation, in parallel): the coefficients of each
vehicle's parameter set (odyssey4's :class:`~odyssey_sim.vehicles.params.VehicleParams`, which
also builds ``odyssey4-twin``, and csad's :class:`~odyssey_sim.vehicles.csad.CSADParams`) are
split into three groups — inertia (rigid-body and added mass and inertia), damping (linear,
quadratic, drag coefficients, the describing-function amplitudes) and the rest (geometry,
restoring, actuator limits, lags and servo gains); the environment (``rho``, ``gravity``) is no
vehicle coefficient and stays. Every coefficient of a group is scaled by ``1 + 0.01 s_g``. The
signs ``s_g`` follow the half-fraction 2^(3-1) design ``(+,+,+), (+,-,-), (-,+,-), (-,-,+)``:
four perturbed matrices in which each group is at +1 % twice and at -1 % twice, against each
other group's both signs — every coefficient is moved both ways at the cost of four runs of
the matrix instead of 2 x (number of coefficients). The vehicle is rebuilt from the perturbed
parameters (:func:`odyssey_sim.vehicles.catalog.rebuild`) and the controller designed on it,
as a user with that vehicle would; the ideal-actuator reference of the verdict is re-run on
the same perturbed vehicle.

Every case's verdict (:func:`odyssey_sim.closed_loop.verdict.verdict`; the cases on
:data:`PARAM_VEHICLES`) must equal its nominal verdict, except the :data:`BOUNDARY` cases named
in docs/findings.md: those whose nominal numbers lie within :data:`BOUNDARY_FRACTION` of a
threshold of the verdict. That list is checked too: a named case that is no longer that close
fails the test (the list is stale).
"""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import numpy as np
import pytest

from odyssey_sim.closed_loop import verdict as V
from odyssey_sim.closed_loop.metrics import DEFAULT_BAND
from odyssey_sim.closed_loop.trajectory import POSE_NAMES

pytestmark = pytest.mark.slow

REL = 0.01
SIGN_ROWS: tuple[tuple[int, int, int], ...] = ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1))
GROUPS = ("inertia", "damping", "rest")
ENVIRONMENT = frozenset({"rho", "gravity", "notes"})
#: A verdict number within this fraction of its threshold makes the case a boundary case.
BOUNDARY_FRACTION = 0.10
#: Cases whose verdict may flip under ±1 % (docs/findings.md, "Verdicts", names them and why): their
#: effort ratio lies within BOUNDARY_FRACTION of the bound k = 2, or (dp-allocation-odyssey4)
#: an intermittent pitch burst of ~1.7 band widths decides whether the last 3 s are in band.
BOUNDARY: dict[str, str] = {
    "split-zoh-dt1.0": "effort ratio 1.85, 7.6 % below k",
    "split-zoh-dt1.1": "effort ratio 1.82, 9.1 % below k",
    "split-zoh-dt1.0-current": "effort ratio 2.16, 7.9 % above k",
    "dp-allocation-odyssey4": "intermittent pitch bursts (1.7 x the band) land in the dwell",
}
#: Boundary cases that are not near a threshold but flip (listed only while they do flip).
FLIPPING: frozenset[str] = frozenset({"dp-allocation-odyssey4"})

_INERTIA = re.compile(r"^(mass|i[xyz]{2}|.*_[uvwpqr]dot|a\d\d|assembly_(mass|inertia_.*)|pod_.*)$")
_DAMPING = re.compile(
    r"^([xyzkmn]_[uvwpqr]{1,2}|.*drag.*|cd_.*|zeta_.*|.*amplitude.*|kinematic_viscosity|"
    r"skin_friction_frequency)$"
)


def group_of(name: str) -> str:
    """The coefficient group of a parameter field (module docstring)."""
    if _INERTIA.match(name):
        return "inertia"
    if _DAMPING.match(name):
        return "damping"
    return "rest"


def perturbed(params: Any, signs: tuple[int, int, int]) -> Any:
    """``params`` with every coefficient of group g scaled by ``1 + REL * signs[g]``."""
    scale = {g: 1.0 + REL * s for g, s in zip(GROUPS, signs, strict=True)}
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(params):
        if f.name in ENVIRONMENT:
            continue
        value = getattr(params, f.name)
        k = scale[group_of(f.name)]
        if isinstance(value, float):
            changes[f.name] = value * k
        elif isinstance(value, tuple) and all(isinstance(v, float) for v in value):
            changes[f.name] = tuple(v * k for v in value)
    return dataclasses.replace(params, **changes)


#: The vehicles built from the two parameter sets under test (other catalog vehicles, e.g.
#: Fossen's, have cases in the matrix but are not part of this test).
PARAM_VEHICLES = ("odyssey4", "odyssey4-twin", "csad")


def _vehicle_name(case: Any) -> str:
    return str(dict(case.options).get("vehicle", "odyssey4"))


def cases_under_test() -> list[Any]:
    """The regression-matrix cases on :data:`PARAM_VEHICLES`."""
    from odyssey_sim.studies.regression import CASES

    return [c for c in CASES if _vehicle_name(c) in PARAM_VEHICLES]


def _spec(name: str, signs: tuple[int, int, int] | None) -> Any:
    from odyssey_sim.vehicles.catalog import default_parameters, get_vehicle, rebuild

    nominal = get_vehicle(name)
    if signs is None:
        return nominal
    return rebuild(nominal, perturbed(default_parameters(name), signs))


def _job(job: tuple[str, Any, Any]) -> dict[str, Any] | None:
    """One run: ``("case", case, signs)`` -> metrics (with and without the dwell), or
    ``("ref", (vehicle, scenario, duration, seed, held), signs)`` -> reference metrics."""
    from odyssey_sim.closed_loop.metrics import compute_metrics
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    kind, what, signs = job
    if kind == "ref":
        name, scenario, duration, seed, held = what
        return V.ideal_reference(
            _spec(name, signs), scenario, duration=duration, seed=seed, held=held
        )
    case = what
    options = dict(case.options)
    options["vehicle"] = _spec(_vehicle_name(case), signs)
    kwargs: dict[str, Any] = {"seed": case.seed, "duration": case.duration_s}
    if case.estimator != "truth":
        kwargs["estimator"] = case.estimator
    controller = make_controller(case.controller, **options)
    result = run_closed_loop(controller, case.scenario, **kwargs)
    traj = result.trajectory
    nodwell = compute_metrics(
        traj,
        controller.name,
        controller.cycle_s,
        diverged=result.diverged,
        held=traj.meta["held_dofs"],
        settle_dwell=0.0,
    )
    # peak |x| over the dwell window at the end, as a fraction of the band half-width
    t = traj.t
    window = t >= t[-1] - float(result.metrics["settle_dwell_s"])
    peaks = {}
    for dof in traj.meta["held_dofs"]:
        x = traj.pose[:, POSE_NAMES.index(dof)]
        peaks[dof] = float(np.max(np.abs(x[window]))) / DEFAULT_BAND.width(dof, x[0])
    return {"metrics": result.metrics, "nodwell": nodwell, "tail_peak": peaks}


def margin(run: dict[str, Any], ref: dict[str, Any] | None) -> float:
    """Relative distance of a run's verdict from flipping (inf if it cannot, e.g. diverged).

    Per criterion a distance ``d`` from its threshold: the effort ratio ``|E - k| / k``; per
    held DOF, with ``p`` its peak ``|x|`` over the dwell window at the end in band
    half-widths and ``s`` its time in band at the end (``T - T_s``, ``T_s`` the settling time
    without the dwell), ``min(|1 - p|, (s - T_d) / T_d)`` when it counts as settled, else
    ``p - 1`` (still outside) or ``(T_d - s) / T_d`` (entered too late). An acceptable run
    flips when any criterion does (``min d``), an unacceptable one only when every failing
    criterion does (``max d`` over those).
    """
    metrics, nodwell = run["metrics"], run["nodwell"]
    if metrics["diverged"]:
        return math.inf
    dwell = float(metrics["settle_dwell_s"])
    duration = float(metrics["duration_s"])
    passing: list[float] = []
    failing: list[float] = []
    for dof, ts in metrics["settling_time_s"].items():
        p = run["tail_peak"][dof]
        t0 = nodwell["settling_time_s"][dof]
        inband = (duration - t0) if t0 is not None else 0.0
        if ts is not None:
            passing.append(min(abs(1.0 - p), (inband - dwell) / dwell))
        elif p > 1.0:
            failing.append(p - 1.0)
        else:
            failing.append((dwell - inband) / dwell)
    if ref is not None:
        ratio = metrics["thrust_effort_Ns"] / ref["thrust_effort_Ns"]
        d = abs(ratio - V.EFFORT_FACTOR) / V.EFFORT_FACTOR
        (passing if ratio <= V.EFFORT_FACTOR else failing).append(d)
    if failing:
        return max(failing)
    return min(passing, default=math.inf)


def test_groups_cover_the_coefficients() -> None:
    from odyssey_sim.vehicles.catalog import default_parameters

    seen = {g: 0 for g in GROUPS}
    for name in ("odyssey4", "csad"):
        for f in dataclasses.fields(default_parameters(name)):
            if f.name not in ENVIRONMENT:
                seen[group_of(f.name)] += 1
    assert group_of("m_qdot") == group_of("a35") == group_of("mass") == "inertia"
    assert group_of("m_qq") == group_of("zeta_roll") == group_of("fin_drag_coefficient")
    assert group_of("m_qq") == "damping"
    assert group_of("bg") == group_of("max_thrust") == group_of("thrust_time_constant") == "rest"
    assert all(n > 5 for n in seen.values()), seen
    p = default_parameters("csad")
    q = perturbed(p, (1, -1, 1))
    assert q.mass == pytest.approx(1.01 * p.mass) and q.zeta_roll == pytest.approx(
        0.99 * p.zeta_roll
    )
    assert q.thruster_x[0] == pytest.approx(1.01 * p.thruster_x[0]) and q.rho == p.rho


def sensitivity(workers: int | None = None) -> dict[str, Any]:
    """Run the design; per case the nominal verdict, its margin, and the flips."""
    from odyssey_sim.studies.parallel import parallel_map

    cases = cases_under_test()
    rows: tuple[tuple[int, int, int] | None, ...] = (None, *SIGN_ROWS)
    refs = sorted(
        {
            (_vehicle_name(c), c.scenario, c.duration_s, c.seed)
            for c in cases
            if _vehicle_name(c) != "csad"  # no direct LQR for the surface vessel
        }
    )
    jobs: list[tuple[str, Any, Any]] = []
    for signs in rows:
        jobs += [("case", c, signs) for c in cases]
        jobs += [("ref", (*r, None), signs) for r in refs]
    results = parallel_map(_job, jobs, workers=workers, label="±1 % verdicts")
    by: dict[tuple[Any, ...], Any] = {}
    for (kind, what, signs), res in zip(jobs, results, strict=True):
        key = what.name if kind == "case" else what[:4]
        by[(kind, key, signs)] = res

    def judged(case: Any, signs: Any) -> tuple[V.Verdict, float]:
        run = by[("case", case.name, signs)]
        held = set(run["metrics"]["settling_time_s"])
        ref = by.get(
            ("ref", (_vehicle_name(case), case.scenario, case.duration_s, case.seed), signs)
        )
        if ref is not None and not held <= set(ref["settling_time_s"]):
            ref = None
        return V.verdict(run["metrics"], ref), margin(run, ref)

    flips: dict[str, list[Any]] = {}
    margins: dict[str, float] = {}
    nominal_verdicts: dict[str, V.Verdict] = {}
    perturbed_verdicts: dict[str, list[V.Verdict]] = {}
    for case in cases:
        nominal, margins[case.name] = judged(case, None)
        nominal_verdicts[case.name] = nominal
        for signs in SIGN_ROWS:
            v, _ = judged(case, signs)
            perturbed_verdicts.setdefault(case.name, []).append(v)
            if v.acceptable != nominal.acceptable:
                flips.setdefault(case.name, []).append((signs, v.reasons))
    return {
        "nominal": nominal_verdicts,
        "perturbed": perturbed_verdicts,
        "margins": margins,
        "flips": flips,
    }


def test_one_percent_flips_no_verdict() -> None:
    out = sensitivity()
    flips, margins = out["flips"], out["margins"]
    unexpected = {k: v for k, v in flips.items() if k not in BOUNDARY}
    assert not unexpected, (unexpected, margins)
    # the list is not stale: each named case is near a threshold, or flips here
    stale = [
        k
        for k in BOUNDARY
        if not (margins[k] <= BOUNDARY_FRACTION or (k in FLIPPING and k in flips))
    ]
    assert not stale, (stale, margins, flips)
