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
from odyssey_sim.closed_loop.scenarios import get_scenario  # noqa: E402
from odyssey_sim.errors import InputError  # noqa: E402
from odyssey_sim.registry import make_controller  # noqa: E402
from odyssey_sim.resources import baseline_dir  # noqa: E402
from odyssey_sim.studies.regression import flatten_metrics  # noqa: E402
from odyssey_sim.vehicles.catalog import get_vehicle, vehicle_names  # noqa: E402


def test_every_vehicle_has_an_id():
    assert envs.ENV_IDS[0] == "OdysseyHover-v0"
    assert set(envs.ENV_IDS[1:]) == {envs.env_id(n) for n in vehicle_names()}
    for env_id in envs.ENV_IDS:
        assert env_id in gym.registry


@pytest.mark.parametrize("env_id", envs.ENV_IDS)
@pytest.mark.parametrize("action", ["thrust", "thrust_angle", "ideal"])
def test_gymnasium_env_checker(env_id, action):
    names = {envs.env_id(n): n for n in vehicle_names()}
    if action == "ideal" and env_id in names and get_vehicle(names[env_id]).ideal_wrench is None:
        with pytest.raises(InputError, match="has no ideal body wrench"):  # REMUS 100
            gym.make(env_id, duration=0.5, action=action, control_period=0.1)
        return
    env = gym.make(env_id, duration=0.5, action=action, control_period=0.1)
    with warnings.catch_warnings():
        # real limits (N, rad/s) instead of [-1, 1], and an unbounded state: by design
        warnings.filterwarnings("ignore", message=".*(normalized|infinity).*")
        check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.slow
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
        "default",
        action=action,
        control_period=controller.update_period,
        duration=duration,
    )
    env.reset(seed=0, options={"controller": controller})  # as the runner starts it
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


# ---- the task run runs: the vehicle's scenario, its full start, every held DOF -----------------
@pytest.mark.slow
def test_each_vehicle_id_runs_its_own_scenario_from_its_full_start():
    env = gym.make("OdysseyHover-csad-v0", control_period=0.5)
    u = env.unwrapped
    assert u.scenario.name == "surface-dp" and u.dofs == ("X", "Y", "psi")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(
        u.sim.measurement().pose, [0.5, 0.3, 0.0, 0.0, 0.0, np.radians(10.0)], atol=1e-12
    )
    np.testing.assert_allclose(obs[:3], [0.5, 0.3, np.radians(10.0)], atol=1e-12)
    assert obs.shape == (6 + 2 * len(u.vehicle.azimuth_units),)
    # zero action: the vessel drifts in its weak current, it does not "terminate" at 8.8 s
    zero = np.zeros(env.action_space.shape)
    steps, done = 0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(zero)
        steps, done = steps + 1, terminated or truncated
    assert truncated and not terminated and steps == 240  # 120 s at 0.5 s
    assert u.metrics()["settling_time_s"].keys() == {"X", "Y", "psi"}


def test_measurement_is_the_plants():
    from odyssey_sim.interfaces import Measurement

    env = gym.make("OdysseyHover-v0")
    env.reset(seed=0)
    m = env.unwrapped.sim.measurement()
    assert isinstance(m, Measurement) and m.pose.shape == (6,) and m.pose_rate.shape == (6,)


def test_observation_covers_every_held_dof_paper_order_first():
    default = envs.OdysseyHoverEnv("odyssey4", "default", duration=1.0)
    assert default.dofs == ("X", "Z", "theta")
    obs, _ = default.reset(seed=0)
    np.testing.assert_array_equal(obs[:6], default.sim.measurement().state)  # the paper state
    six = envs.OdysseyHoverEnv("odyssey4", "station-keeping", duration=1.0)
    assert six.dofs == ("X", "Z", "theta", "Y", "phi", "psi")
    obs, _ = six.reset(seed=0)
    pose = six.sim.measurement().pose
    np.testing.assert_allclose(obs[:6], pose[[0, 2, 4, 1, 3, 5]], atol=0)
    assert obs.shape == (12 + 2,)
    with pytest.raises(InputError, match="^dofs"):
        envs.OdysseyHoverEnv(dofs=("X", "roll"))


def test_reward_weights_beyond_the_paper_plane():
    from odyssey_sim.linear.weights import DEFAULT_Q, DEFAULT_R

    paper = envs.OdysseyHoverEnv()
    np.testing.assert_array_equal(np.diag(paper.Q), DEFAULT_Q)
    np.testing.assert_array_equal(np.diag(paper.R), DEFAULT_R)  # 1 / (200 N)^2
    csad = envs.OdysseyHoverEnv("csad")
    q = dict(zip(("X", "Y", "psi", "Xd", "Yd", "psid"), np.diag(csad.Q), strict=True))
    assert q["X"] == q["Y"] == DEFAULT_Q[0] and q["psi"] == DEFAULT_Q[2]
    assert q["Xd"] == q["Yd"] == q["psid"] == DEFAULT_Q[3]
    np.testing.assert_array_equal(np.diag(csad.R), [1 / 9.0**2] * 2)  # its 9 N force limit
    # the reward is that cost of the held state: sway offset alone costs Y^2 Q_Y T
    csad.reset(seed=0, options={"randomize": {"X": 0.0}})
    _, reward, *_ = csad.step(np.zeros(csad.action_space.shape))
    m = csad.sim.measurement()
    x = np.concatenate((m.pose[[0, 1, 5]], m.pose_rate[[0, 1, 5]]))
    u = csad.body_force()
    assert reward == pytest.approx(-(x @ csad.Q @ x + u @ csad.R @ u) * 0.05, rel=1e-12)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (50.0, "must be 5 finite numbers"),
        (np.zeros(4), "must be 5 finite numbers"),
        (np.zeros((1, 5)), "must be 5 finite numbers"),
        (np.r_[np.nan, np.zeros(4)], "NaN or inf"),
        (np.r_[np.inf, np.zeros(4)], "NaN or inf"),
        (np.r_[-np.inf, np.zeros(4)], "NaN or inf"),
        (["a"] * 5, "must be 5 finite numbers"),
    ],
)
def test_bad_actions_are_refused(bad, match):
    env = envs.OdysseyHoverEnv(duration=1.0)
    env.reset(seed=0)
    with pytest.raises(InputError, match=f"^action {match}" if "must" in match else match):
        env.step(bad)


def test_normalised_float32_actions():
    phys = envs.OdysseyHoverEnv(duration=1.0, control_period=0.1)
    norm = envs.OdysseyHoverEnv(duration=1.0, control_period=0.1, normalize_actions=True)
    space = norm.action_space
    assert space.dtype == np.float32 and np.all(space.low == -1) and np.all(space.high == 1)
    phys.reset(seed=0)
    norm.reset(seed=0)
    a = np.array([0.5, 0.5, -0.25, 0.25, 0.5], dtype=np.float32)
    o1, r1, *_ = norm.step(a)
    o2, r2, *_ = phys.step(a.astype(float) * phys.action_space.high)
    np.testing.assert_array_equal(o1, o2)
    assert r1 == r2
    cmd = phys.command(phys.action_space.high * 0.5)
    np.testing.assert_allclose(norm.action_from_command(cmd, norm.measurement), 0.5)


def test_action_from_command_refuses_what_a_mode_cannot_say():
    from odyssey_sim.interfaces import PlantCommand, UnitCommand

    wrench = PlantCommand(ideal_wrench=(30.0, 0.0, -20.0, 0.0, 0.0, 0.0))
    thrust = PlantCommand(units={"assembly": UnitCommand(thrust=(10.0, 10.0), rate=1.0)})
    for mode in ("thrust", "thrust_angle"):
        env = envs.OdysseyHoverEnv(action=mode, duration=1.0)
        env.reset(seed=0)
        with pytest.raises(InputError, match="ideal-wrench command"):
            env.action_from_command(wrench, env.measurement)
    ideal = envs.OdysseyHoverEnv(action="ideal", duration=1.0)
    ideal.reset(seed=0)
    np.testing.assert_array_equal(ideal.action_from_command(wrench, ideal.measurement), [30, -20])
    with pytest.raises(InputError, match="physical thrusters"):
        ideal.action_from_command(thrust, ideal.measurement)
    with pytest.raises(InputError, match="other components"):
        ideal.action_from_command(PlantCommand(ideal_wrench=(1, 0, 0, 0, 5.0, 0)), None)
    env = envs.OdysseyHoverEnv(action="thrust", duration=1.0)
    env.reset(seed=0)
    a = env.action_from_command(thrust, env.measurement)
    assert env.command(a) == PlantCommand(
        units={"assembly": UnitCommand(thrust=(10.0, 10.0), rate=1.0)},
        fixed={"cross_bow": 0.0, "cross_stern": 0.0},
    )


def test_randomised_starts_are_seeded_and_bounded():
    env = envs.OdysseyHoverEnv("odyssey4", "default", duration=1.0)
    base = get_scenario("default").x0

    def start(seed, spread=True):
        env.reset(seed=seed, options={"randomize": spread})
        return env.sim.measurement().pose

    a, b, c = start(1), start(1), start(2)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-3
    offsets = np.array([start(s)[[0, 2, 4]] - base[:3] for s in range(40)])
    bound = [envs.hover.RANDOM_START[d] for d in ("X", "Z", "theta")]
    assert np.all(np.abs(offsets) <= np.array(bound) + 1e-9)
    assert np.all(offsets.std(axis=0) > 0.2 * np.array(bound))  # they do spread
    np.testing.assert_allclose(start(3, {"Y": 0.2})[[0, 2, 4]], base[:3], atol=1e-12)
    with pytest.raises(InputError, match="randomize"):
        env.reset(options={"randomize": {"X": 2.0}})  # more than half the 3 m bound
    with pytest.raises(InputError, match="randomize"):
        env.reset(options={"randomize": {"roll": 0.1}})
    with pytest.raises(InputError, match="unknown reset option"):
        env.reset(options={"jitter": 1})


def test_render_size():
    env = envs.OdysseyHoverEnv(duration=0.5, render_mode="rgb_array", width=200, height=120)
    env.reset(seed=0)
    assert env.render().shape == (120, 200, 3)
    env.close()
    with pytest.raises(InputError, match="^width"):
        envs.OdysseyHoverEnv(width=0)
