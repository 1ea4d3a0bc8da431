"""dp-allocation: the allocation maths (pseudo-inverse, constrained QP) and closed loops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.linear.allocation import (
    SOLVERS,
    constrained,
    in_sector,
    pseudo_inverse,
    sector_bounds,
)
from odyssey_sim.registry import make_controller


def _extended_wrench(problem, levels, angles) -> np.ndarray:
    k = problem.k
    tau = sum(
        levels[j] * (cols[:, 0] * math.cos(angles[j]) + cols[:, 1] * math.sin(angles[j]))
        for j, cols in enumerate(problem.unit_cols)
    )
    return tau + problem.fixed_cols @ levels[k:]


def test_pseudo_inverse_meets_a_reachable_wrench() -> None:
    c = make_controller("dp-allocation", vehicle="csad")
    tau = np.array([1.0, -0.5, 0.3])
    levels, angles = pseudo_inverse(c.problem, tau)
    np.testing.assert_allclose(_extended_wrench(c.problem, levels, angles), tau, atol=1e-12)


@pytest.mark.parametrize("solver", SOLVERS)
def test_constrained_respects_rate_and_thrust_limits(solver: str) -> None:
    c = make_controller("dp-allocation", vehicle="csad")
    P = c.problem
    angles, thrusts = np.linspace(0, 2, P.k), np.full(P.k, 0.5)
    tau = np.array([50.0, 0.0, 0.0])  # far beyond the six 1.5 N units: limits bind
    levels, dalpha = constrained(P, tau, angles, thrusts, 0.02, solver=solver)
    assert np.all(np.abs(levels[: P.k]) <= P.unit_limits + 1e-7)
    assert np.all(np.abs(dalpha) <= P.rate_limits * 0.02 + 1e-7)


def test_solvers_agree() -> None:
    c = make_controller("dp-allocation", vehicle="csad")
    P = c.problem
    angles, thrusts = np.array([0.1, 1.0, 2.0, -1.0, 3.0, 0.5]), np.full(P.k, 0.3)
    tau = np.array([1.0, 0.5, -0.2])
    out = {s: constrained(P, tau, angles, thrusts, 0.02, solver=s) for s in SOLVERS}
    # the two exact methods (active set, BVLS) agree; OSQP's ADMM stops ~1e-3 N away
    np.testing.assert_allclose(out["scipy"][0], out["daqp"][0], atol=1e-7)
    np.testing.assert_allclose(out["scipy"][1], out["daqp"][1], atol=1e-7)
    np.testing.assert_allclose(out["osqp"][0], out["daqp"][0], atol=3e-3)


def test_small_wrench_within_reach_is_met_at_the_current_angles() -> None:
    # a wrench the units can give without turning is met to the slack's accuracy
    c = make_controller("dp-allocation", vehicle="csad")
    P = c.problem
    angles = np.zeros(P.k)
    tau = np.array([2.0, 0.0, 0.0])  # all units point forward: pure surge
    levels, dalpha = constrained(P, tau, angles, np.zeros(P.k), 0.02, tau_scale=c.tau_scale)
    np.testing.assert_allclose(_extended_wrench(P, levels, angles + dalpha), tau, atol=0.05)


def test_forbidden_sector_bounds_stop_at_the_edges() -> None:
    sector = (1.0, 2.0)
    lo, hi = sector_bounds(0.5, [sector], reach=3.0)
    assert hi == pytest.approx(0.5) and lo == -3.0  # positive turn stops at the edge 1.0
    lo, hi = sector_bounds(2.5, [sector], reach=3.0)
    assert lo == pytest.approx(-0.5) and hi == 3.0
    assert in_sector(1.5 + 2 * math.pi, sector) and not in_sector(0.9, sector)


def test_odyssey4_wrench_basis_is_two_dimensional() -> None:
    # one unit gives (u_U, u_V) at its axis: pitch moment is not independent (rank 2 of 3)
    assert make_controller("dp-allocation").basis.shape == (3, 2)
    assert make_controller("dp-allocation", vehicle="csad").basis.shape == (3, 3)


@pytest.mark.slow
@pytest.mark.parametrize("allocation", ["qp", "pinv"])
def test_twin_holds_station(allocation: str) -> None:
    from odyssey_sim.closed_loop.runner import run_closed_loop

    c = make_controller("dp-allocation", vehicle="odyssey4-twin", allocation=allocation)
    r = run_closed_loop(c, "default", duration=20.0)
    assert not r.diverged
    assert all(v is not None for v in r.metrics["settling_time_s"].values())


# ---- vehicles dp-allocation can or cannot use: one InputError line, never a NumPy error -------
def _variant(name: str, **changes):
    import dataclasses

    from odyssey_sim.vehicles.catalog import get_vehicle

    return dataclasses.replace(get_vehicle("odyssey4"), name=name, **changes)


@pytest.mark.parametrize("vehicle", ["odyssey4", "odyssey4-twin", "csad"])
def test_every_catalog_vehicle_gets_a_stable_vessel_loop(vehicle: str) -> None:
    c = make_controller("dp-allocation", vehicle=vehicle)
    A_cl = c.model.A - c.model.force_input @ c.basis @ c.K
    assert np.max(np.linalg.eigvals(A_cl).real) < 0.0


def test_a_vehicle_without_azimuth_units_is_refused_in_one_line() -> None:
    """Odyssey IV without its vectored pair: the cross-body pair cannot push X, Z or pitch."""
    from odyssey_sim.errors import InputError

    spec = _variant("no-units", azimuth_units=())
    with pytest.raises(InputError, match="^dofs X,Z,theta: no actuator of vehicle 'no-units'") as e:
        make_controller("dp-allocation", vehicle=spec)
    assert e.value.parameter == "dofs" and "\n" not in str(e.value)


def test_a_vehicle_without_thrusters_is_refused_in_one_line() -> None:
    from odyssey_sim.errors import InputError

    spec = _variant("bare", azimuth_units=(), fixed_thrusters=())
    for dofs in (None, "Y,psi", "all"):
        with pytest.raises(InputError, match="no actuator of vehicle 'bare' acts on any"):
            make_controller("dp-allocation", vehicle=spec, dofs=dofs)


def test_only_fixed_thrusters_hold_what_they_reach() -> None:
    """The cross-body pair alone holds sway and yaw (two thrusters, two DOFs: U = I)."""
    spec = _variant("cross-only", azimuth_units=(), held_dofs=("Y", "psi"))
    c = make_controller("dp-allocation", vehicle=spec)
    assert c.basis.shape == (2, 2) and c.unit_names == ()
    A_cl = c.model.A - c.model.force_input @ c.basis @ c.K
    assert np.max(np.linalg.eigvals(A_cl).real) < 0.0
    # the update law runs with no unit at all
    from odyssey_sim.interfaces import Measurement

    m = Measurement(
        t=0.0,
        state=np.zeros(6),
        pose=np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.1]),
        pose_rate=np.zeros(6),
    )
    cmd = c.update(m)
    assert cmd.units == {} and set(cmd.fixed) == {"cross_bow", "cross_stern"}
    assert any(abs(f) > 0 for f in cmd.fixed.values())
