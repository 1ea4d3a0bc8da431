"""``OdysseyHover``: the hovering task of ``odyssey-sim run`` as a Gymnasium environment.

The environment is the run ``odyssey-sim run`` makes, with an agent in place of the controller:
its plant, scenario, start state and noise come from the one run builder
(:func:`~odyssey_sim.closed_loop.build.build_run`). A vehicle's id
(``OdysseyHover-<vehicle>-v0``) runs that vehicle's own default scenario (``default`` for
odyssey4, ``surface-dp`` for csad), and :meth:`~OdysseyHoverEnv.reset` puts the plant at that
scenario's full start state (the 6-DOF pose and velocity where the scenario has one). One
environment step holds an action for ``control_period`` seconds, stepped on the runner's schedule
(:class:`~odyssey_sim.closed_loop.runner.ClosedLoop`: step ``k`` ends at physics step
``round((k + 1) T / dt)``). Every physics step is logged, so :meth:`OdysseyHoverEnv.metrics`
scores the episode exactly as ``odyssey-sim run`` does. ``env.unwrapped.sim.measurement()`` is
the plant's :class:`~odyssey_sim.interfaces.Measurement` (its ``pose`` the 6-DOF pose).

Held DOFs
---------
``dofs`` (default: the vehicle's ``held_dofs`` followed, in ``X, Y, Z, phi, theta, psi`` order,
by every other DOF the scenario's start displaces — so odyssey4 holds ``X, Z, theta`` on its
default scenario and all six on ``station-keeping``; csad holds ``X, Y, psi``).

Observation (float64): ``[q; q_dot]`` of the held DOFs — the pose entries
``eta = [X, Y, Z, phi, theta, psi]`` (m, rad) and their rates (world velocity m/s, Euler-angle
rates rad/s) of the :class:`Measurement` (with the scenario's sensor noise, seeded by
``reset(seed=)``) — then, with ``observe_units``, every unit's accumulated angle (rad) and rate
relative to the hull (rad/s). For odyssey4's default the first six entries are the paper state
``[X, Z, theta, Xdot, Zdot, thetadot]``, as before.

Action (float64 Box with the vehicle's real limits; with ``normalize_actions`` a float32 Box in
``[-1, 1]`` scaled linearly onto those limits, each side onto its own: ``[0, 1]`` onto
``[0, high]`` and ``[-1, 0]`` onto ``[low, 0]``, so 0 stays 0), by ``action``:

* ``"thrust"``: thrust of every thruster (N, from ``-astern_limit`` to ``max_thrust``: a
  thruster's ``max_thrust_astern``, or ``max_thrust`` when symmetric; the units' thrusters in unit
  order, then the fixed ones), then every unit's rate command (rad/s, ``±rate_limit``), then
  the commanded angle of every control fin (rad, ``±max_angle``) and shaft speed of every
  propeller (rpm, ``±max_rpm``; ``VehicleSpec.controls`` order, e.g. REMUS 100's rudder,
  stern planes and propeller);
* ``"thrust_angle"``: as ``"thrust"`` (without the controls), then the controls, then every
  unit's angle reference as an offset from its
  measured angle at the step start (rad, ``±pi``): the drive tracks the ramp
  ``alpha_ref(t) = alpha + offset + rate (t - t_k)`` with its position loop (the split-ZOH
  controller's command);
* ``"ideal"``: the ideal body force ``[u_U, u_V]`` (body x and z) at the vehicle's ideal-wrench
  point (N, ``±force_limit``), the direct-LQR idealisation.

An action must be a vector of exactly the space's length of finite real numbers
(:class:`~odyssey_sim.errors.InputError` otherwise: a scalar is not broadcast, NaN and ±inf are
refused); finite entries outside the box are clipped to it (as the plant clips thrust and rate).

Reward: ``r_k = -(x'Qx + u'Ru) T`` over the step of ``T`` s, ``x = [q; q_dot]`` of the held DOFs
at the step's end (true state), ``u`` the body force the actuators delivered in the step's last
physics step along every held translational DOF (body x for X, y for Y, z for Z; N). Weights:

* ``X, Z, theta`` and their rates: the direct-LQR design's ``Q = diag(DEFAULT_Q)``
  (:mod:`odyssey_sim.linear.weights`; Bryson maxima 0.1 m, 0.063 m, 1.0 deg, 0.1 m/s or rad/s);
* **[G]** ``Y`` weighs as ``X`` (1/(0.1 m)^2), ``phi`` and ``psi`` as ``theta``
  (10^3.5 = 1/(1.0 deg)^2) and their rates as the paper's rates (1/(0.1 m/s or rad/s)^2):
  Bryson's rule ``Q_ii = 1/x_max^2`` with the maxima the paper-plane weights already use for
  the same kind of quantity (the same maxima, 0.1 m, 1 deg and 0.1, as dp-allocation's Bryson
  weights), so no DOF of a 6-DOF or DP task counts more than its paper counterpart;
* ``R = 1/F^2`` per force component, ``F`` the vehicle's ideal-wrench force limit (odyssey4:
  200 N, i.e. the direct-LQR ``DEFAULT_R``; csad: 9 N), else the sum of its thruster limits;
  none for a vehicle without thrusters (REMUS 100: its fins' and propeller's forces are
  flow forces, not thruster forces).

Termination: a :class:`~odyssey_sim.errors.DivergenceError` of the plant (reward
``-DIVERGENCE_PENALTY``), a held position beyond ``POSITION_BOUND_M`` (or 10x the scenario's
start offset when that is larger: a full-scale ship), or a held angle, or roll or pitch
whatever is held, beyond ``ANGLE_BOUND_RAD``. Truncation: the scenario's duration (or
``duration``). ``render_mode="rgb_array"``: MuJoCo's offscreen renderer
(:mod:`odyssey_sim.io.frames`) at ``width`` x ``height`` pixels.

Reset options (``reset(options={...})``):

* ``"controller"``: a :class:`~odyssey_sim.interfaces.Controller` — start as ``odyssey-sim run``
  starts that controller (its ``steady_unit_rates`` and ``steady_unit_angles``);
* ``"unit_rates"`` / ``"unit_angles"``: each unit's start rate (rad/s) / angle (rad) by name;
* ``"randomize"``: ``True`` adds to the start pose of every held DOF an offset drawn uniformly
  (from the seeded ``np_random``) in ``±RANDOM_START[dof]`` (0.3 m for positions, 5 deg for
  angles, **[G]**: the size of the scenarios' own offsets); or a mapping ``{dof: half-width}``
  (m or rad, any DOF of ``X, Y, Z, phi, theta, psi``), each half-width at most half the
  termination bound (1.5 m, 30 deg), so a random start never starts terminated.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from odyssey_sim.closed_loop.build import BuiltRun, RunOptions, StartState, build_run, start_state
from odyssey_sim.closed_loop.metrics import compute_metrics
from odyssey_sim.closed_loop.runner import ClosedLoop
from odyssey_sim.closed_loop.scenarios import Scenario
from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand, UnitCommand
from odyssey_sim.linear.weights import DEFAULT_Q
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP
from odyssey_sim.validation import boolean, choice, finite_vector, integer, real_number
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE
from odyssey_sim.vehicles.spec import DOF_NAMES, VehicleSpec
from odyssey_sim.viewer.scene import thrust_vectors

ACTIONS = ("thrust", "thrust_angle", "ideal")
#: Default environment step (s) [G]: 20 Hz, a quarter of the default split-ZOH sub-interval.
DEFAULT_CONTROL_PERIOD_S = 0.05
#: Termination bounds [G]: 10x the default scenario's 0.3 m offsets; an angle past 60 deg is a
#: capsized hover (the restoring moment W BG sin(angle) no longer dominates) or, in yaw, 6x the
#: DP scenarios' 10 deg start.
POSITION_BOUND_M = 3.0
ANGLE_BOUND_RAD = math.radians(60.0)
PITCH_BOUND_RAD = ANGLE_BOUND_RAD  # the name the paper-plane task used
#: Reward of a diverged step [G]: larger than the cost of any bounded step of the default task.
DIVERGENCE_PENALTY = 1e4
ANGLES = ("phi", "theta", "psi")
#: Default half-widths of a randomised start (m, rad) [G]: the scenarios' own offset sizes.
RANDOM_START: dict[str, float] = {
    "X": 0.3,
    "Y": 0.3,
    "Z": 0.3,
    "phi": math.radians(5.0),
    "theta": math.radians(5.0),
    "psi": math.radians(5.0),
}
#: State weights per DOF: (position weight, rate weight); module docstring, Reward.
_PAPER = {"X": (DEFAULT_Q[0], DEFAULT_Q[3]), "Z": (DEFAULT_Q[1], DEFAULT_Q[4])}
_PAPER["theta"] = (DEFAULT_Q[2], DEFAULT_Q[5])
STATE_WEIGHTS: dict[str, tuple[float, float]] = {
    **_PAPER,
    "Y": _PAPER["X"],  # [G] sway as surge
    "phi": _PAPER["theta"],  # [G] roll and yaw as pitch
    "psi": _PAPER["theta"],
}
_FORCE_AXIS = {"X": 0, "Y": 1, "Z": 2}
#: Render size limits (pixels).
MIN_RENDER_PX, MAX_RENDER_PX = 16, 4096


def env_dofs(vehicle: VehicleSpec, scenario: Scenario) -> tuple[str, ...]:
    """The vehicle's held DOFs, then every other DOF the scenario's start displaces."""
    moved: set[str] = set()
    if scenario.initial_pose is not None:
        moved |= {d for d, v in zip(DOF_NAMES, scenario.initial_pose, strict=True) if v != 0}
        nu = scenario.initial_velocity or (0.0,) * 6
        moved |= {d for d, v in zip(DOF_NAMES, nu, strict=True) if v != 0}
    else:
        x0 = scenario.initial_state
        moved |= {d for d, i in (("X", 0), ("Z", 1), ("theta", 2)) if x0[i] or x0[i + 3]}
    held = tuple(vehicle.held_dofs)
    return held + tuple(d for d in DOF_NAMES if d in moved and d not in held)


class OdysseyHoverEnv(gym.Env):
    """Hover a vehicle at the origin (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
        scenario: Scenario | str | None = None,
        *,
        action: str = "thrust",
        control_period: float = DEFAULT_CONTROL_PERIOD_S,
        duration: float | None = None,
        observe_units: bool = True,
        timestep: float = DEFAULT_TIMESTEP,
        thrust_lag: bool = True,
        compiled: bool | None = None,
        dofs: Sequence[str] | None = None,
        normalize_actions: bool = False,
        render_mode: str | None = None,
        width: int | None = None,
        height: int | None = None,
    ) -> None:
        from odyssey_sim.io.frames import FRAME_HEIGHT, FRAME_WIDTH

        self.action_kind = choice(action, "action", ACTIONS)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(
                f"render_mode must be None or 'rgb_array', got {render_mode!r}", "render_mode"
            )
        self.render_mode = render_mode
        self.observe_units = boolean(observe_units, "observe_units")
        self.normalize_actions = boolean(normalize_actions, "normalize_actions")
        self.width = integer(
            FRAME_WIDTH if width is None else width, "width", low=MIN_RENDER_PX, high=MAX_RENDER_PX
        )
        self.height = integer(
            FRAME_HEIGHT if height is None else height,
            "height",
            low=MIN_RENDER_PX,
            high=MAX_RENDER_PX,
        )
        options = RunOptions(
            scenario=scenario,
            vehicle=vehicle,
            duration=duration,
            timestep=timestep,
            thrust_lag=thrust_lag,
            compiled=compiled,
        )
        if self.action_kind == "ideal" and options.vehicle.ideal_wrench is None:
            raise InputError(
                f"action: vehicle {options.vehicle.name!r} has no ideal body wrench", "action"
            )
        self.run: BuiltRun = build_run(
            None, options, ideal_wrench=self.action_kind == "ideal", start_loop=False
        )
        self.vehicle, self.scenario, self.sim = self.run.vehicle, self.run.scenario, self.run.sim
        #: Held-position termination bound (m): POSITION_BOUND_M, or 10x the scenario's start
        #: offset when that is larger (a full-scale ship's ``ship-dp`` starts 5 m off).
        self.position_bound = _position_bound(self.scenario)
        dt = self.sim.dt
        self.control_period = real_number(
            control_period, "control_period", low=dt * (1 - 1e-9), high=1e3
        )
        self.duration = self.run.duration
        self.n_steps = self.run.n_steps
        self.dofs = self._dofs(dofs)
        self._idx = [DOF_NAMES.index(d) for d in self.dofs]
        self.Q = np.diag(
            [STATE_WEIGHTS[d][0] for d in self.dofs] + [STATE_WEIGHTS[d][1] for d in self.dofs]
        )
        self._force_axes = [_FORCE_AXIS[d] for d in self.dofs if d in _FORCE_AXIS]
        self.R = np.diag(self._input_weights())
        units = self.vehicle.azimuth_units
        self._thrust_limits = [t.max_thrust for t in self.vehicle.all_thrusters]
        self._astern_limits = [t.astern_limit for t in self.vehicle.all_thrusters]
        self._rate_limits = [u.rate_limit for u in units]
        #: limits of the control fins (rad) and propellers (rpm), VehicleSpec.controls order
        self._control_limits = [
            getattr(a, "max_angle", None) or a.max_rpm for a in self.vehicle.controls
        ]
        if self.action_kind == "ideal":
            f = self.vehicle.ideal_wrench.force_limit
            high = low = [f, f]
        else:
            high = self._thrust_limits + self._rate_limits + self._control_limits
            low = self._astern_limits + self._rate_limits + self._control_limits
            if self.action_kind == "thrust_angle":
                high = high + [math.pi] * len(units)
                low = low + [math.pi] * len(units)
        self._high = np.array(high, dtype=float)
        #: the lower bounds, as positive numbers (the box is ``[-_low, _high]``)
        self._low = np.array(low, dtype=float)
        if self.normalize_actions:
            ones = np.ones(len(high), dtype=np.float32)
            self.action_space = spaces.Box(-ones, ones, dtype=np.float32)
        else:
            self.action_space = spaces.Box(-self._low, self._high.copy(), dtype=np.float64)
        n_obs = 2 * len(self.dofs) + (2 * len(units) if self.observe_units else 0)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        self.loop: ClosedLoop | None = None
        self._renderer = None
        self._env_steps = 0
        self._diverged = self._ended = False

    def _dofs(self, dofs: Sequence[str] | None) -> tuple[str, ...]:
        if dofs is None:
            return env_dofs(self.vehicle, self.scenario)
        if isinstance(dofs, str) or not isinstance(dofs, Sequence) or not dofs:
            raise InputError(
                f"dofs must be a non-empty sequence of DOF names, got {dofs!r}", "dofs"
            )
        out = tuple(dofs)
        bad = [d for d in out if d not in DOF_NAMES]
        if bad or len(set(out)) != len(out):
            raise InputError(
                f"dofs must be distinct names among {', '.join(DOF_NAMES)}; got {dofs!r}", "dofs"
            )
        return out

    def _input_weights(self) -> list[float]:
        """``1/F^2`` per held force axis (module docstring, Reward)."""
        ideal = self.vehicle.ideal_wrench
        if ideal is not None:
            force = ideal.force_limit
        else:
            force = sum(t.max_thrust for t in self.vehicle.all_thrusters)
        if force == 0:  # no thrusters: no thruster force to weigh
            return [0.0] * len(self._force_axes)
        return [1.0 / force**2] * len(self._force_axes)

    # ---- episode --------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start at the scenario's start state (module docstring, Reset options)."""
        super().reset(seed=seed)
        options = {} if options is None else options
        if not isinstance(options, Mapping):
            raise InputError(f"options must be a mapping, got {options!r}", "options")
        unknown = sorted(set(options) - {"controller", "unit_rates", "unit_angles", "randomize"})
        if unknown:
            raise InputError(
                f"options: unknown reset option {unknown[0]!r}; known: controller, unit_rates, "
                "unit_angles, randomize",
                "options",
            )
        noise_seed = int(self.np_random.integers(0, 2**31 - 1))
        start = self._start(options)
        self.loop = self.run.restart(seed=noise_seed, start=start)
        self.loop.start()
        self._env_steps = 0
        self._diverged = self._ended = False
        self._measurement = self.loop.measure()
        return self._observation(self._measurement), self._info()

    def _start(self, options: Mapping[str, Any]) -> StartState:
        """The start state of this episode (the run's, with the reset options applied)."""
        ctrl = options.get("controller")
        if ctrl is not None and not isinstance(ctrl, Controller):
            raise InputError(f"options: controller must be a Controller, got {ctrl!r}", "options")
        start = start_state(self.scenario, ctrl) if ctrl is not None else self.run.start
        changes = {}
        if "unit_rates" in options:
            changes["unit_rates"] = options["unit_rates"]
        if "unit_angles" in options:
            changes["unit_angles"] = options["unit_angles"]
        if changes:
            start = StartState(
                start.state,
                start.pose,
                start.velocity,
                changes.get("unit_angles", start.unit_angles),
                changes.get("unit_rates", start.unit_rates),
            )
        spread = options.get("randomize", False)
        if spread is False or spread is None:
            return start
        half = self._random_widths(spread)
        start.apply(self.sim)  # the start's 6-DOF pose and body velocity, then the offset
        pose = self.sim.measurement().pose.copy()
        for dof, width in half.items():
            pose[DOF_NAMES.index(dof)] += float(self.np_random.uniform(-width, width))
        nu = self.sim.body_velocity()
        return StartState(None, tuple(pose), tuple(nu), start.unit_angles, start.unit_rates)

    def _random_widths(self, spread: object) -> dict[str, float]:
        if spread is True:
            return {d: RANDOM_START[d] for d in self.dofs}
        if not isinstance(spread, Mapping):
            raise InputError(
                f"randomize must be True, False or a mapping of DOF half-widths, got {spread!r}",
                "randomize",
            )
        out = {}
        for dof, width in spread.items():
            if dof not in DOF_NAMES:
                raise InputError(
                    f"randomize: {dof!r} is not a DOF; DOFs: {', '.join(DOF_NAMES)}", "randomize"
                )
            bound = (ANGLE_BOUND_RAD if dof in ANGLES else self.position_bound) / 2
            out[dof] = real_number(width, f"randomize[{dof!r}]", low=0.0, high=bound)
        return out

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.loop is None:
            raise InputError("call reset() before step()")
        if self._ended or self.loop.steps >= self.n_steps:
            raise InputError("the episode has ended: call reset()")
        a = self.physical_action(action)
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
        true = self.sim.measurement()
        x = np.concatenate((true.pose[self._idx], true.pose_rate[self._idx]))
        u = self.body_force()
        reward = -float(x @ self.Q @ x + u @ self.R @ u) * T
        terminated = self._out_of_bounds(true.pose)
        truncated = not terminated and self.loop.steps >= self.n_steps
        self._ended = terminated
        self._measurement = self.loop.measure()
        return self._observation(self._measurement), reward, terminated, truncated, self._info()

    def _out_of_bounds(self, pose: np.ndarray) -> bool:
        for i, dof in enumerate(DOF_NAMES):
            if dof in ANGLES:
                if (dof in self.dofs or dof != "psi") and abs(pose[i]) > ANGLE_BOUND_RAD:
                    return True
            elif dof in self.dofs and abs(pose[i]) > self.position_bound:
                return True
        return False

    # ---- actions and observations ---------------------------------------------------------------
    def physical_action(self, action: object) -> np.ndarray:
        """``action`` checked (module docstring, Action), in physical units and clipped."""
        n = self._high.size
        a = np.array(finite_vector(action, "action", n))
        if self.normalize_actions:
            a = np.where(a < 0.0, a * self._low, a * self._high)
        return np.clip(a, -self._low, self._high)

    def command(self, action: np.ndarray) -> PlantCommand:
        """The :class:`PlantCommand` a physical action stands for (module docstring)."""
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
                k = len(self._thrust_limits) + len(units) + len(self._control_limits) + i
                offset = float(action[k])
                angle = angles[unit.name] + offset
            commands[unit.name] = UnitCommand(thrust=thrust, rate=rate, angle=angle)
        fixed = {
            t.name: float(action[n_unit_thr + j])
            for j, t in enumerate(self.vehicle.fixed_thrusters)
        }
        first = len(self._thrust_limits) + len(units)
        controls = {a.name: float(action[first + j]) for j, a in enumerate(self.vehicle.controls)}
        return PlantCommand(units=commands, fixed=fixed, controls=controls)

    def action_from_command(self, cmd: PlantCommand, measurement: Measurement) -> np.ndarray:
        """The action that stands for ``cmd`` (the inverse of :meth:`command`), in the action
        space's units (normalised with ``normalize_actions``).

        Refused (:class:`InputError`) when this action mode cannot express ``cmd``: physical
        thrust under ``"ideal"``, an ideal wrench (or one with components other than body
        ``x``/``z`` force) under the thrust modes, a rate-commanded unit under
        ``"thrust_angle"``, an angle-commanded one under ``"thrust"``, actuators the vehicle
        lacks, or a rate or angle offset outside the action box (the drive would not track
        the clipped value the same way). Thrust beyond a thruster's limit is clipped, as the
        plant clips it.
        """
        if not isinstance(cmd, PlantCommand):
            raise InputError(f"command must be a PlantCommand, got {cmd!r}", "command")
        thrust_given = any(any(v != 0 for v in uc.thrust) for uc in cmd.units.values()) or any(
            v != 0 for v in cmd.fixed.values()
        )
        wrench = cmd.ideal_wrench
        if self.action_kind == "ideal":
            if thrust_given or any(
                uc.rate != 0 or uc.angle is not None for uc in cmd.units.values()
            ):
                raise InputError(
                    "action: the command drives physical thrusters; use action='thrust' or "
                    "'thrust_angle'",
                    "action",
                )
            w = (0.0,) * 6 if wrench is None else tuple(wrench)
            if any(w[i] != 0 for i in (1, 3, 4, 5)):
                raise InputError(
                    "action: the 'ideal' action is the body x and z force; the command's ideal "
                    f"wrench {list(w)} has other components",
                    "action",
                )
            return self._scaled(np.array([w[0], w[2]], dtype=float))
        if wrench is not None and any(v != 0 for v in wrench):
            raise InputError(
                f"action: an ideal-wrench command cannot be sent as action={self.action_kind!r}; "
                "use action='ideal'",
                "action",
            )
        units = self.vehicle.azimuth_units
        names = {u.name for u in units}
        extra = (
            sorted(set(cmd.units) - names)
            + sorted(set(cmd.fixed) - {t.name for t in self.vehicle.fixed_thrusters})
            + sorted(set(cmd.controls) - {a.name for a in self.vehicle.controls})
        )
        if extra:
            raise InputError(f"action: the command names actuators the vehicle lacks: {extra}")
        thrust, rates, offsets = [], [], []
        for i, unit in enumerate(units):
            uc = cmd.units.get(unit.name, UnitCommand(thrust=(0.0,) * len(unit.thrusters)))
            if len(uc.thrust) != len(unit.thrusters):
                raise InputError(
                    f"action: the command has {len(uc.thrust)} thrust values for unit "
                    f"{unit.name!r}, which has {len(unit.thrusters)} thrusters"
                )
            thrust += list(uc.thrust)
            rates.append(self._inside(uc.rate, self._rate_limits[i], f"{unit.name} rate"))
            if self.action_kind == "thrust_angle":
                if uc.angle is None:
                    raise InputError("action: an angle-reference action needs commanded angles")
                offset = uc.angle - measurement.unit_angles[unit.name]
                offsets.append(self._inside(offset, math.pi, f"{unit.name} angle offset"))
            elif uc.angle is not None:
                raise InputError("action: the command has angle references; use 'thrust_angle'")
        thrust += [cmd.fixed.get(t.name, 0.0) for t in self.vehicle.fixed_thrusters]
        thrust_arr = np.clip(
            np.array(thrust, dtype=float), -np.array(self._astern_limits), self._thrust_limits
        )
        c_limits = np.array(self._control_limits)
        controls = np.array([cmd.controls.get(a.name, 0.0) for a in self.vehicle.controls])
        controls = np.clip(controls, -c_limits, c_limits)
        return self._scaled(np.concatenate((thrust_arr, rates, controls, offsets)))

    @staticmethod
    def _inside(value: float, limit: float, what: str) -> float:
        if not abs(value) <= limit * (1 + 1e-12):
            raise InputError(
                f"action: the command's {what} {value!r} is outside the action's +-{limit:g}"
            )
        return float(min(max(value, -limit), limit))

    def _scaled(self, a: np.ndarray) -> np.ndarray:
        if self.normalize_actions:
            return np.where(a < 0.0, a / self._low, a / self._high).astype(np.float32)
        return a

    def body_force(self) -> np.ndarray:
        """The delivered actuator force (N, paper body frame: x fwd, y starboard, z down) along
        the held translational DOFs (``(u_U, u_V)`` for the paper's X, Z, theta)."""
        m, d = self.sim.model, self.sim.data
        vecs = thrust_vectors(m, d)
        world = sum((f for _, _, f in vecs), np.zeros(3))
        body = FLIP @ (self.sim.rotation().T @ world)
        return body[self._force_axes]

    def _observation(self, meas: Measurement) -> np.ndarray:
        parts = [
            np.asarray(meas.pose, dtype=float)[self._idx],
            np.asarray(meas.pose_rate, dtype=float)[self._idx],
        ]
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
        """The episode's metrics, computed as ``odyssey-sim run`` does on the full-rate log,
        scored on the environment's held DOFs."""
        if self.loop is None:
            raise InputError("call reset() before metrics()")
        traj = self.loop.trajectory()
        return compute_metrics(traj, name, cycle_s, diverged=self._diverged, held=self.dofs)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from odyssey_sim.io.frames import OffscreenRenderer, replay_camera
        from odyssey_sim.viewer.scene import brighten, decorate

        if self._renderer is None:
            model = self.sim.model
            brighten(model)  # visual only
            vis = model.vis.global_
            vis.offwidth, vis.offheight = (
                max(vis.offwidth, self.width),
                max(vis.offheight, self.height),
            )
            self._renderer = OffscreenRenderer(model, self.width, self.height)
            self._camera = replay_camera(model)
        self._renderer.update(self.sim.model, self.sim.data, self._camera)
        decorate(self._renderer.scene, self.sim.model, self.sim.data)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _position_bound(scenario: Any) -> float:
    """``max(POSITION_BOUND_M, 10 x the largest start position offset)`` of ``scenario`` (m):
    the documented "10x the default scenario's offsets" rule, for any vehicle's scenario."""
    if scenario.initial_pose is not None:
        start = [abs(float(x)) for x in scenario.initial_pose[:3]]
    else:  # the paper state [X, Z, theta, ...]
        start = [abs(float(scenario.initial_state[0])), abs(float(scenario.initial_state[1]))]
    return max(POSITION_BOUND_M, 10.0 * max(start))
