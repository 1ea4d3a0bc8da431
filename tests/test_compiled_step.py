"""The numba-compiled step loop gives the same trajectory as the NumPy reference, bit for bit.

The reference is ``Simulator(compiled=False).step`` (:meth:`Hydrodynamics.solve` every step)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from odyssey_plant import odyssey_command as PlantCommand

from odyssey_sim.closed_loop import runner
from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.controllers.direct_lqr import DirectLQR
from odyssey_sim.interfaces import PlantCommand as KeyedCommand
from odyssey_sim.interfaces import UnitCommand
from odyssey_sim.plant import compiled_step
from odyssey_sim.plant.hydrodynamics import HydroSwitches
from odyssey_sim.plant.mjcf import IDEAL_ACTUATORS
from odyssey_sim.plant.simulator import Simulator, StepLog
from odyssey_sim.registry import make_controller


def _drive(sim: Simulator, step, every: int) -> StepLog:
    """A run through both servo modes, a thrust reversal, cross thrust and a body wrench."""
    sim.reset(np.array([0.3, 0.3, 0.1, 0.05, -0.02, 0.01]), assembly_angle=0.2)
    log = StepLog(sim.model, 4000, every)
    sim.apply_command(PlantCommand(vectored_thrust=40.0, assembly_rate=2 * np.pi))
    step(700, log)
    sim.apply_command(
        PlantCommand(
            vectored_thrust=-25.0,
            assembly_angle=1.0,
            assembly_rate=0.5,
            cross_thrust=(3.0, -2.0),
        )
    )
    step(601, log)
    sim.set_body_wrench((5.0, 1.0, -3.0), (0.2, 0.5, 0.1))
    step(1, log)
    step(0, log)
    sim.apply_command(PlantCommand(vectored_thrust=60.0, assembly_rate=-30.0))  # slew-clipped
    step(900, log)
    step(300)  # unlogged steps keep the log's pending count untouched
    return log


@pytest.mark.parametrize(
    ("current", "hydro", "every"),
    [
        ((0.0, 0.0), None, 1),
        ((0.2, -0.05), None, 3),
        ((0.1, 0.05, 0.0), HydroSwitches(added_mass=False, fin_lift=False), 7),
    ],
)
@pytest.mark.slow
def test_same_trajectory_bitwise(current, hydro, every) -> None:
    ref = Simulator(current=current, hydro=hydro, compiled=False)
    assert not ref.compiled
    log_ref = _drive(ref, ref.step, every)
    sim = Simulator(current=current, hydro=hydro, compiled=False)
    stepper = compiled_step.CompiledStepper(sim)
    log = _drive(sim, stepper.step, every)
    assert log.rows == log_ref.rows > 0
    assert log.pending == log_ref.pending
    for field in ("t", "qpos", "qvel", "force"):
        np.testing.assert_array_equal(
            getattr(log, field)[: log.rows], getattr(log_ref, field)[: log.rows], err_msg=field
        )
    np.testing.assert_array_equal(sim.data.qpos, ref.data.qpos)
    np.testing.assert_array_equal(sim.data.qvel, ref.data.qvel)
    np.testing.assert_array_equal(sim.data.act, ref.data.act)
    assert sim.data.time == ref.data.time


@pytest.mark.slow
def test_two_units_bitwise() -> None:
    """odyssey4-twin: two drives in the compiled loop, one on a rate, one on an angle ramp."""

    def drive(sim: Simulator) -> np.ndarray:
        sim.reset(np.array([0.1, -0.2, 0.05, 0.0, 0.0, 0.0]), assembly_angle={"assembly_port": 1.0})
        sim.apply_command(
            KeyedCommand(
                units={
                    "assembly_port": UnitCommand(thrust=(30.0,), rate=3.0),
                    "assembly_starboard": UnitCommand(thrust=(-20.0,), rate=1.0, angle=0.5),
                }
            )
        )
        sim.step(1500)
        return np.concatenate((sim.data.qpos, sim.data.qvel, sim.data.act))

    np.testing.assert_array_equal(
        drive(Simulator("odyssey4-twin", compiled=True)),
        drive(Simulator("odyssey4-twin", compiled=False)),
    )


@pytest.mark.parametrize("name", ["split-zoh", "direct-lqr", "nonlinear-thruster"])
@pytest.mark.parametrize("scenario", ["default", "current"])
@pytest.mark.slow
def test_closed_loop_identical(name, scenario) -> None:
    """The whole closed loop on the compiled plant (direct-lqr: its law evaluated inside the
    compiled loop, no Python call per step) gives the same metrics and trajectory, to the bit."""
    plain = runner.run_closed_loop(make_controller(name), scenario, duration=4.0, compiled=False)
    fast = runner.run_closed_loop(make_controller(name), scenario, duration=4.0, compiled=True)
    assert fast.metrics == plain.metrics
    _same_trajectory(fast.trajectory, plain.trajectory)


def _same_trajectory(a, b) -> None:
    for f in dataclasses.fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if isinstance(va, np.ndarray):
            np.testing.assert_array_equal(va, vb, err_msg=f.name)


@pytest.mark.slow
def test_fast_path_is_taken_and_saturates() -> None:
    """A 3 m offset saturates direct LQR's force at its limit: the compiled fast path (which
    records the commands itself) holds |u| = F_max exactly where the Python law does."""
    sc = get_scenario("default").replace(initial_state=(3.0, -3.0, 0.3, 0.0, 0.0, 0.0))
    ctrl = make_controller("direct-lqr")
    plain = runner.run_closed_loop(ctrl, sc, duration=3.0, compiled=False)
    fast = runner.run_closed_loop(ctrl, sc, duration=3.0, compiled=True)
    _same_trajectory(fast.trajectory, plain.trajectory)
    u = fast.trajectory.ideal_wrench_cmd[:, [0, 2]]
    mag = np.hypot(u[:, 0], u[:, 1])
    assert np.isclose(mag.max(), ctrl.force_limit, rtol=1e-12)  # the limit is reached ...
    assert np.all(mag <= ctrl.force_limit * (1 + 1e-12))  # ... and never exceeded


def test_linear_feedback_matches_matrix_form() -> None:
    """LinearFeedback.evaluate (fixed-order float sums) is -K x, scaled to the limit."""
    ctrl = make_controller("direct-lqr")
    fb = ctrl.linear_feedback()
    rng = np.random.default_rng(3)
    for _ in range(200):
        x = rng.normal(size=6) * rng.lognormal(size=6) * 0.3
        u = -(ctrl.K @ x)
        mag = float(np.linalg.norm(u))
        want = u * min(1.0, ctrl.force_limit / mag)
        np.testing.assert_allclose(fb.evaluate(x), want, rtol=1e-12, atol=1e-9)


class _Exploding(DirectLQR):
    """A gain so large that the first off-hover command overflows to inf (non-finite)."""

    def __init__(self) -> None:
        super().__init__()
        self._feedback = dataclasses.replace(
            self._feedback, K=tuple(tuple(k * 1e305 for k in row) for row in self._feedback.K)
        )


def test_fast_path_divergence_like_python() -> None:
    """A non-finite command is the controller's error (UserCodeError), the same on both paths."""
    from odyssey_sim.errors import UserCodeError

    errors = []
    for compiled in (False, True):
        with pytest.raises(UserCodeError, match="non-finite command") as info:
            runner.run_closed_loop(_Exploding(), "default", duration=1.0, compiled=compiled)
        errors.append((str(info.value), info.value.time))
    assert errors[0] == errors[1]


def test_compiled_option_checked() -> None:
    with pytest.raises(ValueError, match="compiled"):
        runner.run_closed_loop(make_controller("direct-lqr"), "default", compiled="yes")


def test_bad_nsteps_refused() -> None:
    stepper = compiled_step.CompiledStepper(Simulator(compiled=False))
    with pytest.raises(ValueError, match="nsteps"):
        stepper.step(-1)


def test_library_found() -> None:
    assert "mujoco" in compiled_step.mujoco_library_path()
    assert compiled_step.AVAILABLE


def test_surface_vessel_restoring_matches() -> None:
    """csad: the waterplane restoring term in the compiled loop (heave, roll, pitch offsets)."""

    def drive(sim: Simulator) -> np.ndarray:
        sim.reset(pose=(0.0, 0.0, 0.02, 0.05, -0.03, 0.0))
        units = {u.name: UnitCommand(thrust=(0.5,), rate=0.3) for u in sim.vehicle.azimuth_units}
        sim.apply_command(KeyedCommand(units=units))
        sim.step(1000)
        return np.concatenate((sim.data.qpos, sim.data.qvel))

    plain = drive(Simulator("csad", compiled=False))
    fast = drive(Simulator("csad", compiled=True))
    np.testing.assert_array_equal(fast, plain)


def test_feedback_without_compiled_loop_bitwise() -> None:
    """``step_compiled`` on a simulator without the compiled loop evaluates the same law by
    its Python reference: the same commands and trajectory, bit for bit."""
    ctrl = make_controller("direct-lqr")
    fb = ctrl.linear_feedback()

    def run(sim: Simulator) -> tuple[np.ndarray, np.ndarray]:
        sim = Simulator(ideal_wrench=True, compiled=sim)
        sim.reset(np.array([0.5, -0.3, 0.1, 0.0, 0.05, 0.0]))
        ids = [sim.model.actuator(IDEAL_ACTUATORS[a]).id for a in fb.axes]
        fast = compiled_step.FeedbackRun(np.array(fb.K), fb.limit, ids, 1200)
        log = StepLog(sim.model, 1200)
        assert sim.step_compiled(1000, log, fast) == 1000
        return fast.out[: fast.row], log.qpos[: log.rows]

    out_c, q_c = run(True)
    out_p, q_p = run(False)
    np.testing.assert_array_equal(out_c, out_p)
    np.testing.assert_array_equal(q_c, q_p)


def test_coefficients_record_by_name() -> None:
    """The loop's coefficients are one record whose fields are read by name."""
    sim = Simulator(current=(0.2, -0.1), compiled=False)
    rec = compiled_step.coefficients(sim.hydro)[0]
    h = sim.hydro
    np.testing.assert_array_equal(rec["added_mass"], h.m_added)
    np.testing.assert_array_equal(rec["linear_damping"], h.d_linear)
    np.testing.assert_array_equal(rec["quadratic_damping"], h.d_quadratic)
    np.testing.assert_array_equal(rec["current"], h.current_world_mj)
    np.testing.assert_array_equal(rec["fins"][: rec["n_fins"]], np.array(h.fins))
    assert rec["m_total_inv"] == h.m_total_inv.ctypes.data
    assert (rec["added_mass_on"], rec["damping_on"], rec["buoyancy_on"]) == (1, 1, 1)
    assert rec["restoring_on"] == 0
