"""One test per sign of odyssey_sim.conventions, each with its one-line physical reason."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from fossen_reference import paper_signals, quat_from_euler, state_from_mujoco
from odyssey_plant import odyssey_command, odyssey_simulator

from odyssey_sim.conventions import FLIP, pitch_from_rotation_mj, pitch_quat_mj
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.params import DEFAULT_PARAMS as P

THETA10 = np.radians(10.0)


def accel_after(sim: Simulator, nsteps: int = 5) -> np.ndarray:
    """Paper-state change per second over ``nsteps`` from the current state (from rest)."""
    x0 = sim.paper_state()
    sim.step(nsteps)
    return (sim.paper_state() - x0) / (nsteps * sim.dt)


def test_positive_surge_command_accelerates_forward():
    """u_U > 0 pushes along body +x (forward) -> Xddot > 0."""
    sim = odyssey_simulator(thrust_lag=False)
    assert sim.derivative(np.zeros(6), np.array([50.0, 0.0]))[3] > 0
    sim.reset()
    sim.apply_command(odyssey_command(ideal_force=(50.0, 0.0)))
    assert accel_after(sim)[3] > 0


def test_positive_heave_command_accelerates_down():
    """u_V > 0 pushes along body +z (down) -> Zddot > 0, depth increases."""
    sim = odyssey_simulator(thrust_lag=False)
    assert sim.derivative(np.zeros(6), np.array([0.0, 50.0]))[4] > 0
    sim.reset()
    sim.apply_command(odyssey_command(ideal_force=(0.0, 50.0)))
    assert accel_after(sim)[4] > 0
    sim.step(200)
    assert sim.paper_state()[1] > 0


def test_righting_moment_opposes_pitch():
    """CB above CG: released nose-up (+10 deg), the nose falls -> thetaddot < 0."""
    sim = odyssey_simulator()
    assert sim.derivative(np.array([0, 0, THETA10, 0, 0, 0.0]), np.zeros(2))[5] < 0
    sim.reset(np.array([0, 0, THETA10, 0, 0, 0.0]))
    assert accel_after(sim)[5] < 0
    sim.reset(np.array([0, 0, -THETA10, 0, 0, 0.0]))
    assert accel_after(sim)[5] > 0


def test_forward_thrust_above_cg_pitches_nose_down():
    """Assembly above the CG (z_a < 0): forward force there gives M = z_a F < 0, nose down."""
    assert P.assembly_z < 0
    sim = odyssey_simulator(thrust_lag=False)
    assert sim.derivative(np.zeros(6), np.array([50.0, 0.0]))[5] < 0
    sim.reset()
    sim.apply_command(odyssey_command(ideal_force=(50.0, 0.0)))
    assert accel_after(sim)[5] < 0


def test_positive_net_buoyancy_rises():
    """B > W: the vehicle goes up, i.e. Z (depth) decreases."""
    sim = odyssey_simulator(P.replace(net_buoyancy=20.0))
    sim.step(250)
    x = sim.paper_state()
    assert x[1] < 0 and x[4] < 0


@pytest.mark.parametrize(
    ("alpha", "axis", "sign"), [(0.0, 3, 1), (np.pi / 2, 4, 1), (np.pi, 3, -1), (-np.pi / 2, 4, -1)]
)
def test_vectored_thrust_direction(alpha, axis, sign):
    """Thrust along (cos a, sin a) in body (x, z-down): a = pi/2 pushes down (Zddot > 0)."""
    sim = odyssey_simulator(thrust_lag=False)
    sim.reset(assembly_angle=alpha)
    sim.apply_command(odyssey_command(vectored_thrust=80.0, assembly_angle=alpha))
    acc = accel_after(sim)
    assert sign * acc[axis] > 0
    # mostly along that axis (the other one moves only through the pitch coupling)
    assert abs(acc[7 - axis]) < 0.05 * abs(acc[axis])


def test_vectored_thrust_equals_ideal_force_at_the_assembly():
    """The vectored pair acts at the assembly axis: at angle a it is the ideal force
    (u_t cos a, u_t sin a) there (same accelerations)."""
    alpha, thrust = 0.7, 90.0
    a = odyssey_simulator(thrust_lag=False)
    a.reset(assembly_angle=alpha)
    a.apply_command(odyssey_command(vectored_thrust=thrust, assembly_angle=alpha))
    b = odyssey_simulator(thrust_lag=False)
    b.reset(assembly_angle=alpha)
    b.apply_command(
        odyssey_command(
            ideal_force=(thrust * np.cos(alpha), thrust * np.sin(alpha)), assembly_angle=alpha
        )
    )
    acc_a, acc_b = accel_after(a, 3), accel_after(b, 3)
    np.testing.assert_allclose(acc_a, acc_b, rtol=0, atol=1e-6 * np.abs(acc_b).max())


def test_pitch_quaternion_is_nose_up():
    """theta > 0 is nose-up: the body x axis points above the horizon (MuJoCo world +z)."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, pitch_quat_mj(THETA10))
    rot = rot.reshape(3, 3)
    assert rot[2, 0] > 0
    assert pitch_from_rotation_mj(rot) == pytest.approx(THETA10)


def test_positive_thetadot_raises_the_nose():
    sim = odyssey_simulator(thrust_lag=False)
    sim.reset(np.array([0, 0, 0, 0, 0, 0.1]))
    sim.step(5)
    assert sim.paper_state()[2] > 0


def test_current_carries_the_vehicle_downstream():
    """Damping acts on the relative velocity: a +X current drags the vehicle towards +X."""
    sim = odyssey_simulator(current=(0.1, 0.0))
    sim.step(5000)  # 10 s
    x = sim.paper_state()
    assert x[0] > 0.05 and 0.01 < x[3] <= 0.1 + 1e-9


def test_paper_state_and_body_velocity_match_an_independent_conversion():
    """Simulator.paper_state / body_velocity against tests/fossen_reference conversions, at
    random longitudinal states and at a general 6-DOF attitude."""
    sim = odyssey_simulator()
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.normal(size=6) * [0.5, 0.5, 0.4, 0.2, 0.2, 0.2]
        sim.reset(x)
        y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
        np.testing.assert_allclose(paper_signals(y[None])[0], x, atol=1e-12)
        np.testing.assert_allclose(sim.paper_state(), x, atol=1e-12)
        np.testing.assert_allclose(sim.body_velocity(), y[7:], atol=1e-12)
    # general attitude: roll 20 deg, pitch 15 deg, yaw 30 deg (NED), body velocity
    quat_n = quat_from_euler(0.35, 0.26, 0.52)
    sim.data.qpos[3:7] = quat_n * [1, 1, -1, -1]
    sim.data.qvel[:6] = rng.normal(size=6) * 0.3
    mujoco.mj_forward(sim.model, sim.data)
    y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
    np.testing.assert_allclose(sim.paper_state(), paper_signals(y[None])[0], atol=1e-12)
    np.testing.assert_allclose(sim.body_velocity(), y[7:], atol=1e-12)
    assert sim.paper_state()[2] == pytest.approx(0.26)
    assert np.allclose(FLIP @ FLIP, np.eye(3))
