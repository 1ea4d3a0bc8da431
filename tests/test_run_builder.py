"""One run builder: RunOptions validates every option once, and the runner, the viewer, the
Gymnasium environment and the noise study start from exactly the state ``run`` starts from."""

from __future__ import annotations

import contextlib
import functools

import mujoco
import numpy as np
import pytest

from odyssey_sim.closed_loop import build
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import get_scenario, list_scenarios
from odyssey_sim.errors import InputError
from odyssey_sim.plant import compiled_step
from odyssey_sim.registry import make_controller
from odyssey_sim.studies import noise
from odyssey_sim.vehicles.catalog import get_vehicle, vehicle_names
from odyssey_sim.viewer import live

PAIRS = [(v, s) for v in vehicle_names() for s in list_scenarios()]


@functools.cache
def _controller(vehicle: str):
    # split-zoh: a cyclic design with steady unit rates and phases on every vehicle, so the
    # start's unit angles and rates are not trivially zero (a ship with fixed thrusters only
    # has no unit to cycle, nor REMUS 100 with its fins: the vehicle's own controller)
    spec = get_vehicle(vehicle)
    if not spec.azimuth_units:
        return make_controller(spec.default_controller, vehicle=vehicle)
    return make_controller("split-zoh", vehicle=vehicle)


@functools.cache
def _run_start(vehicle: str, scenario) -> tuple[np.ndarray, np.ndarray]:
    sc = get_scenario(scenario) if isinstance(scenario, str) else scenario
    r = run_closed_loop(_controller(vehicle), sc, duration=0.002)
    return r.initial_qpos, r.initial_qvel


class _Window:
    """The passive-viewer handle's surface :func:`live.view` touches; records the state the
    window opened on and closes at once."""

    def __init__(self, model, data, **_):
        self.qpos, self.qvel = data.qpos.copy(), data.qvel.copy()
        self.cam = mujoco.MjvCamera()
        self.user_scn = None

    def lock(self):
        return contextlib.nullcontext()

    def is_running(self):
        return False

    def sync(self):
        pass

    def close(self):
        pass


@pytest.mark.parametrize(("vehicle", "scenario"), PAIRS)
@pytest.mark.slow
def test_every_consumer_starts_where_run_starts(vehicle, scenario):
    envs = pytest.importorskip("odyssey_sim.envs")
    qpos, qvel = _run_start(vehicle, scenario)
    ctrl = _controller(vehicle)
    # the run's start is the scenario's (a 6-DOF pose where it has one) ...
    sc = get_scenario(scenario)
    pose = sc.initial_pose or (sc.x0[0], 0.0, sc.x0[1], 0.0, sc.x0[2], 0.0)
    env = envs.OdysseyHoverEnv(vehicle, scenario, duration=1.0)
    env.reset(seed=0, options={"controller": ctrl})
    np.testing.assert_allclose(env.sim.measurement().pose, pose, rtol=0, atol=1e-12)
    # ... and every consumer's full state is that, bit for bit (unit angles and rates included)
    np.testing.assert_array_equal(env.sim.data.qpos, qpos)
    np.testing.assert_array_equal(env.sim.data.qvel, qvel)
    windows = []

    def launch(model, data, **kw):
        windows.append(_Window(model, data, **kw))
        return windows[-1]

    live.view(ctrl, scenario, vehicle=vehicle, duration=0.01, hold_s=0.0, launch=launch)
    np.testing.assert_array_equal(windows[0].qpos, qpos)
    np.testing.assert_array_equal(windows[0].qvel, qvel)
    # the noise study measures from hover: its start is run's on the hover variant
    built = noise.measurement_run(ctrl, "truth", sc, 45.0)
    hq, hv = _run_start(vehicle, noise.hover_start(sc))
    np.testing.assert_array_equal(built.sim.data.qpos, hq)
    np.testing.assert_array_equal(built.sim.data.qvel, hv)
    # unit angles and rates are part of it: the controller's steady cycle unless forced
    sim = env.sim
    rates = sim.unit_rates()
    for unit in get_vehicle(vehicle).azimuth_units:
        assert rates[unit.name] == ctrl.steady_unit_rates.get(unit.name, 0.0)
    if sc.initial_assembly_angle is not None and sim.units:
        assert set(sim.unit_angles().values()) == {sc.initial_assembly_angle}


def test_env_without_controller_starts_at_the_scenario_at_rest_units():
    envs = pytest.importorskip("odyssey_sim.envs")
    for vehicle in vehicle_names():
        env = envs.OdysseyHoverEnv(vehicle, duration=1.0)  # the vehicle's own scenario
        env.reset(seed=0)
        sc = get_scenario(get_vehicle(vehicle).default_scenario)
        pose = sc.initial_pose or (sc.x0[0], 0.0, sc.x0[1], 0.0, sc.x0[2], 0.0)
        np.testing.assert_allclose(env.sim.measurement().pose, pose, rtol=0, atol=1e-12)
        assert not any(env.sim.unit_rates().values())


# ---- RunOptions -------------------------------------------------------------------------------
BOOL_OPTIONS = ("thrust_lag", "spin_up")


@pytest.mark.parametrize("name", BOOL_OPTIONS)
@pytest.mark.parametrize("value", ["false", "True", 0, 1, None, 1.0, np.bool_(True)])
def test_bool_options_must_be_bools(name, value):
    with pytest.raises(InputError, match=f"^{name} must be True or False, got ") as info:
        run_closed_loop(make_controller("direct-lqr"), "default", duration=0.1, **{name: value})
    assert info.value.parameter == name


def test_compiled_must_be_a_bool_or_none():
    with pytest.raises(InputError, match="^compiled must be True, False or None, got 'false'"):
        build.RunOptions(compiled="false")
    assert build.RunOptions().compiled is compiled_step.AVAILABLE
    assert build.RunOptions(compiled=False).compiled is False


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("seed", 1.5, "seed must be an integer in [0, inf), got 1.5"),
        ("seed", -1, "seed must be an integer in [0, inf), got -1"),
        ("log_every", 0, "log_every must be an integer in [1, inf), got 0"),
        ("timestep", "0.002", "timestep must be a finite number in [1e-06, 1], got '0.002'"),
        ("duration", float("nan"), "duration must be a finite number in (0, 1e+09], got nan"),
        ("observe_every", 0.0, "observe_every must be a finite number in (0, inf), got 0.0"),
        ("estimator", "oracle", "estimator must be one of truth, kalman; got 'oracle'"),
        ("integrator", "rk4", "integrator must be one of euler, implicitfast; got 'rk4'"),
        ("scenario", 3, "scenario must be a Scenario or a scenario name, got 3"),
        ("scenario", "nope", "unknown scenario 'nope'"),
        ("vehicle", "nope", "vehicle must be one of"),
    ],
)
def test_options_are_checked_once_with_the_validation_wording(field, value, message):
    with pytest.raises(InputError) as info:
        build.RunOptions(**{field: value})
    assert str(info.value).startswith(message), str(info.value)


def test_options_are_frozen_and_revalidated_on_replace():
    opts = build.RunOptions(scenario="noisy", vehicle="csad")
    assert opts.scenario is get_scenario("noisy") and opts.vehicle is get_vehicle("csad")
    with pytest.raises(AttributeError):
        opts.seed = 3  # type: ignore[misc]
    with pytest.raises(InputError, match="^spin_up"):
        opts.replace(spin_up="yes")
    with pytest.raises(InputError, match="not both"):
        build.RunOptions(vehicle="odyssey4", params=object())


def test_default_scenario_is_the_vehicles():
    built = build.build_run(None, build.RunOptions(vehicle="csad"), log=False)
    assert built.scenario.name == "surface-dp" and built.vehicle.name == "csad"
    built = build.build_run(_controller("odyssey4"), build.RunOptions(), log=False)
    assert built.scenario.name == "default"


def test_runs_are_bitwise_equal_compiled_or_not():
    if not compiled_step.AVAILABLE:
        pytest.skip("numba is not installed")
    a = run_closed_loop(make_controller("direct-lqr"), "station-keeping", duration=1.0)
    b = run_closed_loop(
        make_controller("direct-lqr"), "station-keeping", duration=1.0, compiled=False
    )
    assert a.metrics == b.metrics
    np.testing.assert_array_equal(a.trajectory.pose, b.trajectory.pose)
    np.testing.assert_array_equal(a.initial_qvel, b.initial_qvel)
