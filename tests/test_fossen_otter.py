"""Fossen's Otter USV: the strip-theory cross-flow drag against its integral and against the
source's strip sum, both step implementations bit for bit, and the open-loop plant against an
independent integration of the published equations at CO (``tests/fossen_reference.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from fossen_reference import otter_reference, point_pose_from_mujoco

from odyssey_sim.interfaces import PlantCommand
from odyssey_sim.plant.hydrodynamics import Hydrodynamics
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.otter import DEFAULT_OTTER_PARAMS as OP
from odyssey_sim.vehicles.spec import CrossFlowStrips, VehicleSpec

FLIP = np.diag([1.0, -1.0, -1.0])
FLIP6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])
TIMES = np.arange(1.0, 61.0, 1.0)
#: Held thrust (N) of the port and starboard propellers: surge and a starboard turn.
THRUST = (80.0, 40.0)


def _otter_with(**hull_changes) -> VehicleSpec:
    v = get_vehicle("otter")
    return dataclasses.replace(v, hull=dataclasses.replace(v.hull, **hull_changes))


def _cross_flow_wrench(vehicle: VehicleSpec, nu: np.ndarray) -> np.ndarray:
    """The plant's cross-flow wrench (paper frame, at the CG) at body velocity ``nu``: the
    hydrodynamic wrench with the strips minus the one without."""
    sim = Simulator(vehicle, compiled=False)
    bare = Simulator(_otter_with(cross_flow=None), compiled=False)
    v_mj, w_mj = FLIP @ nu[:3], FLIP @ nu[3:]
    out = []
    for s in (sim, bare):
        h = Hydrodynamics(s.model, s.vehicle.hull)
        out.append(h.wrench(np.eye(3), v_mj, w_mj))
    return FLIP6 @ (out[0] - out[1])


def test_cross_flow_strips_converge_to_the_integral():
    """Midpoint strips over ``[-L/2, L/2]`` at the CG's height: the sway force and yaw moment
    tend to the closed-form integrals of ``-k |v + x r| (v + x r)`` (``|s| s^2 / 3`` and
    ``|s| s^3 / 4``); the roll moment is zero on that line."""
    n, half, k = 4000, 1.0, 5.0  # k per metre
    dx = 2 * half / n
    x = -half + dx * (np.arange(n) + 0.5)
    strips = CrossFlowStrips(tuple(x), (k * dx,) * n, z=0.0)
    v, r = 0.3, 0.5  # the sway changes sign along the hull
    wrench = _cross_flow_wrench(_otter_with(cross_flow=strips), np.array([0, v, 0, 0, 0, r]))

    def f2(s):
        return abs(s) * s**2 / 3

    def f3(s):
        return abs(s) * s**3 / 4

    lo, hi = v - half * r, v + half * r
    y_exact = -k * (f2(hi) - f2(lo)) / r
    n_exact = -k * ((f3(hi) - f3(lo)) - v * (f2(hi) - f2(lo))) / r**2
    assert wrench[1] == pytest.approx(y_exact, rel=1e-6)
    assert wrench[5] == pytest.approx(n_exact, rel=1e-6)
    assert wrench[[0, 2, 3, 4]] == pytest.approx(np.zeros(4), abs=1e-12)


def test_otter_cross_flow_is_the_source_strip_sum_moved_to_the_cg():
    """At a velocity with roll, sway and yaw: Fossen's ``crossFlowDrag`` at CO (21 strips of
    L/20, Hoerner's coefficient, CO's sway ``v_CO = v - x_g r + z_g p``), its wrench moved to
    the CG (``K = z_g Y``, ``N = N_CO - x_g Y``)."""
    nu = np.array([0.8, -0.4, 0.05, 0.3, -0.1, 0.6])
    x_g, _, z_g = OP.r_g()
    v_co = nu[1] - x_g * nu[5] + z_g * nu[3]
    cd = np.interp(0.25 / (2 * OP.draft), *_hoerner())
    dx = OP.length / 20
    y_co = n_co = 0.0
    for i in range(21):
        x = -1.0 + i * dx
        s = v_co + x * nu[5]
        y_co -= 0.5 * 1026 * OP.draft * cd * abs(s) * s * dx
        n_co -= 0.5 * 1026 * OP.draft * cd * x * abs(s) * s * dx
    want = np.array([0.0, y_co, 0.0, z_g * y_co, 0.0, n_co - x_g * y_co])
    got = _cross_flow_wrench(get_vehicle("otter"), nu)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * abs(y_co))


def _hoerner():
    from odyssey_sim.vehicles.otter import HOERNER_B_2T, HOERNER_CD

    return np.array(HOERNER_B_2T), np.array(HOERNER_CD)


def test_cross_flow_refuses_mismatched_strips():
    from odyssey_sim.errors import InputError

    with pytest.raises(InputError, match="one coefficient per station"):
        CrossFlowStrips((0.0, 1.0), (1.0,))
    with pytest.raises(InputError):
        CrossFlowStrips((0.0,), (-1.0,))


@pytest.mark.slow
def test_compiled_loop_is_bitwise_the_numpy_reference_with_cross_flow():
    v = get_vehicle("otter")
    sims = [Simulator(v, current=(0.3, -0.2, 0.0), compiled=c) for c in (True, False)]
    assert sims[0].compiled and not sims[1].compiled
    for sim in sims:
        sim.reset(pose=(1.0, -2.0, 0.05, 0.05, -0.02, 0.4), velocity=(1.0, 0.4, 0, 0.1, 0, 0.3))
        sim.apply_command(
            PlantCommand(units={}, fixed={"propeller_port": 90.0, "propeller_starboard": -30.0})
        )
        sim.step(1500)
    np.testing.assert_array_equal(sims[0].data.qpos, sims[1].data.qpos)
    np.testing.assert_array_equal(sims[0].data.qvel, sims[1].data.qvel)


def test_coefficient_record_of_a_hull_without_strips_has_none():
    from odyssey_sim.plant import compiled_step

    for name in ("odyssey4", "csad", "supply", "semisub"):
        rec = compiled_step.coefficients(Simulator(name, compiled=False).hydro)[0]
        assert rec["n_strips"] == 0 and not rec["cross_flow"].any()
    rec = compiled_step.coefficients(Simulator("otter", compiled=False).hydro)[0]
    assert rec["n_strips"] == 21 and rec["cross_flow_height"] == pytest.approx(OP.r_g()[2])


# ---- open loop against the published equations ------------------------------------------------
def otter_open_loop_errors(vehicle="otter", current=(0.0, 0.0)):
    """Per second and DOF of CO's pose: |plant - reference| over the DOF's largest |reference|
    in 60 s (yaw unwrapped)."""
    ref = otter_reference(OP, THRUST, 60.0, current=current, t_eval=TIMES).y[:6].T
    sim = Simulator(vehicle, thrust_lag=False, current=(*current, 0.0))
    fixed = dict(zip(("propeller_port", "propeller_starboard"), THRUST, strict=True))
    sim.apply_command(PlantCommand(units={}, fixed=fixed))
    out, t = [], 0.0
    for t_end in TIMES:
        sim.step(int(round((t_end - t) / sim.dt)))
        t = t_end
        out.append(point_pose_from_mujoco(sim.data.qpos, -OP.r_g()))
    plant = np.array(out)
    plant[:, 5] = np.unwrap(plant[:, 5])
    return np.abs(plant - ref) / np.abs(ref).max(axis=0)


@pytest.mark.slow
@pytest.mark.parametrize("current", [(0.0, 0.0), (0.3, -0.2)])
def test_otter_open_loop_reproduces_the_published_model(current):
    """A held 80/40 N thrust (a starboard turn, two circles in 60 s), also in a current: all
    six DOFs of CO within 1 % of their 60 s range at every second (Euler at 2 ms: ~1e-3)."""
    err = otter_open_loop_errors(current=current)
    assert err.max() < 1e-2, err.max(axis=0)
    assert err[9].max() < 1e-3, err[9]


@pytest.mark.slow
@pytest.mark.parametrize(
    "changes", [{"cross_flow": None}, {"loads": ()}, {"restoring_point": (0.0, 0.0, 0.0)}]
)
def test_the_otter_terms_have_teeth(changes):
    """Without the cross-flow drag, the payload or G at CO the plant leaves the published
    response by far more than the 1 % tolerance."""
    assert otter_open_loop_errors(_otter_with(**changes)).max() > 0.05


# ---- every command works with it: linearize, view, recording, env, check ----------------------
def test_linearize_identified_equals_analytic():
    """The finite-difference linearization of the plant (the cross-flow and yaw drag are
    quadratic: no slope at rest) equals the analytic model of the held DOFs."""
    from odyssey_sim.linear.model import dof_linear_model
    from odyssey_sim.plant.identification import linearize_mujoco_dofs, max_relative_difference

    analytic = dof_linear_model("otter", damping="plant")
    identified = linearize_mujoco_dofs("otter")
    assert max_relative_difference(identified.A, analytic.A) < 1e-5


@pytest.mark.slow
def test_default_controller_holds_x_and_psi_in_the_default_scenario():
    """The vehicle's default controller (dp-allocation with integral action) with the two
    fixed propellers: X and psi settle, with the dwell (sway is free)."""
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    v = get_vehicle("otter")
    assert v.held_dofs == ("X", "psi") and v.default_scenario == "otter-hold"
    ctrl = make_controller(
        v.default_controller, vehicle="otter", **dict(v.default_controller_options)
    )
    m = run_closed_loop(ctrl, "otter-hold").metrics
    assert not m["diverged"]
    assert all(m["settling_time_s"][d] is not None for d in v.held_dofs)
    assert abs(m["final_error"]["X"]) < 0.02 and abs(m["final_error"]["psi"]) < 0.0035
    assert m["peak_thrust_N"] <= 2 * OP.max_thrust() + 1e-9


@pytest.mark.slow
def test_view_loop_and_recording_scene(tmp_path):
    from rerun.chunk import RrdReader
    from test_fossen_vehicles import _FakeViewer

    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.io.recording.writer import save_recording
    from odyssey_sim.registry import make_controller
    from odyssey_sim.viewer import live

    def ctrl():
        return make_controller("dp-allocation", vehicle="otter")

    res = live.view(
        ctrl(),
        speed=live.MAX_SPEED,
        duration=1.0,
        launch=lambda m, d, **kw: _FakeViewer(m, d, **kw),
    )
    result = run_closed_loop(ctrl(), "otter-hold", duration=2.0)
    ref = run_closed_loop(ctrl(), "otter-hold", duration=1.0)
    np.testing.assert_array_equal(res.qpos[0:3], ref.trajectory.pos_mj[-1])
    path = save_recording(result.trajectory, tmp_path / "run.rrd", model=result.model)
    entities = {ch.entity_path for ch in RrdReader(path).store().stream().to_chunks()}
    assert "/world/hull/geom/hull" in entities
    for name in ("propeller_port", "propeller_starboard"):
        assert f"/world/hull/thrust/{name}" in entities


def test_gymnasium_env_runs_the_otter():
    import gymnasium as gym

    from odyssey_sim import envs

    env = gym.make(envs.env_id("otter"), duration=2.0, control_period=0.5)
    env.reset(seed=0)
    assert env.unwrapped.scenario.name == "otter-hold"
    obs, reward, terminated, _, _ = env.step(np.zeros(env.action_space.shape))
    assert np.all(np.isfinite(obs)) and np.isfinite(reward) and not terminated


def test_check_case_exists():
    from odyssey_sim.resources import baseline_dir
    from odyssey_sim.studies.regression import CASES

    assert "dp-allocation-otter" in {c.name for c in CASES}
    assert (baseline_dir() / "dp-allocation-otter.json").is_file()
