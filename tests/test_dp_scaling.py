"""dp-allocation at every scale: Froude-scaled Bryson weights, a scale-free allocation QP, the
thrust-lag bound on the vessel loop, integral action, and each vehicle's own defaults."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from odyssey_sim.controllers import dp_allocation as dp
from odyssey_sim.linear.allocation import QPWeights, constrained, thrust_weights
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.catalog import get_vehicle


def test_bryson_maxima_are_the_stated_ones_at_2_m_and_froude_scaled_elsewhere():
    """At 2 m the constants themselves; at ``L = 2 s``: lengths x s, speeds x sqrt(s)
    (``u / sqrt(g L)`` kept), angular rates / sqrt(s) (time x sqrt(s)), angles kept."""
    ref = dp.bryson_maxima(2.0)
    assert (ref.position, ref.angle, ref.speed, ref.angular_rate, ref.moment_arm) == (
        dp.POSITION_MAX_M,
        dp.ANGLE_MAX_RAD,
        dp.RATE_MAX,
        dp.RATE_MAX,
        dp.MOMENT_ARM_M,
    )
    s = 76.2 / 2.0
    b = dp.bryson_maxima(76.2)
    assert b.position == pytest.approx(0.1 * s) and b.moment_arm == pytest.approx(s)
    assert b.speed == pytest.approx(0.1 * math.sqrt(s))
    assert b.angular_rate == pytest.approx(0.1 / math.sqrt(s))
    assert b.angle == ref.angle
    # Froude number of the speed maximum and the rate maximum in body lengths are kept
    assert b.speed / math.sqrt(76.2) == pytest.approx(ref.speed / math.sqrt(2.0))
    assert b.angular_rate * math.sqrt(76.2) == pytest.approx(ref.angular_rate * math.sqrt(2.0))


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
@pytest.mark.parametrize("vehicle", ["csad", "odyssey4-twin"])
def test_the_allocation_qp_is_scale_free(vehicle, solver):
    """Every thruster limit, the wrench and its normalisation times k = 1e5 (a lab model's
    newtons to a ship's): the thrusts come out times k and the turns identical — the thrust
    penalty is relative to each limit, and the QP is solved in relative thrusts (in newtons
    the solvers' absolute tolerances lose it: osqp at k = 1e3, daqp at 1e5)."""
    c = make_controller("dp-allocation", vehicle=vehicle)
    p = c.problem
    rng = np.random.default_rng(3)
    angles = rng.uniform(-math.pi, math.pi, p.k)
    thrusts = 0.2 * p.unit_limits * rng.uniform(-1, 1, p.k)
    tau = c.basis @ (c.basis.T @ (0.1 * c.tau_scale * rng.normal(size=c.tau_scale.size)))
    base = constrained(
        p, tau, angles, thrusts, c.update_period, tau_scale=c.tau_scale, solver=solver
    )
    k = 1e5
    big = dataclasses.replace(p, unit_limits=p.unit_limits * k, fixed_limits=p.fixed_limits * k)
    scaled = constrained(
        big, tau * k, angles, thrusts * k, c.update_period, tau_scale=c.tau_scale * k, solver=solver
    )
    np.testing.assert_allclose(
        scaled[0], base[0] * k, rtol=1e-5, atol=1e-6 * k * p.unit_limits.max()
    )
    np.testing.assert_allclose(scaled[1], base[1], atol=1e-6)


def test_thrust_weights_are_relative_to_each_limit():
    w = thrust_weights(0.1, np.array([1.5, 200.0, 0.0]))
    np.testing.assert_allclose(w, [0.1 / 1.5**2, 0.1 / 200.0**2, 0.1])
    assert QPWeights().thrust == pytest.approx(1e-4 * QPWeights().slack)


@pytest.mark.parametrize(
    "vehicle, options", [("otter", {}), ("odyssey4", {"dofs": "all"}), ("supply", {})]
)
def test_the_vessel_loop_stays_below_the_thrust_lag(vehicle, options):
    """Every closed-loop pole within ``tan(30 deg) / T`` of the thrusters' lag ``T``; the bound
    is what slowed it (without it the fastest pole is beyond it)."""
    c = make_controller("dp-allocation", vehicle=vehicle, **options)
    lag = max(t.time_constant for t in c.vehicle.all_thrusters)
    cap = math.tan(math.radians(30.0)) / lag
    assert np.max(np.abs(c.lqr.poles)) <= cap * 1.001
    free = make_controller("dp-allocation", vehicle=vehicle, lag_phase_deg=90.0, **options)
    assert free.lag_factor == 1.0
    if c.lag_factor > 1.0:
        assert np.max(np.abs(free.lqr.poles)) > cap


def test_the_integral_never_asks_for_more_than_the_actuators_make():
    """Anti-windup: after any error history the integral's wrench ``U K_i z`` is within the
    actuators' reach on every DOF."""
    c = make_controller("dp-allocation", vehicle="supply")
    assert c.integral_time is not None
    c._z = np.zeros(len(c.held_dofs))
    for _ in range(1000):
        c._integrate(np.array([50.0, -80.0, 0.5]))
    share = np.abs(c.basis @ (c.K_i @ c._z))
    assert np.all(share <= c.reach * (1 + 1e-9))
    assert np.max(share / c.reach) == pytest.approx(1.0)


def test_a_vehicles_own_options_come_with_its_own_controller():
    """``make_controller`` applies the vehicle's ``default_controller_options`` under the
    caller's, only for its ``default_controller``."""
    v = get_vehicle("supply")
    assert v.default_controller == "dp-allocation"
    assert dict(v.default_controller_options) == {"integral": True}
    assert make_controller("dp-allocation", vehicle="supply").integral_time is not None
    assert make_controller("dp-allocation", vehicle="supply", integral=False).integral_time is None
    assert make_controller("dp-allocation", vehicle="csad").integral_time is None
    assert get_vehicle("odyssey4").default_controller == "split-zoh"


@pytest.mark.slow
def test_integral_action_removes_the_supply_vessels_current_offset():
    """In the ship-dp current the proportional loop keeps a steady offset the integral
    removes: final position errors with integral action are a fraction of those without
    (300 s, the pseudo-inverse allocation at 10 Hz, ample for a loop below 0.4 rad/s: what is
    tested is the vessel loop; the QP at 50 Hz runs in the regression cases)."""
    from odyssey_sim.closed_loop.build import RunOptions
    from odyssey_sim.closed_loop.runner import run

    out = {}
    for integral in (False, True):
        c = make_controller(
            "dp-allocation",
            vehicle="supply",
            integral=integral,
            allocation="pinv",
            control_rate_hz=10.0,
        )
        options = RunOptions(scenario="ship-dp", vehicle="supply", duration=300.0)
        out[integral] = run(c, options).metrics
    for dof in ("X", "Y"):
        assert abs(out[True]["final_error"][dof]) < 0.3 * abs(out[False]["final_error"][dof])


@pytest.mark.slow
def test_six_dof_station_keeping_settles_every_dof_with_dp_allocation():
    """odyssey4 ``dofs=all`` on ``station-keeping``: every DOF settles, roll included (the
    pair's differential thrust; the lag bound keeps roll's pole below the 68 ms lag)."""
    from odyssey_sim.closed_loop.runner import run_closed_loop

    m = run_closed_loop(make_controller("dp-allocation", dofs="all"), "station-keeping").metrics
    assert set(m["settling_time_s"]) == {"X", "Y", "Z", "phi", "theta", "psi"}
    assert all(v is not None for v in m["settling_time_s"].values()), m["settling_time_s"]


#: Vehicles whose own controller on their own scenario is a regression case already (its
#: baseline's settling times are compared, a status flip is a regression): not run twice.
IN_REGRESSION = {"supply": "dp-allocation-supply", "semisub": "dp-allocation-semisub"}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["odyssey4", "odyssey4-twin", "csad", "otter", "remus100"])
def test_every_vehicle_holds_its_dofs_with_its_own_controller_and_scenario(name):
    """What ``odyssey-sim run --vehicle V`` runs: the vehicle's default controller (with its
    options) on its default scenario settles every held DOF, with the dwell."""
    from odyssey_sim.closed_loop.build import RunOptions
    from odyssey_sim.closed_loop.runner import run
    from odyssey_sim.vehicles.catalog import vehicle_names

    assert name in vehicle_names()
    v = get_vehicle(name)
    c = make_controller(v.default_controller, vehicle=name)
    m = run(c, RunOptions(scenario=v.default_scenario, vehicle=name)).metrics
    assert not m["diverged"]
    assert set(m["settling_time_s"]) == set(v.held_dofs)
    assert all(t is not None for t in m["settling_time_s"].values()), m["settling_time_s"]


def test_the_catalog_is_covered_by_the_station_keeping_test():
    """Every catalog vehicle is run by the test above or is a regression case that runs its
    own controller, with its own options, on its own scenario, and settles every held DOF."""
    import json

    from odyssey_sim.resources import baseline_dir
    from odyssey_sim.studies.regression import select_cases
    from odyssey_sim.vehicles.catalog import vehicle_names

    covered = {"odyssey4", "odyssey4-twin", "csad", "otter", "remus100", *IN_REGRESSION}
    assert set(vehicle_names()) == covered
    for name, case_name in IN_REGRESSION.items():
        v, (case,) = get_vehicle(name), select_cases([case_name])
        assert case.controller == v.default_controller and case.scenario == v.default_scenario
        assert dict(case.options) == {"vehicle": name, **dict(v.default_controller_options)}
        baseline = json.loads((baseline_dir() / f"{case_name}.json").read_text())
        times = baseline["metrics"]["settling_time_s"]
        assert set(times) == set(v.held_dofs) and all(t is not None for t in times.values())


def test_an_integral_the_actuators_cannot_drive_is_refused_naming_the_option():
    """The Otter's pitch moment comes only with its surge force (the propellers' line below
    the CG): held with yaw, the integral of its error cannot be stabilised; the refusal names
    ``integral`` and the way out, and without it the vessel LQR designs."""
    from odyssey_sim.errors import InputError

    with pytest.raises(InputError, match="^integral: vehicle 'otter'.*set integral=false") as info:
        make_controller("dp-allocation", vehicle="otter", dofs="theta,psi")
    assert info.value.parameter == "integral"
    make_controller("dp-allocation", vehicle="otter", dofs="theta,psi", integral=False)
