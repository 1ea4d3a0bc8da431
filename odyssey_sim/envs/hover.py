"""``OdysseyHover``: the hovering task as a Gymnasium environment on the project's plant.

One environment step holds an action for ``control_period`` seconds, stepped on the runner's
schedule (:class:`~odyssey_sim.closed_loop.runner.ClosedLoop`: step ``k`` ends at physics step
``round((k + 1) T / dt)``), with the full hydrodynamics. Every physics step is logged, so
:meth:`OdysseyHoverEnv.metrics` scores the episode exactly as ``odyssey-sim run`` does.

Observation (float64): the paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` (m, m, rad, m/s,
m/s, rad/s; with the scenario's sensor noise, seeded by ``reset(seed=)``), then, with
``observe_units``, every unit's accumulated angle (rad) and rate relative to the hull (rad/s).

Action (float64 Box with the vehicle's real limits), by ``action``:

* ``"thrust"``: thrust of every thruster (N, ``±max_thrust``; the units' thrusters in unit
  order, then the fixed ones), then every unit's rate command (rad/s, ``±rate_limit``);
* ``"thrust_angle"``: as ``"thrust"``, then every unit's angle reference as an offset from its
  measured angle at the step start (rad, ``±pi``): the drive tracks the ramp
  ``alpha_ref(t) = alpha + offset + rate (t - t_k)`` with its position loop (the split-ZOH
  controller's command);
* ``"ideal"``: the ideal body force ``[u_U, u_V]`` at the vehicle's ideal-wrench point (N,
  ``±force_limit``), the direct-LQR idealisation.

Reward: minus the direct-LQR design's quadratic cost (:mod:`odyssey_sim.controllers.direct_lqr`,
``Q = diag(DEFAULT_Q)``, ``R = diag(DEFAULT_R)``) over the step, ``r_k = -(x'Qx + u'Ru) T``,
with ``x`` the true state at the step's end and ``u`` the body force ``(u_U, u_V)`` the
actuators delivered in the step's last physics step (paper body frame, x forward, z down).

Termination: a :class:`~odyssey_sim.errors.DivergenceError` of the plant (reward
``-DIVERGENCE_PENALTY``) or the state leaving ``|X|, |Z| <= POSITION_BOUND_M``,
``|theta| <= PITCH_BOUND_RAD``. Truncation: the scenario's duration (or ``duration``).
``render_mode="rgb_array"``: MuJoCo's offscreen renderer (:mod:`odyssey_sim.io.frames`).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from odyssey_sim.closed_loop.metrics import compute_metrics
from odyssey_sim.closed_loop.runner import ClosedLoop
from odyssey_sim.closed_loop.scenarios import Scenario, get_scenario
from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.interfaces import Measurement, PlantCommand, UnitCommand
from odyssey_sim.linear.weights import DEFAULT_Q, DEFAULT_R
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP, Simulator, StepLog
from odyssey_sim.validation import choice, real_number
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.viewer.scene import thrust_vectors

ACTIONS = ("thrust", "thrust_angle", "ideal")
#: Default environment step (s) [G]: 20 Hz, a quarter of the default split-ZOH sub-interval.
DEFAULT_CONTROL_PERIOD_S = 0.05
#: Termination bounds [G]: 10x the default scenario's 0.3 m offsets; pitch past 60 deg is a
#: capsized hover (the restoring moment W BG sin(theta) no longer dominates).
POSITION_BOUND_M = 3.0
PITCH_BOUND_RAD = math.radians(60.0)
#: Reward of a diverged step [G]: larger than the cost of any bounded step of the default task.
DIVERGENCE_PENALTY = 1e4


class OdysseyHoverEnv(gym.Env):
    """Hover a vehicle at the origin (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        vehicle: str = DEFAULT_VEHICLE,
        scenario: Scenario | str = "default",
        *,
        action: str = "thrust",
        control_period: float = DEFAULT_CONTROL_PERIOD_S,
        duration: float | None = None,
        observe_units: bool = True,
        timestep: float = DEFAULT_TIMESTEP,
        render_mode: str | None = None,
    ) -> None:
        self.vehicle = get_vehicle(vehicle)
        self.scenario = get_scenario(scenario) if isinstance(scenario, str) else scenario
        if not isinstance(self.scenario, Scenario):
            raise InputError(f"scenario must be a Scenario or a name, got {scenario!r}")
        self.action_kind = choice(action, "action", ACTIONS)
        if self.action_kind == "ideal" and self.vehicle.ideal_wrench is None:
            raise InputError(f"action: vehicle {self.vehicle.name!r} has no ideal body wrench")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.observe_units = bool(observe_units)
        self.sim = Simulator(
            self.vehicle,
            timestep=timestep,
            current=self.scenario.current,
            ideal_wrench=self.action_kind == "ideal",
        )
        dt = self.sim.dt
        self.control_period = real_number(
            control_period, "control_period", low=dt * (1 - 1e-9), high=1e3
        )
        total = self.scenario.duration_s if duration is None else duration
        self.duration = real_number(total, "duration", low=0.0, low_open=True, high=1e5)
        self.n_steps = max(1, int(round(self.duration / dt)))
        self.Q = np.diag(DEFAULT_Q)
        self.R = np.diag(DEFAULT_R)
        units = self.vehicle.azimuth_units
        self._thrust_limits = [t.max_thrust for t in self.vehicle.all_thrusters]
        self._rate_limits = [u.rate_limit for u in units]
        if self.action_kind == "ideal":
            f = self.vehicle.ideal_wrench.force_limit
            low, high = [-f, -f], [f, f]
        else:
            high = self._thrust_limits + self._rate_limits
            if self.action_kind == "thrust_angle":
                high = high + [math.pi] * len(units)
            low = [-h for h in high]
        self.action_space = spaces.Box(np.array(low), np.array(high), dtype=np.float64)
        n_obs = 6 + (2 * len(units) if self.observe_units else 0)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        self.loop: ClosedLoop | None = None
        self._renderer = None
        self._env_steps = 0
        self._diverged = self._ended = False

    # ---- episode --------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the scenario's state; ``options``: ``unit_rates`` (rad/s, by unit name, e.g.
        a controller's ``steady_unit_rates``) and ``unit_angles`` (rad)."""
        super().reset(seed=seed)
        options = options or {}
        noise = None
        if self.scenario.has_noise:
            noise = self.scenario.noise_generator(int(self.np_random.integers(0, 2**31 - 1)))
        sim = self.sim
        sim.reset(
            self.scenario.x0,
            options.get("unit_angles", self.scenario.unit_angles()),
            options.get("unit_rates", 0.0),
        )
        self.loop = ClosedLoop(sim, None, noise=noise, log=StepLog(sim.model, self.n_steps + 2, 1))
        self.loop.start()
        self._env_steps = 0
        self._diverged = self._ended = False
        self._measurement = self.loop.measure()
        return self._observation(self._measurement), self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.loop is None:
            raise InputError("call reset() before step()")
        if self._ended or self.loop.steps >= self.n_steps:
            raise InputError("the episode has ended: call reset()")
        a = np.clip(np.asarray(action, dtype=float).ravel(), self.action_space.low,
                    self.action_space.high)  # fmt: skip
        if a.shape != self.action_space.shape or not np.all(np.isfinite(a)):
            raise InputError(f"action must be {self.action_space.shape[0]} finite numbers")
        self._env_steps += 1
        until = min(self.n_steps, int(round(self._env_steps * self.control_period / self.sim.dt)))
        T = (until - self.loop.steps) * self.sim.dt
        try:
            self.loop.command(self.command(a))
            self.loop.advance(until)
        except DivergenceError:
            self._diverged = self._ended = True
            obs = np.nan_to_num(self._observation(self._measurement), posinf=0.0, neginf=0.0)
            return obs, -DIVERGENCE_PENALTY, True, False, self._info()
        x = self.sim.paper_state()
        u = self.body_force()
        reward = -float(x @ self.Q @ x + u @ self.R @ u) * T
        out = abs(x[0]) > POSITION_BOUND_M or abs(x[1]) > POSITION_BOUND_M
        terminated = bool(out or abs(x[2]) > PITCH_BOUND_RAD)
        truncated = not terminated and self.loop.steps >= self.n_steps
        self._ended = terminated
        self._measurement = self.loop.measure()
        return self._observation(self._measurement), reward, terminated, truncated, self._info()

    # ---- actions and observations ---------------------------------------------------------------
    def command(self, action: np.ndarray) -> PlantCommand:
        """The :class:`PlantCommand` an action stands for (module docstring)."""
        if self.action_kind == "ideal":
            return PlantCommand(ideal_wrench=(float(action[0]), 0.0, float(action[1]), 0, 0, 0))
        units = self.vehicle.azimuth_units
        angles = self.sim.unit_angles()
        n_unit_thr = sum(len(u.thrusters) for u in units)
        col, commands = 0, {}
        for i, unit in enumerate(units):
            thrust = tuple(float(v) for v in action[col : col + len(unit.thrusters)])
            col += len(unit.thrusters)
            rate = float(action[len(self._thrust_limits) + i])
            angle = None
            if self.action_kind == "thrust_angle":
                offset = float(action[len(self._thrust_limits) + len(units) + i])
                angle = angles[unit.name] + offset
            commands[unit.name] = UnitCommand(thrust=thrust, rate=rate, angle=angle)
        fixed = {
            t.name: float(action[n_unit_thr + j])
            for j, t in enumerate(self.vehicle.fixed_thrusters)
        }
        return PlantCommand(units=commands, fixed=fixed)

    def action_from_command(self, cmd: PlantCommand, measurement: Measurement) -> np.ndarray:
        """The action that stands for ``cmd`` (the inverse of :meth:`command`; a rate-commanded
        unit needs ``action="thrust"``, an angle-commanded one ``"thrust_angle"``)."""
        if self.action_kind == "ideal":
            w = cmd.ideal_wrench or (0.0,) * 6
            return np.array([w[0], w[2]], dtype=float)
        units = self.vehicle.azimuth_units
        thrust, rates, offsets = [], [], []
        for unit in units:
            uc = cmd.units.get(unit.name, UnitCommand(thrust=(0.0,) * len(unit.thrusters)))
            thrust += list(uc.thrust)
            rates.append(uc.rate)
            if self.action_kind == "thrust_angle":
                if uc.angle is None:
                    raise InputError("action: an angle-reference action needs commanded angles")
                offsets.append(uc.angle - measurement.unit_angles[unit.name])
            elif uc.angle is not None:
                raise InputError("action: the command has angle references; use 'thrust_angle'")
        thrust += [cmd.fixed.get(t.name, 0.0) for t in self.vehicle.fixed_thrusters]
        return np.array(thrust + rates + offsets, dtype=float)

    def body_force(self) -> np.ndarray:
        """``(u_U, u_V)`` (N): the delivered actuator force, paper body frame (x fwd, z down)."""
        m, d = self.sim.model, self.sim.data
        vecs = thrust_vectors(m, d)
        world = sum((f for _, _, f in vecs), np.zeros(3))
        body = FLIP @ (self.sim.rotation().T @ world)
        return np.array([body[0], body[2]])

    def _observation(self, meas: Measurement) -> np.ndarray:
        parts = [np.asarray(meas.state, dtype=float)]
        if self.observe_units:
            parts.append(np.array([meas.unit_angles[u.name] for u in self.vehicle.azimuth_units]))
            parts.append(np.array([meas.unit_rates[u.name] for u in self.vehicle.azimuth_units]))
        return np.concatenate(parts)

    def _info(self) -> dict[str, Any]:
        return {"t": self.sim.time, "diverged": self._diverged}

    @property
    def measurement(self) -> Measurement:
        """What the last observation was made of (a controller's input, e.g. for an adapter)."""
        return self._measurement

    # ---- scoring and rendering ------------------------------------------------------------------
    def metrics(self, name: str = "env", cycle_s: float | None = None) -> dict[str, Any]:
        """The episode's metrics, computed as ``odyssey-sim run`` does on the full-rate log."""
        if self.loop is None:
            raise InputError("call reset() before metrics()")
        traj = self.loop.trajectory()
        return compute_metrics(
            traj, name, cycle_s, diverged=self._diverged, held=self.vehicle.held_dofs
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from odyssey_sim.io.frames import (
            FRAME_HEIGHT,
            FRAME_WIDTH,
            OffscreenRenderer,
            replay_camera,
        )
        from odyssey_sim.viewer.scene import brighten, decorate

        if self._renderer is None:
            brighten(self.sim.model)  # visual only
            self._renderer = OffscreenRenderer(self.sim.model, FRAME_WIDTH, FRAME_HEIGHT)
            self._camera = replay_camera(self.sim.model)
        self._renderer.update(self.sim.model, self.sim.data, self._camera)
        decorate(self._renderer.scene, self.sim.model, self.sim.data)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
