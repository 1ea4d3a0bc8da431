"""The verdict: settled with the dwell, not diverged, effort within k x the ideal reference."""

from __future__ import annotations

import json
import math

import pytest

from odyssey_sim.closed_loop import verdict as V
from odyssey_sim.closed_loop.metrics import acceptable as settling_acceptable
from odyssey_sim.errors import InputError


def _m(effort: float = 300.0, peak: float = 150.0, diverged: bool = False, **ts: object) -> dict:
    times = {"X": 5.0, "Z": 6.0, "theta": 7.0}
    times.update(ts)
    return {
        "settling_time_s": times,
        "diverged": diverged,
        "thrust_effort_Ns": effort,
        "peak_thrust_N": peak,
        "duration_s": 30.0,
    }


REF = _m(effort=200.0, peak=100.0)


def test_effort_factor_is_two() -> None:
    # the documented bound: pi/2 (four levels per turn, worst direction) rounded up
    assert V.EFFORT_FACTOR == 2.0 and math.ceil(math.pi / 2) == V.EFFORT_FACTOR


def test_acceptable_run() -> None:
    v = V.verdict(_m(), REF)
    assert v.acceptable and v.effort_checked and v.reasons == ()
    assert v.effort_ratio == pytest.approx(1.5) and v.peak_ratio == pytest.approx(1.5)
    assert v.settled == {"X": True, "Z": True, "theta": True}
    json.dumps(v.as_dict(), allow_nan=False)


@pytest.mark.parametrize(
    ("metrics", "reason"),
    [
        (_m(theta=None), "not settled"),
        (_m(diverged=True), "diverged"),
        (_m(effort=400.01), "effort"),
        (_m(effort=None), "no finite effort"),
    ],
)
def test_unacceptable_runs(metrics: dict, reason: str) -> None:
    v = V.verdict(metrics, REF)
    assert not v.acceptable and not V.acceptable(metrics, REF)
    assert any(reason in r for r in v.reasons), v.reasons


def test_effort_bound_is_inclusive_and_adjustable() -> None:
    assert V.acceptable(_m(effort=400.0), REF)  # exactly 2x
    assert not V.acceptable(_m(effort=400.0), REF, effort_factor=1.5)
    assert V.acceptable(_m(effort=700.0), REF, effort_factor=4.0)
    for bad in (0.0, -1.0, math.nan, math.inf, True, "2"):
        with pytest.raises(InputError):
            V.verdict(_m(), REF, effort_factor=bad)  # type: ignore[arg-type]


def test_without_reference_is_the_settling_rule() -> None:
    for m in (_m(), _m(theta=None), _m(diverged=True), _m(effort=1e6)):
        v = V.verdict(m, None)
        assert not v.effort_checked and v.effort_ratio is None
        assert v.acceptable == settling_acceptable(m)


def test_bad_metrics() -> None:
    for bad in (None, {}, {"settling_time_s": {}}, {"settling_time_s": 3.0}):
        with pytest.raises(InputError):
            V.verdict(bad, REF)  # type: ignore[arg-type]


def test_reference_is_cached_per_key(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple] = []

    def fake(vehicle, scenario, duration, seed):
        calls.append((vehicle, scenario, duration, seed))
        return {"settling_time_s": {"X": 1.0, "Z": 1.0, "theta": 1.0}, "thrust_effort_Ns": 1.0}

    V.clear_reference_cache()
    monkeypatch.setattr(V, "_run_reference", fake)
    try:
        a = V.ideal_reference("odyssey4", "default", duration=30.0, seed=0)
        b = V.ideal_reference("odyssey4", "default", duration=30, seed=0)
        assert a is b and len(calls) == 1
        V.ideal_reference("odyssey4", "default", duration=30.0, seed=1)
        V.ideal_reference("odyssey4", "current", duration=30.0, seed=0)
        V.ideal_reference("odyssey4-twin", "default", duration=30.0, seed=0)
        assert len(calls) == 4
        # a reference that does not hold every DOF of the judged run is no reference
        assert V.ideal_reference("odyssey4", "default", held=["X", "Y"]) is None
        assert V.ideal_reference("odyssey4", "default", held=["X", "theta"]) is a
        assert len(calls) == 4
        with pytest.raises(InputError):
            V.ideal_reference(3.0)  # type: ignore[arg-type]
        with pytest.raises(InputError):
            V.ideal_reference("odyssey4", seed=1.5)  # type: ignore[arg-type]
    finally:
        V.clear_reference_cache()


def test_perturbed_spec_is_its_own_key() -> None:
    from odyssey_sim.vehicles.catalog import default_parameters, get_vehicle, rebuild

    nominal = get_vehicle("odyssey4")
    params = default_parameters("odyssey4")
    same = rebuild(nominal, params)
    heavier = rebuild(nominal, params.replace(mass=params.mass * 1.01))
    assert V._vehicle_key(same) == V._vehicle_key(nominal)
    assert V._vehicle_key(heavier) != V._vehicle_key(nominal)


def test_real_reference_and_judge() -> None:
    """The direct LQR on odyssey4's ideal wrench is its own reference (ratio 1); csad has none."""
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    V.clear_reference_cache()
    ref = V.ideal_reference("odyssey4", "default", duration=30.0, seed=0)
    assert ref is not None and ref["controller"] == "direct-lqr" and not ref["diverged"]
    run = run_closed_loop(make_controller("direct-lqr"), "default", duration=30.0).metrics
    v = V.judge(run, "odyssey4", "default")
    assert v.effort_ratio == pytest.approx(1.0, rel=1e-12) and v.acceptable
    assert V.ideal_reference("csad", "surface-dp", duration=60.0) is None
    V.clear_reference_cache()
