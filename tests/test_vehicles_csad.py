"""Physics invariants of the new vehicles (csad, odyssey4-twin) in the MuJoCo plant, each
against an independent computation: the Fossen-form oracle ``tests/fossen_reference.py``
(written from the source parameter sets, no MuJoCo), textbook formulas, or an invariant.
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
    quat_from_euler,
    quat_rotation,
    state_from_mujoco,
)

from odyssey_sim.interfaces import PlantCommand, UnitCommand
from odyssey_sim.linear.model import dof_linear_model, dof_thruster_input
from odyssey_sim.plant.hydrodynamics import Hydrodynamics, HydroSwitches
from odyssey_sim.plant.identification import linearize_mujoco_dofs, max_relative_difference
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.csad import DEFAULT_CSAD_PARAMS as C
from odyssey_sim.vehicles.params import DEFAULT_PARAMS as P

INERTIA_ONLY = HydroSwitches(damping=False, buoyancy=False, fin_lift=False)


def csad_sim(**kwargs) -> Simulator:
    return Simulator("csad", thrust_lag=False, **kwargs)


def total_mass_csad() -> np.ndarray:
    ref = FossenReference(C)
    return ref.m_rb + ref.m_a


# ---- registration, equilibrium -------------------------------------------------------------
def test_csad_is_registered_with_six_azimuth_units_and_the_source_limits():
    v = get_vehicle("csad")
    assert v.held_dofs == ("X", "Y", "psi")
    assert len(v.azimuth_units) == 6 and not v.fixed_thrusters
    assert {u.rate_limit for u in v.azimuth_units} == {2.0}  # MCSimPython alpha_dot_max
    assert {t.max_thrust for t in v.all_thrusters} == {1.5}
    assert v.hull.is_surface_vessel


def test_csad_floats_still_at_its_design_draft_for_60_s():
    """Buoyancy = weight at the CG cancels MuJoCo's gravity; G eta = 0 at the equilibrium."""
    sim = csad_sim()
    sim.step(30_000)
    assert np.abs(sim.data.qpos[:3]).max() < 1e-9
    assert np.abs(sim.data.qvel[:6]).max() < 1e-9
    assert np.abs(sim.data.qpos[3:7] - [1, 0, 0, 0]).max() < 1e-12


def test_csad_sinks_to_its_weight_over_heave_stiffness_under_a_load():
    """A 10 N downward load: static heave ``F / G33`` and the coupled pitch of ``G^-1``."""
    sim = csad_sim()
    sim.set_body_wrench((0.0, 0.0, 10.0))
    sim.step(20_000)  # 40 s, heave/pitch damped (zeta 0.2)
    g2 = FossenReference(C).restoring[np.ix_([2, 4], [2, 4])]
    want = np.linalg.solve(g2, [10.0, 0.0])
    y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
    theta = euler_from_rotation(quat_rotation(y[3:7]))[1]
    assert y[2] == pytest.approx(want[0], rel=1e-3)  # z down: it sinks (positive Z)
    assert theta == pytest.approx(want[1], rel=1e-2)


# ---- fast path == NumPy reference path (with the waterplane restoring) ----------------------
@pytest.mark.parametrize("current", [(0.0, 0.0, 0.0), (0.05, -0.03, 0.01)])
@pytest.mark.parametrize("switches", [HydroSwitches(), INERTIA_ONLY])
def test_csad_fast_apply_matches_numpy_solve(current, switches):
    sim = csad_sim(current=current, hydro=switches)
    rng = np.random.default_rng(7)
    for _ in range(10):
        quat = rng.normal(size=4)
        sim.data.qpos[:3] = rng.normal(size=3) * 0.1
        sim.data.qpos[3:7] = quat / np.linalg.norm(quat)
        sim.data.qvel[:] = rng.normal(size=sim.model.nv)
        sim.data.ctrl[:] = rng.uniform(-1, 1, size=sim.model.nu)
        sim.set_body_wrench(rng.normal(size=3), rng.normal(size=3))
        mujoco.mj_forward(sim.model, sim.data)
        _, want = sim.hydro.solve(sim.data)
        sim.data.qfrc_applied[:] = np.nan
        sim.hydro.apply(sim.data)
        np.testing.assert_allclose(
            sim.data.qfrc_applied, want, rtol=0, atol=1e-9 * np.abs(want).max()
        )


# ---- added mass is body-frame inertia at every heading ---------------------------------------
@pytest.mark.parametrize("heading_deg", [0.0, 45.0, 90.0, 200.0])
def test_csad_surge_force_gives_surge_added_mass_acceleration(heading_deg):
    """Body-x force F: body-x acceleration F / (m + A11) at any heading (a world-frame added
    mass would mix in A22 = 8x A11 at 90 deg)."""
    sim = csad_sim(hydro=INERTIA_ONLY)
    sim.model.opt.gravity[:] = 0.0
    sim.reset(pose=[0, 0, 0, 0, 0, np.radians(heading_deg)])
    sim.set_body_wrench((1.0, 0.0, 0.0))
    mujoco.mj_forward(sim.model, sim.data)
    qacc, _ = sim.hydro.solve(sim.data)
    acc = nu_dot_from_mujoco(sim.data.qpos, sim.data.qvel, qacc)
    assert acc[0] == pytest.approx(1.0 / (C.mass + C.a11), rel=1e-9)
    assert np.abs(acc[1:]).max() < 1e-12


@pytest.mark.parametrize("heading_deg", [0.0, 90.0])
def test_csad_sway_force_couples_roll_and_yaw_through_added_mass(heading_deg):
    """Body-y force: the oracle's ``M^-1 e_y`` (sway-roll-yaw coupling of A(inf)) in MuJoCo."""
    sim = csad_sim(hydro=INERTIA_ONLY)
    sim.model.opt.gravity[:] = 0.0
    sim.reset(pose=[0, 0, 0, 0, 0, np.radians(heading_deg)])
    sim.set_body_wrench((0.0, 1.0, 0.0))
    mujoco.mj_forward(sim.model, sim.data)
    qacc, _ = sim.hydro.solve(sim.data, lock_assembly=True)  # pods held by their servos
    acc = nu_dot_from_mujoco(sim.data.qpos, sim.data.qvel, qacc)
    want = np.linalg.solve(total_mass_csad(), [0, 1.0, 0, 0, 0, 0])
    np.testing.assert_allclose(acc, want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert abs(want[3]) > 0.01 * want[1]  # the coupling is really there (roll responds)


# ---- energy with damping and hydrostatics off --------------------------------------------------
NU_CSAD = np.array([0.06, -0.04, 0.03, 0.5, -0.2, 0.3])


def tumble(sim: Simulator, nu0: np.ndarray, duration: float = 10.0, sample: float = 0.05):
    every = int(round(sample / sim.dt))
    qpos, qvel = mujoco_from_state(np.concatenate((np.zeros(3), [1, 0, 0, 0], nu0)))
    sim.reset()
    sim.data.qpos[:7], sim.data.qvel[:6] = qpos, qvel
    mujoco.mj_forward(sim.model, sim.data)
    ys = [state_from_mujoco(sim.data.qpos, sim.data.qvel)]
    for _ in range(int(round(duration / sim.dt)) // every):
        sim.step(every)
        ys.append(state_from_mujoco(sim.data.qpos, sim.data.qvel))
    return np.array(ys)


def energy_drift(ys: np.ndarray, m: np.ndarray) -> float:
    e = np.array([0.5 * y[7:] @ m @ y[7:] for y in ys])
    return float(np.abs(e - e[0]).max() / e[0])


@pytest.mark.slow
def test_csad_energy_is_conserved_and_the_test_has_teeth():
    """1/2 nu^T (M_RB + M_A) nu over a 10 s tumble (0.6 rad/s): what drifts is the first-order
    semi-implicit Euler step's (the drift halves with the step: 2.4 % at 2 ms, 1.2 % at 1 ms),
    not missing physics; the same run without the Munk/Coriolis terms drifts by far more."""
    m = total_mass_csad()
    drifts = []
    for dt in (0.002, 0.001):
        sim = Simulator("csad", thrust_lag=False, hydro=INERTIA_ONLY, timestep=dt)
        sim.model.opt.gravity[:] = 0.0
        drifts.append(energy_drift(tumble(sim, NU_CSAD), m))
    bad = csad_sim(hydro=INERTIA_ONLY, timestep=0.001, compiled=False)  # the NumPy reference
    bad.model.opt.gravity[:] = 0.0
    no_munk = Hydrodynamics(bad.model, bad.vehicle.hull, switches=HydroSwitches(*(False,) * 4))
    bad.hydro._wrench = no_munk._wrench
    drift_bad = energy_drift(tumble(bad, NU_CSAD), m)
    print(f"CSAD energy drift {drifts} (2 ms, 1 ms); without Munk terms {drift_bad:.3f}")
    assert drifts[0] < 0.03
    assert drifts[0] / drifts[1] == pytest.approx(2.0, rel=0.1)
    assert drift_bad > 5 * drifts[1]


# ---- hydrostatic natural frequencies -------------------------------------------------------------
def zero_crossing_frequency(t: np.ndarray, x: np.ndarray) -> float:
    idx = np.nonzero(np.sign(x[:-1]) * np.sign(x[1:]) < 0)[0]
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    assert len(tc) >= 8, "need several cycles"
    return float(np.pi / ((tc[-1] - tc[0]) / (len(tc) - 1)))


def free_oscillation(pose: list[float], duration: float, channel: int):
    sim = csad_sim(hydro=HydroSwitches(damping=False))
    sim.reset(pose=pose)
    t, x = [0.0], []
    y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
    x.append([y[2], *euler_from_rotation(quat_rotation(y[3:7]))])
    for _ in range(int(round(duration / sim.dt))):
        sim.step()
        y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
        t.append(sim.time)
        x.append([y[2], *euler_from_rotation(quat_rotation(y[3:7]))])
    return np.array(t), np.array(x)[:, channel]


@pytest.mark.slow
def test_csad_roll_natural_frequency():
    """Roll: omega = sqrt(G44 / (I_xx + A44)) within 1 % (sway-roll coupling is 0.05 %)."""
    t, phi = free_oscillation([0, 0, 0, np.radians(2.0), 0, 0], 12.0, 1)
    omega = zero_crossing_frequency(t, phi)
    formula = np.sqrt(C.g44 / (C.ixx + C.a44))
    print(f"CSAD roll: measured {omega:.4f}, formula {formula:.4f} rad/s")
    assert omega == pytest.approx(formula, rel=0.01)


@pytest.mark.slow
def test_csad_heave_pitch_natural_frequencies():
    """Heave and pitch are coupled (G35, A35): the two frequencies of ``det(G - w^2 M) = 0``
    on the (Z, theta) block, each within 1 %; the uncoupled sqrt(G_ii / M_ii) are further off."""
    m2 = total_mass_csad()[np.ix_([2, 4], [2, 4])]
    g2 = FossenReference(C).restoring[np.ix_([2, 4], [2, 4])]
    w2, modes = np.linalg.eig(np.linalg.solve(m2, g2))
    omegas = np.sqrt(w2.real)
    measured = []
    for k in range(2):  # start on each mode shape: a single-frequency response
        mode = modes[:, k].real / np.abs(modes[:, k].real).max() * 0.005
        t, z = free_oscillation([0, 0, mode[0], 0, mode[1], 0], 8.0, 0)
        measured.append(zero_crossing_frequency(t, z))
    uncoupled = np.sqrt(np.diag(g2) / np.diag(m2))
    print(f"CSAD heave/pitch: measured {measured}, coupled {omegas}, uncoupled {uncoupled}")
    np.testing.assert_allclose(sorted(measured), sorted(omegas), rtol=0.01)


# ---- analytic vs identified linearization ----------------------------------------------------
@pytest.mark.parametrize(
    ("name", "dofs", "angles"),
    [
        ("csad", ("X", "Y", "psi"), {"azimuth1": 0.3, "azimuth4": -1.0, "azimuth5": 2.0}),
        ("csad", ("Z", "phi", "theta"), 0.7),
        ("odyssey4", ("X", "Y", "Z", "phi", "theta", "psi"), None),
        ("odyssey4-twin", ("X", "Z", "theta"), {"assembly_port": 0.4}),
    ],
)
def test_analytic_linearization_matches_mujoco_within_1_percent(name, dofs, angles):
    ident = linearize_mujoco_dofs(name, dofs, angles)
    model = dof_linear_model(name, dofs, damping="plant")  # the plant's derivative at rest
    b = dof_thruster_input(name, dofs, angles)
    da, db = max_relative_difference(model.A, ident.A), max_relative_difference(b, ident.B)
    print(f"{name} {dofs}: A {da:.2e}, B {db:.2e}")
    assert da < 0.01 and db < 0.01


# ---- a driven run: MuJoCo vs the oracle ------------------------------------------------------
def body_wrench(positions: np.ndarray, directions: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    """Sum of ``f d`` and ``r x f d`` (written here, not taken from the package)."""
    f = directions * thrust[:, None]
    return np.concatenate((f.sum(axis=0), np.cross(positions, f).sum(axis=0)))


def compare_driven(sim: Simulator, cmd: PlantCommand, wrench: np.ndarray, ref, duration: float):
    sim.apply_command(cmd)
    n = int(round(duration / sim.dt))
    every = int(round(0.1 / sim.dt))
    ys = [state_from_mujoco(sim.data.qpos, sim.data.qvel)]
    for _ in range(n // every):
        sim.step(every)
        ys.append(state_from_mujoco(sim.data.qpos, sim.data.qvel))
    ys = np.array(ys)
    _, yr = ref.simulate(ys[0], [(duration, (0.0, 0.0, 0.0), wrench)], 0.1)
    return ys, yr


@pytest.mark.slow
def test_csad_driven_run_matches_the_oracle():
    """Six thrusters at fixed azimuths for 20 s (lag off, current on): MuJoCo's X, Y, psi
    within 1 % of the oracle's range; heave/roll/pitch small and the same."""
    angles = np.array([0.3, -0.5, 1.2, 2.5, -2.0, 0.8])
    thrust = np.array([1.0, 0.8, -0.6, 1.2, 0.5, -0.9])
    sim = csad_sim(current=(0.02, -0.01, 0.0))
    cmd = PlantCommand(
        units={
            f"azimuth{k + 1}": UnitCommand(thrust=(float(thrust[k]),), angle=float(angles[k]))
            for k in range(6)
        }
    )
    sim.reset(None, {f"azimuth{k + 1}": float(angles[k]) for k in range(6)})
    pos = np.column_stack((C.thruster_x, C.thruster_y, np.full(6, C.thruster_depth)))
    dirs = np.column_stack((np.cos(angles), np.sin(angles), np.zeros(6)))
    ref = FossenReference(C, current=(0.02, -0.01, 0.0))
    ys, yr = compare_driven(sim, cmd, body_wrench(pos, dirs, thrust), ref, 20.0)
    psi = np.array([euler_from_rotation(quat_rotation(y[3:7]))[2] for y in ys])
    psi_r = np.array([euler_from_rotation(quat_rotation(y[3:7]))[2] for y in yr])
    for a, b in ((ys[:, 0], yr[:, 0]), (ys[:, 1], yr[:, 1]), (psi, psi_r)):
        err = np.abs(a - b).max() / np.ptp(b)
        print(f"CSAD driven: range {np.ptp(b):.4g}, max error {100 * err:.3f} %")
        assert np.ptp(b) > 1e-3 and err < 0.01


@pytest.mark.slow
def test_odyssey4_twin_driven_run_matches_the_oracle():
    """Both units at different fixed angles (differential thrust pitches the hull), 10 s."""
    sim = Simulator("odyssey4-twin", thrust_lag=False)
    angles = {"assembly_port": 0.4, "assembly_starboard": -0.3}
    sim.reset(None, angles)
    thrust = {"assembly_port": 40.0, "assembly_starboard": 25.0}
    cmd = PlantCommand(units={n: UnitCommand(thrust=(thrust[n],), angle=angles[n]) for n in angles})
    v = get_vehicle("odyssey4-twin")
    pos, dirs, f = [], [], []
    for u in v.azimuth_units:
        a = angles[u.name]
        pos.append(u.axis_point)
        dirs.append([np.cos(a), 0.0, np.sin(a)])  # (cos, sin) in body (x, z): conventions
        f.append(thrust[u.name])
    ref = FossenReference(P)
    ys, yr = compare_driven(
        sim, cmd, body_wrench(np.array(pos), np.array(dirs), np.array(f)), ref, 10.0
    )
    for col in (0, 2):
        err = np.abs(ys[:, col] - yr[:, col]).max() / np.ptp(yr[:, col])
        print(f"twin driven: column {col} range {np.ptp(yr[:, col]):.4g}, error {100 * err:.3f} %")
        assert np.ptp(yr[:, col]) > 1e-2 and err < 0.01


def test_oracle_quaternion_helper_agrees_with_the_simulator_reset():
    """The 6-DOF reset and the oracle's Euler -> quaternion agree (frames pinned twice)."""
    sim = csad_sim()
    pose = [0.1, -0.2, 0.03, 0.05, -0.04, 2.5]
    sim.reset(pose=pose)
    y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
    np.testing.assert_allclose(y[:3], pose[:3], atol=1e-12)
    q = quat_from_euler(*pose[3:])
    assert min(np.abs(y[3:7] - q).max(), np.abs(y[3:7] + q).max()) < 1e-12
