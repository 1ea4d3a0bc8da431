"""Physics of ``odyssey_sim.plant.hydrodynamics`` in the MuJoCo plant, each test with a reason
to fail.

Expected numbers come from the parameters and textbook formulas (or from the independent
reference ODE in ``tests/fossen_reference.py``), never from the module under test.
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
    quat_rotation,
    state_from_mujoco,
)
from odyssey_plant import odyssey_simulator

from odyssey_sim.conventions import pitch_quat_mj
from odyssey_sim.plant.hydrodynamics import Hydrodynamics, HydroSwitches
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

P = DEFAULT_PARAMS
INERTIA_ONLY = HydroSwitches(damping=False, buoyancy=False, fin_lift=False)


def vacuum_sim(params: VehicleParams = P, switches: HydroSwitches = INERTIA_ONLY) -> Simulator:
    """Plant with only the added-mass inertia (and its Munk/Coriolis terms), gravity off."""
    sim = odyssey_simulator(params, hydro=switches, thrust_lag=False)
    sim.model.opt.gravity[:] = 0.0
    return sim


def total_mass(params: VehicleParams) -> np.ndarray:
    return params.rigid_body_mass_matrix() + params.added_mass_matrix()


def body_accel_solve(sim: Simulator) -> np.ndarray:
    """nu_dot from the hydrodynamic solve after mj_forward (no time step taken)."""
    mujoco.mj_forward(sim.model, sim.data)
    qacc, _ = sim.hydro.solve(sim.data)
    return nu_dot_from_mujoco(sim.data.qpos, sim.data.qvel, qacc)


def body_accel_step(sim: Simulator, nsteps: int) -> np.ndarray:
    """nu_dot from real steps taken from rest: Fossen body velocity / elapsed time."""
    sim.step(nsteps)
    return sim.body_velocity() / (nsteps * sim.dt)


# ---- added mass is inertia in the body frame, at any attitude ------------------------------
@pytest.mark.parametrize("pitch_deg", [0.0, 45.0, 90.0])
@pytest.mark.parametrize("method", ["solve", "step"])
def test_surge_force_gives_surge_added_mass_acceleration(pitch_deg, method):
    """Body-x force F: body-x acceleration F / (m - X_udot), nothing along body z.

    A world-frame added mass (joint armature) would give F / (m - Z_wdot)-ish values at 90 deg.
    """
    sim = vacuum_sim()
    sim.reset(np.array([0.0, 0.0, np.radians(pitch_deg), 0.0, 0.0, 0.0]))
    force = 100.0
    sim.set_body_wrench((force, 0.0, 0.0))
    acc = body_accel_solve(sim) if method == "solve" else body_accel_step(sim, 3)
    expected = force / (P.mass - P.x_udot)
    assert acc[0] == pytest.approx(expected, rel=0.005)
    assert abs(acc[2]) < 1e-6 * expected
    assert np.abs(acc[3:]).max() < 1e-6 * expected


@pytest.mark.parametrize("pitch_deg", [0.0, 45.0, 90.0])
@pytest.mark.parametrize("method", ["solve", "step"])
def test_heave_force_without_fin_cross_term(pitch_deg, method):
    """Body-z force with Z_qdot = M_wdot = 0: acceleration F / (m - Z_wdot), no pitch."""
    params = P.replace(z_qdot=0.0, m_wdot=0.0)
    sim = vacuum_sim(params)
    sim.reset(np.array([0.0, 0.0, np.radians(pitch_deg), 0.0, 0.0, 0.0]))
    force = 100.0
    sim.set_body_wrench((0.0, 0.0, force))
    acc = body_accel_solve(sim) if method == "solve" else body_accel_step(sim, 3)
    expected = force / (params.mass - params.z_wdot)
    assert acc[2] == pytest.approx(expected, rel=0.005)
    assert abs(acc[0]) < 1e-6 * expected
    assert abs(acc[4]) < 1e-6 * expected


@pytest.mark.parametrize("pitch_deg", [0.0, 45.0, 90.0])
@pytest.mark.parametrize("method", ["solve", "step"])
def test_heave_force_with_fin_cross_term(pitch_deg, method):
    """Default fins: the (w, q) block of (M_RB + M_A)^-1 gives heave ~F/854.4 and a pitch."""
    sim = vacuum_sim()
    sim.reset(np.array([0.0, 0.0, np.radians(pitch_deg), 0.0, 0.0, 0.0]))
    force = 100.0
    sim.set_body_wrench((0.0, 0.0, force))
    acc = body_accel_solve(sim) if method == "solve" else body_accel_step(sim, 3)
    m_wq = total_mass(P)[np.ix_([2, 4], [2, 4])]
    expected = np.linalg.inv(m_wq) @ np.array([force, 0.0])
    assert 1.0 / np.linalg.inv(m_wq)[0, 0] == pytest.approx(854.4, abs=0.1)
    assert acc[2] == pytest.approx(expected[0], rel=0.005)
    assert acc[4] == pytest.approx(expected[1], rel=0.005)
    # and it is *not* the uncoupled value: the cross term is really there (1 % away)
    assert abs(acc[2] / (force / (P.mass - P.z_wdot)) - 1.0) > 0.005


# ---- energy and momentum of the free tumbling body + fluid -----------------------------------
_RNG = np.random.default_rng(2024)
#: random 6-DOF velocity: up to 0.3 m/s and 0.4 rad/s per axis (a hard tumble for an AUV)
NU0 = np.concatenate((_RNG.uniform(-0.3, 0.3, 3), _RNG.uniform(-0.4, 0.4, 3)))
#: a faster tumble (|w| = 0.9 rad/s) for the integrator-convergence check
NU_FAST = np.array([0.35, -0.25, 0.3, 0.6, -0.45, 0.5])
T_TUMBLE = 20.0


def tumble_mujoco(sim: Simulator, nu0: np.ndarray = NU0, sample: float = 0.05):
    every = int(round(sample / sim.dt))
    y0 = np.concatenate((np.zeros(3), [1.0, 0.0, 0.0, 0.0], nu0))
    qpos, qvel = mujoco_from_state(y0)
    sim.reset()
    sim.data.qpos[:7] = qpos
    sim.data.qvel[:6] = qvel
    mujoco.mj_forward(sim.model, sim.data)
    ys = [state_from_mujoco(sim.data.qpos, sim.data.qvel)]
    for _ in range(int(round(T_TUMBLE / sim.dt)) // every):
        sim.step(every)
        ys.append(state_from_mujoco(sim.data.qpos, sim.data.qvel))
    return np.array(ys)


def energy(ys: np.ndarray, params: VehicleParams = P) -> np.ndarray:
    m = total_mass(params)
    return np.array([0.5 * y[7:] @ m @ y[7:] for y in ys])


def impulse(ys: np.ndarray, params: VehicleParams = P) -> np.ndarray:
    """World linear and angular impulse of body + fluid (conserved with no external force)."""
    m = total_mass(params)
    out = []
    for y in ys:
        rot = quat_rotation(y[3:7])
        mom = m @ y[7:]
        p_w = rot @ mom[:3]
        out.append(np.concatenate((p_w, rot @ mom[3:] + np.cross(y[:3], p_w))))
    return np.array(out)


def rel_drift(series: np.ndarray) -> float:
    return float(np.abs(series - series[0]).max() / np.abs(series[0]).max())


def test_tumbling_energy_is_conserved_in_mujoco():
    """Damping, buoyancy, gravity and thrust off: 1/2 nu^T (M_RB + M_A) nu constant to 1 %."""
    ys = tumble_mujoco(vacuum_sim())
    e = energy(ys)
    drift = rel_drift(e)
    print(f"MuJoCo tumbling energy drift over {T_TUMBLE} s: {100 * drift:.4f} %")
    assert drift < 0.01
    # it really tumbles: the attitude goes all over the place and the velocity changes
    euler = np.array([euler_from_rotation(quat_rotation(y[3:7])) for y in ys])
    assert np.ptp(euler[:, 0]) > 3.0 and np.ptp(euler[:, 2]) > 3.0
    assert np.abs(ys[:, 7:] - NU0).max() > 0.2


def test_tumbling_energy_error_is_first_order_in_the_timestep():
    """What drift remains is the semi-implicit Euler step's, not missing physics: it halves
    when the step halves (a missing or wrong term would give an O(1) drift at any step)."""
    drifts = []
    for dt in (0.002, 0.001):
        sim = odyssey_simulator(hydro=INERTIA_ONLY, thrust_lag=False, timestep=dt)
        sim.model.opt.gravity[:] = 0.0
        drifts.append(rel_drift(energy(tumble_mujoco(sim, NU_FAST))))
    print(
        f"fast tumble energy drift: {100 * drifts[0]:.3f} % (2 ms), {100 * drifts[1]:.3f} % (1 ms)"
    )
    assert drifts[0] < 0.01
    assert drifts[0] / drifts[1] == pytest.approx(2.0, rel=0.1)


def test_tumbling_impulse_is_conserved_in_mujoco():
    """Kirchhoff: world linear and angular impulse of body + fluid are constant (1 %).

    This catches a missing ``C_A`` even where energy does not (``C_RB`` alone is skew).
    """
    ys = tumble_mujoco(vacuum_sim())
    imp = impulse(ys)
    drift = float(np.abs(imp - imp[0]).max(axis=0).max() / np.abs(imp[0]).max())
    print(f"MuJoCo tumbling impulse drift: {100 * drift:.4f} %")
    assert drift < 0.01


@pytest.mark.slow
def test_energy_test_has_teeth_mujoco_without_munk_terms():
    """The same MuJoCo run with the Munk/Coriolis terms removed breaks energy conservation
    (on the NumPy reference step, whose wrench is replaced)."""
    sim = odyssey_simulator(P, hydro=INERTIA_ONLY, thrust_lag=False, compiled=False)
    sim.model.opt.gravity[:] = 0.0
    no_munk = Hydrodynamics(
        sim.model, sim.vehicle.hull, switches=HydroSwitches(False, False, False, False)
    )  # wrench without any added-mass term
    sim.hydro._wrench = no_munk._wrench  # keep the added-mass inertia, drop its velocity terms
    drift = rel_drift(energy(tumble_mujoco(sim)))
    print(f"MuJoCo without Munk terms: energy drift {100 * drift:.1f} %")
    assert drift > 0.05


@pytest.mark.parametrize(
    ("coriolis", "energy_ok", "impulse_ok"),
    [("full", True, True), ("none", True, False), ("naive", False, False)],
)
@pytest.mark.slow
def test_conservation_tests_have_teeth_reference(coriolis, energy_ok, impulse_ok):
    """Reference ODE: correct model conserves both; dropping C_A breaks the impulse; the
    world-frame ("naive") added mass breaks the energy as well."""
    ref = FossenReference(P, damping=False, buoyancy=False, gravity=False, fin_lift=False)
    ref.coriolis = coriolis
    y0 = np.concatenate((np.zeros(3), [1.0, 0.0, 0.0, 0.0], NU0))
    _, ys = ref.simulate(y0, [(T_TUMBLE, (0.0, 0.0, 0.0), np.zeros(6))], 0.05)
    e_drift = rel_drift(energy(ys))
    imp = impulse(ys)
    i_drift = float(np.abs(imp - imp[0]).max() / np.abs(imp[0]).max())
    print(f"reference coriolis={coriolis}: energy {e_drift:.3g}, impulse {i_drift:.3g} (relative)")
    assert (e_drift < 0.01) == energy_ok
    assert (i_drift < 0.01) == impulse_ok
    if coriolis == "full":
        assert e_drift < 1e-7 and i_drift < 1e-7


# ---- hydrostatics ------------------------------------------------------------------------------
def zero_crossing_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Angular frequency from linearly interpolated zero crossings (first to last)."""
    idx = np.nonzero(np.sign(x[:-1]) * np.sign(x[1:]) < 0)[0]
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    assert len(tc) >= 8, "need several cycles"
    half_period = (tc[-1] - tc[0]) / (len(tc) - 1)
    return float(np.pi / half_period)


def peaks(x: np.ndarray) -> np.ndarray:
    i = np.nonzero((np.abs(x[1:-1]) >= np.abs(x[:-2])) & (np.abs(x[1:-1]) > np.abs(x[2:])))[0]
    return np.abs(x[1:-1][i])


def run_attitude(sim: Simulator, quat_mj: np.ndarray, duration: float):
    sim.reset()
    sim.data.qpos[3:7] = quat_mj
    mujoco.mj_forward(sim.model, sim.data)
    t, ang = (
        [0.0],
        [euler_from_rotation(quat_rotation(state_from_mujoco(sim.data.qpos, sim.data.qvel)[3:7]))],
    )
    for _ in range(int(round(duration / sim.dt))):
        sim.step()
        t.append(sim.time)
        y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
        ang.append(euler_from_rotation(quat_rotation(y[3:7])))
    return np.array(t), np.array(ang)


def roll_quat_mj(phi: float) -> np.ndarray:
    # roll about body x; x is the same axis in MuJoCo and Fossen frames
    return np.array([np.cos(phi / 2), np.sin(phi / 2), 0.0, 0.0])


@pytest.mark.slow
def test_pitch_oscillates_at_hydrostatic_frequency():
    """Damping off, released at 10 deg: omega = sqrt(W BG / (I_yy - M_qdot)) within 2 %."""
    sim = odyssey_simulator(hydro=HydroSwitches(damping=False))
    t, ang = run_attitude(sim, pitch_quat_mj(np.radians(10.0)), 25.0)
    theta = ang[:, 1]
    omega = zero_crossing_frequency(t, theta)
    formula = np.sqrt(P.weight * P.bg / (P.iyy - P.m_qdot))
    # with heave free, the fin cross term lowers the effective inertia a little (-> 1.53)
    m_wq = total_mass(P)[np.ix_([2, 4], [2, 4])]
    coupled = np.sqrt(P.weight * P.bg * np.linalg.inv(m_wq)[1, 1])
    print(f"pitch: measured {omega:.4f}, formula {formula:.4f}, heave-coupled {coupled:.4f} rad/s")
    assert omega == pytest.approx(formula, rel=0.02)
    # finite amplitude: pendulum period grows by ~ 1 + theta0^2 / 16
    assert omega == pytest.approx(coupled / (1 + np.radians(10.0) ** 2 / 16), rel=0.002)
    assert peaks(theta).min() > np.radians(9.9)  # no damping: amplitude kept


@pytest.mark.slow
def test_pitch_decays_with_damping():
    """Released at 10 deg the pitch decays monotonically, between two linear envelopes: faster
    than the skin friction alone would make it (the quadratic drag acts) and slower than the
    drag's describing function at the *initial* amplitude (its effective damping falls as the
    amplitude does)."""
    sim = odyssey_simulator()
    t, ang = run_attitude(sim, pitch_quat_mj(np.radians(10.0)), 30.0)
    theta = ang[:, 1]
    pk_idx = [i for i in range(1, len(theta) - 1) if theta[i - 1] < theta[i] >= theta[i + 1]]
    pk = theta[pk_idx]
    assert np.all(np.diff(pk) < 0)
    omega = 1.53
    inertia = P.iyy - P.m_qdot
    zeta_skin = -P.m_q / (2 * inertia * omega)
    # describing function of the hull's d |q| q and the fins' d_f |x_f q| x_f q (arm x_f) at
    # the pitch-rate amplitude omega * 10 deg
    d_pitch = -P.m_qq + P.fin_drag * abs(P.fin_x) ** 3
    d_eq = -P.m_q + 8 / (3 * np.pi) * d_pitch * omega * np.radians(10.0)
    zeta_initial = d_eq / (2 * inertia * omega)
    t_last = t[pk_idx[-1]]
    slow = np.radians(10.0) * np.exp(-zeta_skin * omega * t_last)
    fast = np.radians(10.0) * np.exp(-zeta_initial * omega * t_last)
    print(
        f"last peak {np.degrees(pk[-1]):.2f} deg in ({np.degrees(fast):.2f}, "
        f"{np.degrees(slow):.2f})"
    )
    assert fast < pk[-1] < slow


@pytest.mark.slow
def test_roll_oscillates_at_hydrostatic_frequency():
    """Roll restores too: omega = sqrt(W BG / (I_xx - K_pdot)) within 2 %, undamped."""
    sim = odyssey_simulator(hydro=HydroSwitches(damping=False))
    t, ang = run_attitude(sim, roll_quat_mj(np.radians(10.0)), 10.0)
    phi = ang[:, 0]
    omega = zero_crossing_frequency(t, phi)
    formula = np.sqrt(P.weight * P.bg / (P.ixx - P.k_pdot))
    print(f"roll: measured {omega:.4f}, formula {formula:.4f} rad/s")
    assert omega == pytest.approx(formula, rel=0.02)
    assert peaks(phi).min() > np.radians(9.9)
    assert np.abs(ang[:, 1:]).max() < 1e-9  # a pure roll stays a pure roll


@pytest.mark.slow
def test_roll_decays_with_damping():
    sim = odyssey_simulator()
    t, ang = run_attitude(sim, roll_quat_mj(np.radians(10.0)), 30.0)
    pk = peaks(ang[:, 0])
    assert np.all(np.diff(pk) < 0)
    assert pk[-1] < 0.5 * np.radians(10.0)


def test_neutral_vehicle_stays_put_at_hover():
    """Neutral buoyancy, level: W and B cancel, no acceleration."""
    sim = odyssey_simulator()
    acc = body_accel_solve(sim)
    assert np.abs(acc).max() < 1e-9


def test_gravity_parameter_reaches_mujoco():
    """params.gravity must reach MuJoCo's <option gravity>, else a 'neutral' vehicle sinks."""
    params = P.replace(gravity=9.0)
    sim = odyssey_simulator(params)
    assert sim.model.opt.gravity[2] == pytest.approx(-params.gravity)
    assert np.abs(body_accel_solve(sim)).max() < 1e-9


# ---- fast scalar path == NumPy reference path ------------------------------------------------
@pytest.mark.parametrize(
    "switches",
    [HydroSwitches(), INERTIA_ONLY, HydroSwitches(added_mass=False), HydroSwitches(fin_lift=False)],
)
@pytest.mark.parametrize("current", [(0.0, 0.0, 0.0), (0.1, 0.0, 0.05), (-0.2, 0.15, 0.07)])
def test_fast_apply_matches_numpy_solve(switches, current):
    sim = odyssey_simulator(current=current, hydro=switches)
    rng = np.random.default_rng(abs(hash((current, switches))) % 2**32)
    for _ in range(10):
        quat = rng.normal(size=4)
        sim.data.qpos[:3] = rng.normal(size=3)
        sim.data.qpos[3:7] = quat / np.linalg.norm(quat)
        sim.data.qpos[7] = rng.uniform(-20, 20)
        sim.data.qvel[:] = rng.normal(size=sim.model.nv)
        sim.data.ctrl[:] = rng.uniform(-1, 1, size=sim.model.nu) * 50
        if sim.model.na:
            sim.data.act[:] = rng.uniform(-50, 50, size=sim.model.na)
        w = rng.normal(size=6) * 30
        sim.set_body_wrench(w[:3], w[3:])
        mujoco.mj_forward(sim.model, sim.data)
        _, want = sim.hydro.solve(sim.data)
        sim.data.qfrc_applied[:] = np.nan
        sim.hydro.apply(sim.data)
        got = sim.data.qfrc_applied.copy()
        assert np.all(np.isfinite(got))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
