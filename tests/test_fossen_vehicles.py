"""Fossen's vehicles as data (supply, semisub) and the description terms they need: each term
against an independent formula, the open-loop plant against an independent integration of the
published equations (``tests/fossen_reference.py``, written from the source numbers in the
source's own form and reference point), and the validation messages.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from fossen_reference import (
    point_pose_from_mujoco,
    semisub_dp_reference,
    supply_dp_reference,
)

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import PlantCommand
from odyssey_sim.plant.hydrodynamics import Hydrodynamics
from odyssey_sim.plant.mjcf import build_mjcf
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.semisub import DEFAULT_SEMISUB_PARAMS as MP
from odyssey_sim.vehicles.spec import (
    Hull,
    VehicleSpec,
    hull_about_reference_point,
    move_matrix,
    rigid_body_about_cg,
    transport,
)
from odyssey_sim.vehicles.supply import DEFAULT_SUPPLY_PARAMS as SP

FLIP = np.diag([1.0, -1.0, -1.0])
#: Stepped thrust (N) of the six thrusters (tunnel 1-4, main 5-6): mixed signs, all axes.
SUPPLY_FORCES = np.array([100e3, 60e3, -40e3, 80e3, 400e3, 300e3])
SEMISUB_FORCES = np.array([50e3, 30e3, -200e3, 300e3, 1.0e6, 0.6e6])
TIMES = np.arange(1.0, 61.0, 1.0)


# ---- the transforms, against rigid-body kinematics written out -------------------------------
def test_transport_is_rigid_body_kinematics_and_energy_is_invariant():
    rng = np.random.default_rng(3)
    r = rng.normal(size=3) * 5  # P from O
    nu_o = rng.normal(size=6)
    nu_p = transport(r) @ nu_o
    np.testing.assert_allclose(nu_p[:3], nu_o[:3] + np.cross(nu_o[3:], r), rtol=1e-14)
    np.testing.assert_array_equal(nu_p[3:], nu_o[3:])
    a = rng.normal(size=(6, 6))
    m_o = a @ a.T + 6 * np.eye(6)
    m_p = move_matrix(m_o, r)
    # the same kinetic energy for the same motion, seen from either point
    assert nu_p @ m_p @ nu_p == pytest.approx(nu_o @ m_o @ nu_o, rel=1e-12)
    # a wrench at P moved to O: force unchanged, moment + r x f (the H^T rule)
    f_p = rng.normal(size=6)
    tau_o = transport(r).T @ f_p
    np.testing.assert_allclose(tau_o[3:], f_p[3:] + np.cross(r, f_p[:3]), rtol=1e-13)


def test_rigid_body_about_cg_inverts_the_parallel_axis_theorem():
    m, r_g = 1234.0, np.array([0.3, -0.2, 0.7])
    i_g = np.array([[900.0, 12.0, -30.0], [12.0, 1500.0, 8.0], [-30.0, 8.0, 1700.0]])
    m_o = np.zeros((6, 6))
    m_o[:3, :3] = m * np.eye(3)
    m_o[:3, 3:] = m * np.cross(np.eye(3), r_g).T  # column j: m e_j x r_g (M12 w = m w x r_g)
    m_o[3:, :3] = m_o[:3, 3:].T
    m_o[3:, 3:] = i_g + m * (r_g @ r_g * np.eye(3) - np.outer(r_g, r_g))  # Steiner
    mass, r, inertia = rigid_body_about_cg(m_o)
    assert mass == m
    np.testing.assert_allclose(r, r_g, rtol=1e-14)
    np.testing.assert_allclose(inertia, i_g, rtol=1e-12, atol=1e-10)
    # and the moved M_RB is block diagonal about the CG
    m_cg = move_matrix(m_o, r_g)
    np.testing.assert_allclose(m_cg[:3, 3:], 0.0, atol=1e-10)
    np.testing.assert_allclose(m_cg[3:, 3:], i_g, rtol=1e-12)


def test_semisub_inertia_has_products_and_mujoco_gets_the_full_tensor():
    hull = get_vehicle("semisub").hull
    i_g = hull.inertia_tensor()
    assert i_g[0, 2] != 0.0  # the published M_RB about CO implies a product of inertia
    model = mujoco.MjModel.from_xml_string(build_mjcf(get_vehicle("semisub")))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    m = np.zeros((6, 6))
    mujoco.mj_fullM(model, data, m)
    np.testing.assert_allclose(m[3:, 3:], FLIP @ i_g @ FLIP, rtol=1e-9)
    # the CG-frame M_RB + M_A equals the published total about CO moved by H (kinetic energy)
    rng = np.random.default_rng(0)
    total_o = MP.rigid_body_mass() + MP.added_mass()
    total_cg = hull.rigid_body_mass_matrix() + hull.added_mass_matrix()
    r_co = -MP.r_g()  # CO from the CG
    for _ in range(3):
        nu_cg = rng.normal(size=6)
        nu_o = np.concatenate((nu_cg[:3] + np.cross(nu_cg[3:], r_co), nu_cg[3:]))
        assert nu_cg @ total_cg @ nu_cg == pytest.approx(nu_o @ total_o @ nu_o, rel=1e-9)


def test_point_restoring_linearizes_to_h_transpose_g_h():
    """The plant's exact restoring at CO, differentiated numerically about the equilibrium,
    is ``Hull.restoring_matrix()`` (``H^T G_CO H``), which the linear models use."""
    sim = Simulator("semisub", compiled=False)
    hydro: Hydrodynamics = sim.hydro
    g_cg = sim.vehicle.hull.restoring_matrix()
    eps = 1e-6
    jac = np.zeros((6, 3))
    for k, dof in enumerate((2, 3, 4)):
        cols = []
        for sgn in (1.0, -1.0):
            eta = np.zeros(6)
            eta[dof] = sgn * eps
            sim.reset(pose=eta)
            rot = sim.data.xmat[hydro.hull_id].reshape(3, 3)
            w = hydro.wrench(rot, np.zeros(3), np.zeros(3), sim.data.qpos[:3])
            w_b = w.copy()
            w_b[:3] -= hydro.buoyancy_force * rot[2, :]  # buoyancy = weight at the CG
            cols.append(np.concatenate((FLIP @ w_b[:3], FLIP @ w_b[3:])))
        jac[:, k] = -(cols[0] - cols[1]) / (2 * eps)
    scale = np.abs(g_cg).max()
    np.testing.assert_allclose(jac, g_cg[:, 2:5], atol=1e-6 * scale)
    # CO is 0.52 m ahead of the CG: a heave-pitch coupling x_CO G33 appears about the CG
    assert g_cg[4, 2] == pytest.approx(g_cg[2, 4]) and abs(g_cg[2, 4]) == pytest.approx(
        abs(MP.r_g()[0]) * MP.restoring()[2, 2], rel=1e-12
    )


# ---- open loop against the published equations ------------------------------------------------
def _run(vehicle, forces, current=(0.0, 0.0, 0.0), compiled=None):
    sim = Simulator(vehicle, thrust_lag=False, current=current, compiled=compiled)
    names = [t.name for t in sim.vehicle.fixed_thrusters]
    sim.apply_command(PlantCommand(units={}, fixed=dict(zip(names, forces, strict=True))))
    out, t = [], 0.0
    for t_end in TIMES:
        sim.step(int(round((t_end - t) / sim.dt)))
        t = t_end
        out.append(sim.data.qpos.copy())
    return out


def _relative_errors(plant: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Per sample and DOF: |plant - ref| over the DOF's largest |ref| in 60 s."""
    return np.abs(plant - ref) / np.abs(ref).max(axis=0)


def supply_open_loop_errors(vehicle="supply", current=(0.0, 0.0)):
    ref = supply_dp_reference(SP, SUPPLY_FORCES, 60.0, current=current, t_eval=TIMES).y[:3].T
    qs = _run(vehicle, SUPPLY_FORCES, (*current, 0.0))
    plant = np.array([point_pose_from_mujoco(q, np.zeros(3)) for q in qs])[:, [0, 1, 5]]
    return _relative_errors(plant, ref)


def semisub_open_loop_errors(vehicle="semisub"):
    ref = semisub_dp_reference(MP, SEMISUB_FORCES, 60.0, t_eval=TIMES).y[:6].T
    qs = _run(vehicle, SEMISUB_FORCES)
    plant = np.array([point_pose_from_mujoco(q, -MP.r_g()) for q in qs])
    return _relative_errors(plant, ref)


@pytest.mark.parametrize("current", [(0.0, 0.0), (0.3, -0.2)])
def test_supply_open_loop_reproduces_the_published_model(current):
    err = supply_open_loop_errors(current=current)
    assert err.max() < 1e-3, err.max(axis=0)  # <= 1 % required; Euler at 2 ms gives 6e-5
    assert err[9].max() < 1e-4


def test_semisub_open_loop_reproduces_the_published_model():
    """All six DOFs of the point CO (heave, roll and pitch are excited through CO's
    couplings) within 1 % of their 60 s range at every second."""
    err = semisub_open_loop_errors()
    assert err.max() < 1e-2, err.max(axis=0)
    assert err[59].max() < 1e-3


def _vehicle_with(name: str, **hull_changes) -> VehicleSpec:
    v = get_vehicle(name)
    return dataclasses.replace(v, hull=dataclasses.replace(v.hull, **hull_changes))


def test_the_low_speed_model_has_teeth():
    """With Coriolis on (the physical model) the supply vessel leaves the published low-speed
    response by far more than the 1 % tolerance: the terms removed are not negligible here."""
    err = supply_open_loop_errors(_vehicle_with("supply", coriolis=True))
    assert err.max() > 0.05


def test_restoring_at_co_and_the_low_speed_model_have_teeth_on_the_semisub():
    """G applied at the CG instead of CO misses the published heave (CO is 0.52 m ahead of the
    CG, so pitch moves its heave); Coriolis on misses sway, heave and roll."""
    v = get_vehicle("semisub")
    assert v.hull.restoring_point[2] == pytest.approx(-MP.r_g()[2])
    err = semisub_open_loop_errors(_vehicle_with("semisub", restoring_point=(0.0, 0.0, 0.0)))
    assert err[:, 2].max() > 0.2
    err = semisub_open_loop_errors(_vehicle_with("semisub", coriolis=True))
    assert err[:, [1, 3]].max() > 0.2


@pytest.mark.parametrize("name", ["supply", "semisub"])
def test_compiled_loop_is_bitwise_the_numpy_reference(name):
    """The two new terms (restoring at a point, the low-speed model) in both step
    implementations, with a current (the low-speed model's absolute velocity)."""
    v = get_vehicle(name)
    forces = SUPPLY_FORCES if name == "supply" else SEMISUB_FORCES
    sims = [
        Simulator(v, thrust_lag=True, current=(0.3, -0.2, 0.0), compiled=c) for c in (True, False)
    ]
    assert sims[0].compiled and not sims[1].compiled
    for sim in sims:
        sim.reset(pose=(1.0, -2.0, 0.3, 0.02, -0.01, 0.4), velocity=(0.5, 0.2, 0.1, 0.01, 0, 0.02))
        names = [t.name for t in v.fixed_thrusters]
        sim.apply_command(PlantCommand(units={}, fixed=dict(zip(names, forces, strict=True))))
        sim.step(1500)
    np.testing.assert_array_equal(sims[0].data.qpos, sims[1].data.qpos)
    np.testing.assert_array_equal(sims[0].data.qvel, sims[1].data.qvel)


def test_coefficient_record_of_a_hull_without_the_new_terms_is_unchanged():
    from odyssey_sim.plant import compiled_step

    for name in ("odyssey4", "csad"):
        rec = compiled_step.coefficients(Simulator(name, compiled=False).hydro)[0]
        assert rec["low_speed_on"] == 0 and rec["point_restoring_on"] == 0
    rec = compiled_step.coefficients(Simulator("semisub", compiled=False).hydro)[0]
    assert rec["low_speed_on"] == 1 and rec["point_restoring_on"] == 1
    assert rec["restoring_on"] == 0 and rec["added_mass_on"] == 0


# ---- validation: names the entry and the numbers, scale-free -----------------------------------
def _hull(**changes) -> Hull:
    base = dict(
        mass=100.0,
        inertia=(10.0, 20.0, 25.0),
        added_mass=np.diag([10.0, 20.0, 30.0, 1.0, 2.0, 3.0]),
        linear_damping=np.eye(6),
        quadratic_damping=(0.0,) * 6,
        buoyancy=981.0,
        center_of_buoyancy=(0.0, 0.0, -0.1),
        length=2.0,
        diameter=0.5,
    )
    base.update(changes)
    return Hull(**base)


def test_asymmetric_added_mass_names_matrix_entry_and_numbers():
    m_a = np.diag([10.0, 20.0, 30.0, 1.0, 2.0, 3.0])
    m_a[1, 5], m_a[5, 1] = 0.5, 0.2
    with pytest.raises(
        InputError, match=r"M_A is not symmetric: entry \[1, 5\] \(sway-yaw\) = 0.5"
    ):
        _hull(added_mass=m_a)


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e7])
def test_checks_scale_with_the_vehicle(scale):
    """The same relative asymmetry is accepted (1e-12) or refused (1e-6) at every size."""
    m_a = np.diag([10.0, 20.0, 30.0, 1.0, 2.0, 3.0]) * scale
    fields = dict(mass=100.0 * scale, inertia=(10.0 * scale, 20.0 * scale, 25.0 * scale))
    fields["buoyancy"] = 981.0 * scale
    ok = m_a.copy()
    ok[0, 4] = 1e-12 * scale
    _hull(added_mass=ok, **fields)
    bad = m_a.copy()
    bad[0, 4] = 1e-6 * 30 * scale
    with pytest.raises(InputError, match=r"entry \[0, 4\] \(surge-pitch\)"):
        _hull(added_mass=bad, **fields)


def test_indefinite_mass_names_the_mode():
    m_a = np.diag([10.0, 20.0, 30.0, 1.0, 2.0, 3.0])
    m_a[0, 4] = m_a[4, 0] = 100.0  # couples surge and pitch beyond sqrt(M_00 M_44)
    with pytest.raises(
        InputError, match=r"M_RB \+ M_A is not positive definite.*(pitch.*surge|surge.*pitch)"
    ):
        _hull(added_mass=m_a)


def test_inertia_triangle_inequality_is_refused_by_the_hull():
    with pytest.raises(InputError, match=r"triangle inequality.*50.*exceeds.*30"):
        _hull(inertia=(10.0, 20.0, 50.0))
    with pytest.raises(InputError, match="hull.inertia is not symmetric"):
        _hull(inertia=[[10.0, 1.0, 0.0], [0.0, 20.0, 0.0], [0.0, 0.0, 25.0]])
    assert _hull(inertia=[[10.0, 1.0, 0.0], [1.0, 20.0, 0.0], [0.0, 0.0, 25.0]])


def test_buoyancy_message_prints_both_numbers():
    g = np.diag([0.0, 0.0, 1e4, 50.0, 1e3, 0.0])
    with pytest.raises(InputError, match=r"buoyancy 900 N, weight m g = 100 x 9.81 = 981 N"):
        _hull(restoring=g, buoyancy=900.0, center_of_buoyancy=(0.0, 0.0, 0.0))


def test_surface_vessel_needs_no_diameter_a_submerged_hull_does():
    g = np.diag([0.0, 0.0, 1e4, 50.0, 1e3, 0.0])
    hull = _hull(
        restoring=g, diameter=None, beam=0.5, draft=0.2, center_of_buoyancy=(0.0, 0.0, 0.0)
    )
    assert hull.diameter is None
    with pytest.raises(InputError, match="give the diameter"):
        _hull(diameter=None)


def test_reference_point_builder_checks_r_g_against_m_rb():
    with pytest.raises(InputError, match="r_g"):
        hull_about_reference_point(
            r_g=(0.0, 0.0, 0.0),
            rigid_body_mass=MP.rigid_body_mass(),
            added_mass=MP.added_mass(),
            linear_damping=MP.damping(),
            restoring=MP.restoring(),
            length=84.6,
            beam=96.6,
            draft=19.6,
        )
    bad = MP.rigid_body_mass()
    bad[0, 1] = 1e6
    with pytest.raises(InputError, match=r"M_RB.*symmetric|M_RB\[0, 1\]"):
        rigid_body_about_cg(bad)


def test_submerged_hull_about_a_reference_point_puts_the_cb_exactly():
    """B at r_b from O becomes a CB at r_b - r_g from the CG: the restoring moment is then
    exact at any attitude (W (r_g - r_b) x R^T e_z), not a first-order shift."""
    r_g, r_b = np.array([0.1, 0.0, 0.05]), np.array([0.1, 0.0, -0.02])
    hull = hull_about_reference_point(
        r_g=r_g,
        mass=50.0,
        inertia=(1.0, 4.0, 4.0),
        added_mass=np.diag([5.0, 40.0, 40.0, 0.1, 3.0, 3.0]),
        linear_damping=np.eye(6),
        center_of_buoyancy=r_b,
        length=1.6,
        diameter=0.19,
    )
    np.testing.assert_allclose(hull.center_of_buoyancy, r_b - r_g)
    assert hull.buoyancy == pytest.approx(50.0 * 9.81)


# ---- every command works with them: linearize, view, recording, env, check --------------------
def _dp_controller(name: str):
    """The vehicle's default controller with its default options (what ``run`` builds)."""
    from odyssey_sim.registry import make_controller

    v = get_vehicle(name)
    return make_controller(v.default_controller, vehicle=name, **dict(v.default_controller_options))


@pytest.mark.parametrize("name", ["supply", "semisub"])
def test_linearize_identified_equals_analytic(name):
    """The finite-difference linearization of the plant (with the low-speed terms and the
    restoring at CO) equals the analytic model of the held DOFs (plant damping)."""
    from odyssey_sim.linear.model import dof_linear_model
    from odyssey_sim.plant.identification import linearize_mujoco_dofs, max_relative_difference

    analytic = dof_linear_model(name, damping="plant")
    identified = linearize_mujoco_dofs(name)
    assert max_relative_difference(identified.A, analytic.A) < 1e-5


class _FakeViewer:
    """The passive-viewer surface :func:`odyssey_sim.viewer.live.view` uses (no display)."""

    def __init__(self, model, data, key_callback=None, show_left_ui=True, show_right_ui=True):
        self.model, self.data = model, data
        self.cam = mujoco.MjvCamera()
        self.user_scn = mujoco.MjvScene(model, 1000)
        self.running = True

    def lock(self):
        import contextlib

        return contextlib.nullcontext()

    def sync(self):
        pass

    def is_running(self):
        return self.running

    def close(self):
        self.running = False


@pytest.mark.parametrize("name", ["supply", "semisub"])
def test_view_loop_builds_and_matches_the_headless_run(name):
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.viewer import live

    res = live.view(
        _dp_controller(name),
        speed=live.MAX_SPEED,
        duration=1.0,
        launch=lambda m, d, **kw: _FakeViewer(m, d, **kw),
    )
    ref = run_closed_loop(_dp_controller(name), "ship-dp", duration=1.0).trajectory
    np.testing.assert_array_equal(res.qpos[0:3], ref.pos_mj[-1])


@pytest.mark.parametrize("name", ["supply", "semisub"])
def test_recording_scene_has_the_ship_and_every_thruster(name, tmp_path):
    from rerun.chunk import RrdReader

    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.io.recording.writer import save_recording

    result = run_closed_loop(_dp_controller(name), "ship-dp", duration=2.0)
    path = save_recording(result.trajectory, tmp_path / "run.rrd", model=result.model)
    entities = {ch.entity_path for ch in RrdReader(path).store().stream().to_chunks()}
    assert "/world/hull/geom/hull" in entities
    for t in get_vehicle(name).fixed_thrusters:
        assert f"/world/hull/thrust/{t.name}" in entities


@pytest.mark.parametrize("name", ["supply", "semisub"])
def test_gymnasium_env_runs_the_ship(name):
    import gymnasium as gym

    from odyssey_sim import envs

    env = gym.make(envs.env_id(name), duration=2.0, control_period=0.5)
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.scenario.name == "ship-dp"
    obs, reward, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
    assert np.all(np.isfinite(obs)) and np.isfinite(reward) and not terminated


def test_check_cases_exist_for_the_ships():
    from odyssey_sim.resources import baseline_dir
    from odyssey_sim.studies.regression import CASES

    names = {c.name for c in CASES}
    for case in ("dp-allocation-supply", "dp-allocation-semisub"):
        assert case in names
        assert (baseline_dir() / f"{case}.json").is_file()


# ---- world-fixed point loads (a payload's weight) ---------------------------------------------
def _csad_with_payload(weight: float, position) -> VehicleSpec:
    from odyssey_sim.vehicles.spec import PointLoad

    return _vehicle_with("csad", loads=(PointLoad(position, (0.0, 0.0, weight)),))


def test_payload_weight_settles_at_g_inverse_of_its_wrench():
    """A 10 N weight at (0.3, 0.05, -0.1) m: the static offset solves ``G [Z, phi, theta] =
    [W, y W, -x W]`` (the load's heave force and its moments about the CG, Fossen eq. 4.35);
    the load stays vertical as the hull tilts (second order here)."""
    from fossen_reference import euler_from_rotation, quat_rotation, state_from_mujoco

    w, r = 10.0, np.array([0.3, 0.05, -0.1])
    sim = Simulator(_csad_with_payload(w, tuple(r)), thrust_lag=False)
    sim.step(25_000)  # 50 s: heave, roll and pitch damped
    g = sim.vehicle.hull.restoring_matrix()[np.ix_([2, 3, 4], [2, 3, 4])]
    moment = np.cross(r, [0.0, 0.0, w])
    want = np.linalg.solve(g, [w, moment[0], moment[1]])
    y = state_from_mujoco(sim.data.qpos, sim.data.qvel)
    phi, theta, _ = euler_from_rotation(quat_rotation(y[3:7]))
    np.testing.assert_allclose([y[2], phi, theta], want, rtol=2e-2)


def test_point_load_is_bitwise_in_both_step_paths():
    v = _csad_with_payload(10.0, (0.3, 0.05, -0.1))
    sims = [Simulator(v, current=(0.02, 0.01, 0.0), compiled=c) for c in (True, False)]
    assert sims[0].compiled and not sims[1].compiled
    for sim in sims:
        sim.reset(pose=(0.1, 0.0, 0.01, 0.05, -0.03, 0.4), velocity=(0.05, 0.02, 0, 0.1, 0, 0))
        sim.step(800)
    np.testing.assert_array_equal(sims[0].data.qpos, sims[1].data.qpos)
    np.testing.assert_array_equal(sims[0].data.qvel, sims[1].data.qvel)
