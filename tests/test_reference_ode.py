"""MuJoCo plant vs the independent Fossen-form reference ODE (``tests/fossen_reference.py``).

The reference knows nothing of MuJoCo or of ``odyssey_sim.plant.hydrodynamics``; agreement of the
instantaneous accelerations (to ~1e-9) and of 20 s trajectories (to < 1 % of each signal's
range) means the MuJoCo plant integrates Fossen's equations for this vehicle.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from fossen_reference import (
    FossenReference,
    euler_from_rotation,
    mujoco_from_state,
    nu_dot_from_mujoco,
    paper_signals,
    quat_from_euler,
    quat_rotation,
    state_from_mujoco,
)
from odyssey_plant import odyssey_command, odyssey_simulator

from odyssey_sim.plant.simulator import Simulator

SAMPLE_STEPS = 5  # compare every 10 ms
# Piecewise-constant ideal-actuator sequence (duration s, u_U N, u_V N): 20 s in all.
THRUST_SEQUENCE = [
    (2.0, 40.0, -30.0),
    (3.0, -25.0, 60.0),
    (2.5, 0.0, 0.0),
    (4.0, 80.0, 15.0),
    (3.5, -60.0, -45.0),
    (5.0, 10.0, 30.0),
]


def mujoco_run(sim: Simulator, sequence, sample_steps=SAMPLE_STEPS):
    """Step ``sim`` through ``sequence``; reference-format states ``y`` every sample."""
    ys = [state_from_mujoco(sim.data.qpos, sim.data.qvel)]
    for duration, u_u, u_v in sequence:
        sim.apply_command(odyssey_command(ideal_force=(u_u, u_v)))
        n = int(round(duration / (sim.dt * sample_steps)))
        for _ in range(n):
            sim.step(sample_steps)
            ys.append(state_from_mujoco(sim.data.qpos, sim.data.qvel))
    return np.array(ys)


def reference_run(ref: FossenReference, y0, sequence, dt_sample):
    segments = [(d, (u, 0.0, v), np.zeros(6)) for d, u, v in sequence]
    return ref.simulate(y0, segments, dt_sample)


def relative_discrepancy(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per signal: max |a - b| / range of b (the issue's 1 % measure)."""
    rng = b.max(axis=0) - b.min(axis=0)
    return np.abs(a - b).max(axis=0) / rng


# ---- instantaneous: the accelerations themselves -----------------------------------------------
@pytest.mark.parametrize("current", [(0.0, 0.0, 0.0), (0.1, 0.05, -0.07)])
def test_accelerations_match_reference_at_random_states(current):
    """Full 6-DOF nu_dot (all terms, random attitude, velocity, inputs) equals Fossen's."""
    sim = odyssey_simulator(thrust_lag=False, current=current)  # force = command, instantly
    ref = FossenReference(sim.vehicle.parameters, current=current)
    rng = np.random.default_rng(7)
    act = {"ideal_u": sim.model.actuator("ideal_X").id, "ideal_v": sim.model.actuator("ideal_Z").id}
    worst = 0.0
    for _ in range(20):
        quat = rng.normal(size=4)
        sim.data.qpos[:3] = rng.normal(size=3)
        sim.data.qpos[3:7] = quat / np.linalg.norm(quat)
        sim.data.qpos[7] = rng.uniform(-10, 10)  # any assembly angle: inertia is symmetric
        sim.data.qvel[:6] = rng.normal(size=6) * 0.6
        sim.data.qvel[6] = 0.0
        u_u, u_v = rng.uniform(-150, 150, size=2)
        sim.data.ctrl[:] = 0.0
        sim.data.ctrl[act["ideal_u"]] = u_u
        sim.data.ctrl[act["ideal_v"]] = u_v
        wrench = rng.normal(size=6) * 20
        sim.set_body_wrench(wrench[:3], wrench[3:])
        mujoco.mj_forward(sim.model, sim.data)
        qacc, _ = sim.hydro.solve(sim.data, lock_assembly=True)
        got = nu_dot_from_mujoco(sim.data.qpos, sim.data.qvel, qacc)
        y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
        want = ref.nu_dot(y[3:7], y[7:], (u_u, 0.0, u_v), wrench)
        worst = max(worst, np.abs(got - want).max() / np.abs(want).max())
    assert worst < 1e-8, worst


# ---- trajectories ------------------------------------------------------------------------------
@pytest.mark.parametrize("current", [(0.0, 0.0), (0.1, 0.05)])
@pytest.mark.slow
def test_longitudinal_trajectory_matches_reference(current):
    """Offsets, velocity, pitch and a thrust sequence: 20 s, every paper signal within 1 %."""
    sim = odyssey_simulator(thrust_lag=False, current=current)
    sim.reset(np.array([0.3, -0.25, 0.12, 0.05, -0.04, 0.03]))
    y0 = state_from_mujoco(sim.data.qpos, sim.data.qvel)
    y_mj = mujoco_run(sim, THRUST_SEQUENCE)
    ref = FossenReference(sim.vehicle.parameters, current=(current[0], 0.0, current[1]))
    _, y_ref = reference_run(ref, y0, THRUST_SEQUENCE, sim.dt * SAMPLE_STEPS)
    assert y_mj.shape == y_ref.shape
    s_mj, s_ref = paper_signals(y_mj), paper_signals(y_ref)
    disc = relative_discrepancy(s_mj, s_ref)
    print(
        "paper-signal discrepancy / range:",
        dict(zip(("X", "Z", "th", "Xd", "Zd", "thd"), disc, strict=True)),
    )
    assert np.all(disc < 0.01), disc
    # the run exercises the plant: metres of travel and tens of degrees of pitch
    assert np.ptp(s_ref[:, 0]) > 1.0 and np.ptp(s_ref[:, 2]) > 0.2
    # pure longitudinal motion stays longitudinal in both
    assert np.abs(y_mj[:, [1, 8, 10, 12]]).max() < 1e-9


SIX_DOF_CURRENT = (0.08, -0.06, 0.04)
SIX_DOF_Y0 = np.concatenate(
    ([0.2, -0.1, 0.3], quat_from_euler(0.3, -0.2, 0.5), [0.1, -0.15, 0.08, 0.3, -0.1, 0.25])
)
SIX_DOF_NAMES = ("N", "E", "D", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@pytest.fixture(scope="module")
def six_dof_mujoco():
    sim = odyssey_simulator(thrust_lag=False, current=SIX_DOF_CURRENT)
    qpos, qvel = mujoco_from_state(SIX_DOF_Y0)
    sim.data.qpos[:7] = qpos
    sim.data.qvel[:6] = qvel
    mujoco.mj_forward(sim.model, sim.data)
    return sim, mujoco_run(sim, THRUST_SEQUENCE)


def six_dof_signals(y):
    eul = np.array([euler_from_rotation(quat_rotation(r[3:7])) for r in y])
    return np.column_stack((y[:, :3], np.unwrap(eul, axis=0), y[:, 7:13]))


@pytest.mark.slow
def test_six_dof_trajectory_matches_reference(six_dof_mujoco):
    """Roll, yaw, sway and a 3-D current: the out-of-plane terms agree too (20 s, 1 %)."""
    sim, y_mj = six_dof_mujoco
    ref = FossenReference(sim.vehicle.parameters, current=SIX_DOF_CURRENT)
    _, y_ref = reference_run(ref, SIX_DOF_Y0, THRUST_SEQUENCE, sim.dt * SAMPLE_STEPS)
    disc = relative_discrepancy(six_dof_signals(y_mj), six_dof_signals(y_ref))
    print("6-DOF discrepancy / range:", dict(zip(SIX_DOF_NAMES, disc, strict=True)))
    assert np.all(disc < 0.01), disc


@pytest.mark.parametrize(
    "wrong",
    [
        {"coriolis": "none"},  # Munk moment and added-mass Coriolis missing
        {"fin_lift": False},  # fin lift missing
        {"params": "bg"},  # righting arm 5 % off
    ],
)
@pytest.mark.slow
def test_trajectory_comparison_has_teeth(six_dof_mujoco, wrong):
    """The same 1 % comparison rejects a reference with one term wrong."""
    sim, y_mj = six_dof_mujoco
    kwargs = dict(wrong)
    params = sim.vehicle.parameters
    if kwargs.pop("params", None) == "bg":
        params = params.replace(bg=1.05 * params.bg)
    ref = FossenReference(params, current=SIX_DOF_CURRENT, **kwargs)
    _, y_ref = reference_run(ref, SIX_DOF_Y0, THRUST_SEQUENCE, sim.dt * SAMPLE_STEPS)
    disc = relative_discrepancy(six_dof_signals(y_mj), six_dof_signals(y_ref))
    print(f"wrong reference {wrong}: worst discrepancy {disc.max():.3f}")
    assert disc.max() > 0.01
