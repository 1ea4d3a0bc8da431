"""The Gymnasium environments: Gymnasium's own checker, seeding, the reward formula,
termination, and the paper's controllers through the environment scoring as ``odyssey-sim run``.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")  # the optional extra [rl] (in the test extra too)

from gymnasium.utils.env_checker import check_env  # noqa: E402

import odyssey_sim.envs as envs  # noqa: E402
from odyssey_sim.closed_loop.runner import run_closed_loop  # noqa: E402
from odyssey_sim.errors import InputError  # noqa: E402
from odyssey_sim.registry import make_controller  # noqa: E402
from odyssey_sim.resources import baseline_dir  # noqa: E402
from odyssey_sim.studies.regression import flatten_metrics  # noqa: E402
from odyssey_sim.vehicles.catalog import vehicle_names  # noqa: E402


def test_every_vehicle_has_an_id():
    assert envs.ENV_IDS[0] == "OdysseyHover-v0"
    assert set(envs.ENV_IDS[1:]) == {envs.env_id(n) for n in vehicle_names()}
    for env_id in envs.ENV_IDS:
        assert env_id in gym.registry


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
@pytest.mark.parametrize("action", ["thrust", "thrust_angle", "ideal"])
def test_gymnasium_env_checker(env_id, action):
    env = gym.make(env_id, duration=0.5, action=action, control_period=0.1)
    with warnings.catch_warnings():
        # real limits (N, rad/s) instead of [-1, 1], and an unbounded state: by design
        warnings.filterwarnings("ignore", message=".*(normalized|infinity).*")
        check_env(env.unwrapped, skip_render_check=True)


def test_rgb_array_render_shows_the_hull():
    env = gym.make("OdysseyHover-v0", duration=0.5, render_mode="rgb_array")
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*(normalized|infinity).*")
        check_env(env.unwrapped)  # with the render check
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    r, g, b = (img[..., i].astype(int) for i in range(3))
    assert ((r > 120) & (g > 80) & (b < 0.4 * r) & (g < r)).sum() > 500  # hull_yellow
    env.close()


def test_noise_is_seeded_by_reset():
    env = envs.OdysseyHoverEnv(scenario="noisy", duration=1.0, control_period=0.1)
    zero = np.zeros(env.action_space.shape)

    def rollout(seed):
        obs = [env.reset(seed=seed)[0]]
        obs += [env.step(zero)[0] for _ in range(5)]
        return np.array(obs)

    a, b, c = rollout(3), rollout(3), rollout(4)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0


def test_reward_is_minus_the_lqr_cost_of_the_step():
    from odyssey_sim.linear.weights import DEFAULT_Q, DEFAULT_R

    env = envs.OdysseyHoverEnv(duration=2.0, control_period=0.2)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    action[:2] = 50.0  # both vectored thrusters forward, 50 N each
    _, reward, *_ = env.step(action)
    x = env.sim.paper_state()
    u = env.body_force()
    # delivered force through the 68 ms lag after 0.2 s, along +x (assembly at 0): ~ 100 N
    assert u[0] == pytest.approx(100.0 * (1 - np.exp(-0.2 / 0.068)), rel=0.02)
    expected = -(x @ np.diag(DEFAULT_Q) @ x + u @ np.diag(DEFAULT_R) @ u) * 0.2
    assert reward == pytest.approx(expected, rel=1e-12)
    assert reward < 0


def test_terminates_when_driven_out_of_bounds():
    env = envs.OdysseyHoverEnv(duration=60.0, control_period=0.5)
    env.reset(seed=0)
    full = env.action_space.high.copy()
    full[2:] = 0.0  # full forward thrust, no cross-body thrust, no rotation
    for _ in range(120):
        obs, _, terminated, truncated, _ = env.step(full)
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert obs[0] > envs.hover.POSITION_BOUND_M  # pushed forward: +X
    with pytest.raises(InputError, match="reset"):
        env.step(full)


def test_bad_options_are_input_errors():
    with pytest.raises(InputError, match="^action"):
        envs.OdysseyHoverEnv(action="joystick")
    with pytest.raises(InputError, match="^control_period"):
        envs.OdysseyHoverEnv(control_period=0.0)


# ---- the paper's controllers through the environment -------------------------------------------
def _through_env(controller, duration: float) -> dict:
    """Drive the environment with ``controller`` (PlantCommand -> action adapter)."""
    action = "ideal" if controller.uses_ideal_wrench else "thrust_angle"
    env = envs.OdysseyHoverEnv(
        controller.vehicle.name,
        action=action,
        control_period=controller.update_period,
        duration=duration,
    )
    env.reset(
        seed=0,
        options={
            "unit_rates": dict(controller.steady_unit_rates),
            "unit_angles": dict(controller.steady_unit_angles),  # as the runner starts them
        },
    )
    controller.reset(env.measurement)
    done = False
    while not done:
        cmd = controller.update(env.measurement)
        _, _, terminated, truncated, _ = env.step(env.action_from_command(cmd, env.measurement))
        done = terminated or truncated
    return env.metrics(controller.name, controller.cycle_s)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("baseline", "name", "options"),
    [("split-zoh-dt1.0", "split-zoh", {"cycle": 1.0}), ("direct-lqr", "direct-lqr", {})],
)
def test_paper_controllers_through_the_env_match_run(baseline, name, options):
    case = json.loads((baseline_dir() / f"{baseline}.json").read_text())
    duration = case["case"]["duration_s"]
    ours = flatten_metrics(_through_env(make_controller(name, **options), duration))
    ref = run_closed_loop(make_controller(name, **options), "default", duration=duration)
    theirs = flatten_metrics(ref.metrics)
    assert ours.keys() == theirs.keys()
    worst = {}
    for key, tol in case["tolerances"].items():
        a, b = ours[key], theirs[key]
        if tol == "exact" or a is None or b is None or isinstance(a, (bool, str)):
            assert a == b, key
        else:
            assert abs(a - b) <= tol, (key, a, b, tol)
            worst[key] = abs(a - b)
    print(baseline, "largest |env - run|:", max(worst.values()))
