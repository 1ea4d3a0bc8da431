"""What REMUS 100's fins and propeller applied, in the trajectory and its metrics: the
trajectory's propeller thrust and fin lift against Fossen's formulas at the logged state, the
same in both step implementations, whatever is logged and however the run is observed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.remus100 import DEFAULT_REMUS100_PARAMS as RP

FIELDS = ("control_actual", "control_force", "control_force_vector", "applied_force")


@pytest.fixture(scope="module")
def controller():
    return make_controller("transit-lqr", vehicle="remus100")


@pytest.fixture(scope="module")
def run(controller):
    return run_closed_loop(controller, "transit", duration=4.0)


def _flow_at_co(nu: np.ndarray) -> np.ndarray:
    """Body velocity (Fossen frame) of CO, ``r_g`` above it: ``v + w x (-r_g)``."""
    return nu[:3] + np.cross(nu[3:], -np.array(RP.cg))


def test_propeller_thrust_is_fossens_formula_at_the_logged_state(run):
    # Fossen's remus100.py: n = rpm / 60, V_a = 0.944 U, X_prop = rho D^4 (K_T0 |n| n +
    # (K_Tmax - K_T0) / J_max (V_a / D) |n|) for n > 0, tau_X = (1 - t) X_prop. Row j holds the
    # step that ended there, computed by the plant from the state at its start (row j - 1).
    traj = run.trajectory
    col = traj.control_names.index("propeller")
    rows = [2, 100, 500, 1000, len(traj) - 1]  # row 1: the shaft starts at rest
    d = RP.propeller_diameter
    for j in rows:
        u = float(np.linalg.norm(_flow_at_co(traj.nu[j - 1])))
        n = traj.control_actual[j, col] / 60.0
        assert n > 0
        slope = (RP.kt_max - RP.kt_0) / RP.advance_ratio_max
        x_prop = RP.rho * d**4 * (RP.kt_0 * abs(n) * n + slope * (0.944 * u / d) * abs(n))
        expected = (1.0 - RP.thrust_deduction) * x_prop
        assert traj.control_force[j, col] == pytest.approx(expected, rel=1e-12)
        np.testing.assert_allclose(
            traj.control_force_vector[j, col], [expected, 0.0, 0.0], rtol=1e-12, atol=1e-12
        )
    # a thrust of the size that drives the hull at 2.5 m/s: some tens of newtons
    assert 20.0 < traj.control_force[-1, col] < 60.0


def test_fin_lift_is_fossens_formula_at_the_logged_state(run):
    # Y_r = -1/2 rho U_rh^2 A_r C_L delta_r with U_rh^2 = u^2 + v^2 (at CO), A_r two fins; the
    # rudder's lift axis is -y, so its lift along the axis is -Y_r; its drag X_r =
    # -1/2 rho U_rh^2 A_r C_L delta_r^2 (the source's drag coefficient is the lift slope).
    traj = run.trajectory
    col = traj.control_names.index("rudder")
    area = 2 * RP.fin_area
    checked = 0
    for j in range(1, len(traj), 97):
        u, v, _ = _flow_at_co(traj.nu[j - 1])
        delta = traj.control_actual[j, col]
        y_r = -0.5 * RP.rho * (u * u + v * v) * area * RP.rudder_lift_slope * delta
        x_r = -0.5 * RP.rho * (u * u + v * v) * area * RP.rudder_lift_slope * delta**2
        assert traj.control_force[j, col] == pytest.approx(-y_r, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(
            traj.control_force_vector[j, col], [x_r, y_r, 0.0], rtol=1e-12, atol=1e-12
        )
        checked += abs(y_r) > 0.1
    assert checked > 5  # the rudder worked (the start is 10 deg off the heading)


def test_applied_force_is_the_sum_of_the_actuators(run):
    traj = run.trajectory
    np.testing.assert_array_equal(traj.applied_force, traj.control_force_vector.sum(axis=1))
    mag = np.linalg.norm(traj.applied_force, axis=1)
    m = run.metrics
    assert m["peak_thrust_N"] == float(mag.max()) > 20.0
    effort = float(np.sum(0.5 * (mag[1:] + mag[:-1]) * np.diff(traj.t)))
    assert m["thrust_effort_Ns"] == pytest.approx(effort, rel=1e-12)
    assert m["thrust_effort_Ns"] > 0.0


def test_numpy_and_compiled_steps_give_the_same_forces(controller, run):
    plain = run_closed_loop(controller, "transit", duration=4.0, compiled=False)
    compiled = run_closed_loop(controller, "transit", duration=4.0, compiled=True)
    for name in FIELDS:
        np.testing.assert_array_equal(
            getattr(plain.trajectory, name), getattr(compiled.trajectory, name)
        )
    assert plain.metrics == compiled.metrics
    assert compiled.metrics["thrust_effort_Ns"] > 0.0


def test_forces_do_not_depend_on_what_is_logged_or_observed(controller, run):
    thin = run_closed_loop(controller, "transit", duration=4.0, log_every=7)
    assert thin.metrics == run.metrics
    keep = np.append(np.arange(0, len(run.trajectory), 7), len(run.trajectory) - 1)
    for name in FIELDS:
        np.testing.assert_array_equal(
            getattr(thin.trajectory, name), getattr(run.trajectory, name)[keep]
        )
    blocks = []
    observed = run_closed_loop(
        controller, "transit", duration=4.0, observer=blocks.append, observe_every=0.37
    )
    assert observed.metrics == run.metrics
    assert len(blocks) > 5
    for name in FIELDS:
        joined = np.concatenate([getattr(b, name) for b in blocks])
        np.testing.assert_array_equal(joined, getattr(run.trajectory, name))


def test_a_vehicle_without_fins_has_empty_control_columns():
    r = run_closed_loop(make_controller("direct-lqr"), "default", duration=0.5)
    traj = r.trajectory
    assert traj.control_names == ()
    assert traj.control_force.shape == (len(traj), 0)
    assert traj.control_force_vector.shape == (len(traj), 0, 3)
    assert traj.rows(slice(0, 3)).control_actual.shape == (3, 0)
    assert math.isfinite(r.metrics["peak_thrust_N"])


def test_the_recording_carries_the_fin_and_propeller_forces(run, tmp_path):
    from rerun.chunk import RrdReader

    from odyssey_sim.io.recording import save_recording
    from odyssey_sim.io.recording.series import DEFAULT_MAX_RATE_HZ, TIMELINE, sample_indices

    traj = run.trajectory
    path = save_recording(traj, tmp_path / "remus.rrd", model=run.model)
    series: dict[str, tuple[list, list]] = {}
    for chunk in RrdReader(path).store().stream().to_chunks():
        rb = chunk.to_record_batch()
        if TIMELINE in rb.schema.names and "Scalars:scalars" in rb.schema.names:
            times, rows = series.setdefault(chunk.entity_path, ([], []))
            times += [int(v.value) for v in rb.column(TIMELINE)]
            rows += rb.column("Scalars:scalars").to_pylist()
    idx = sample_indices(traj.t, DEFAULT_MAX_RATE_HZ)
    for entity, expected in (
        ("/plots/control_force", traj.control_force),
        ("/plots/applied_force", traj.applied_force),
    ):
        times, rows = series[entity]
        order = np.argsort(times, kind="stable")
        values = np.asarray(rows, dtype=float)[order]
        np.testing.assert_array_equal(values, expected[idx])
    times, rows = series["/plots/effort"]
    effort = np.asarray(rows, dtype=float)[np.argmax(times)]
    assert effort[0] == pytest.approx(run.metrics["thrust_effort_Ns"], rel=1e-12)
