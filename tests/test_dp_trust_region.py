"""The DP baseline stays inside the validity of its linearisation and keeps sectors on the
*delivered* angle.

* The allocation QP is linearised about the current unit angles; a trust region bounds every
  step's turn (``TRUST_REGION_RAD``) besides the rate limit, and the linearisation's error
  grows as ``Δα / 2`` of the predicted force change (checked here against the exact chord).
* Forbidden sectors are widened by what the unit's servo can overrun (rate limit times its
  velocity-servo time constant), so the angle MuJoCo delivers never enters one.
* Monotone over a drive sweep: a faster drive never makes dp-allocation worse.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.linear.allocation import (
    TRUST_REGION_RAD,
    AllocationProblem,
    constrained,
    in_sector,
)
from odyssey_sim.registry import make_controller
from odyssey_sim.studies.timescale import slowed
from odyssey_sim.vehicles.catalog import get_vehicle


def _one_unit_problem(rate_limit: float, sectors=(), margin: float = 0.0) -> AllocationProblem:
    # one unit pushing in the (X, Z) plane: t(α) = (cos α, sin α)
    return AllocationProblem(
        unit_cols=(np.eye(2),),
        fixed_cols=np.zeros((2, 0)),
        unit_limits=np.array([100.0]),
        fixed_limits=np.zeros(0),
        rate_limits=np.array([rate_limit]),
        sectors=(tuple(sectors),),
        sector_margins=np.array([margin]),
    )


def test_linearisation_error_grows_as_half_the_turn():
    # |e^{iΔ} - 1 - iΔ| / |iΔ| -> Δ/2: the reason for the trust region's size
    for delta in (0.01, 0.05, TRUST_REGION_RAD):
        chord = np.array([math.cos(delta) - 1.0, math.sin(delta)])
        tangent = np.array([0.0, delta])
        rel = np.linalg.norm(chord - tangent) / delta
        assert rel == pytest.approx(delta / 2, rel=0.01)
    assert TRUST_REGION_RAD / 2 <= 0.05  # 5 % at the trust region's edge


@pytest.mark.parametrize("rate_limit", [1.0, 12.566, 628.0])
def test_every_step_turns_at_most_the_trust_region_and_the_rate_limit(rate_limit):
    problem = _one_unit_problem(rate_limit)
    dt = 0.02
    # a demand at right angles to the unit: it wants to turn by π/2 at once
    _, dalpha = constrained(
        problem, np.array([0.0, 50.0]), np.array([0.0]), np.array([10.0]), dt,
        trust_region=TRUST_REGION_RAD,
    )  # fmt: skip
    bound = min(rate_limit * dt, TRUST_REGION_RAD)
    assert abs(dalpha[0]) <= bound + 1e-9
    assert abs(dalpha[0]) == pytest.approx(bound, rel=1e-6)  # it does use what it may


def test_widened_sector_keeps_the_step_short_of_the_margin():
    margin = 0.05
    problem = _one_unit_problem(100.0, sectors=[(0.3, 0.6)], margin=margin)
    _, dalpha = constrained(
        problem, np.array([0.0, 50.0]), np.array([0.0]), np.array([10.0]), 0.02,
        trust_region=math.pi,
    )  # fmt: skip
    assert dalpha[0] <= 0.3 - margin + 1e-9


def _depth(angle: float, sector: tuple[float, float]) -> float:
    lo, hi = sector
    if not in_sector(angle, sector):
        return 0.0
    return min((angle - lo) % (2 * math.pi), (hi - angle) % (2 * math.pi))


@pytest.mark.slow
def test_delivered_angle_never_enters_a_sector_on_csad():
    # three sectors of ±10° centred on the angles three units point at a third into the run
    # without sectors: angles the allocation wants, so the sectors bind
    free = run_closed_loop(make_controller("dp-allocation", vehicle="csad"), "surface-dp")
    tr = free.trajectory
    mid = len(tr) // 3
    sectors = []
    for j in (0, 2, 4):
        a = float(tr.unit_angle[mid, j])
        sectors.append((tr.unit_names[j], a - math.radians(10), a + math.radians(10)))
    run = run_closed_loop(
        make_controller("dp-allocation", vehicle="csad", forbidden_sectors=tuple(sectors)),
        "surface-dp",
    )
    traj = run.trajectory
    for name, lo, hi in sectors:
        j = traj.unit_names.index(name)
        depths = [_depth(float(a), (lo, hi)) for a in traj.unit_angle[:, j]]
        assert max(depths) == 0.0, f"{name} entered its sector by {math.degrees(max(depths))}°"
    # the same sectors without the servo margin: the delivered angle does enter (the margin
    # is what keeps it out, not luck)
    bare = run_closed_loop(
        make_controller(
            "dp-allocation", vehicle="csad", forbidden_sectors=tuple(sectors), sector_margin=0.0
        ),
        "surface-dp",
    )
    deepest = max(
        _depth(float(a), (lo, hi))
        for name, lo, hi in sectors
        for a in bare.trajectory.unit_angle[:, bare.trajectory.unit_names.index(name)]
    )
    assert deepest > 0.0
    assert all(v is not None for v in run.metrics["settling_time_s"].values())


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", ["odyssey4", "odyssey4-twin", "csad"])
def test_a_faster_drive_never_makes_dp_allocation_worse(vehicle):
    spec = get_vehicle(vehicle)
    scenario = spec.default_scenario
    results = []
    for factor in (1.0, 5.0, 50.0):
        ctrl = make_controller("dp-allocation", vehicle=slowed(vehicle, factor))
        results.append(run_closed_loop(ctrl, scenario).metrics)
    for slower, faster in zip(results, results[1:], strict=False):
        # the integral errors of every DOF: robust where a settling time is not (Odyssey IV's
        # theta holds at about its 0.1 deg band, so "settled" flips with a few per cent of the
        # weights: docs/findings.md §14)
        for dof, iae in slower["iae"].items():
            assert faster["iae"][dof] <= 1.05 * iae, (dof, faster["iae"], slower["iae"])
        assert faster["thrust_effort_Ns"] <= 1.02 * slower["thrust_effort_Ns"]
        if all(v is not None for v in slower["settling_time_s"].values()):
            assert all(v is not None for v in faster["settling_time_s"].values()), faster
            worst_slow = max(slower["settling_time_s"].values())
            worst_fast = max(faster["settling_time_s"].values())
            assert worst_fast <= 1.05 * worst_slow
    if vehicle != "odyssey4":
        assert all(v is not None for v in results[0]["settling_time_s"].values()), results[0]
