"""Closed-loop runs: one controller against the MuJoCo plant on one scenario, scored.

:func:`run_closed_loop` takes *any* :class:`odyssey_sim.interfaces.Controller` (it never imports a
concrete controller) on *any* vehicle description, and returns a :class:`RunResult`
(trajectory, metrics, divergence flag). Nothing here is specific to one vehicle: units,
thrusters and the held DOFs come from the :class:`~odyssey_sim.vehicles.spec.VehicleSpec`.

Timing
------
Physics step ``dt`` (s, default :data:`odyssey_sim.plant.simulator.DEFAULT_TIMESTEP`), run length
``N = round(duration / dt)`` steps. The controller is called

* every physics step when ``controller.update_period is None`` (a continuous-time controller:
  zero-order hold over one ``dt``);
* otherwise at the nominal times ``t_k = k · period``, scheduled on the physics-step grid at
  step ``s_k = round(k · period / dt)``. The call therefore happens at ``s_k · dt``, within
  ``dt/2`` of ``t_k`` (the timing error is at most ``dt / 2``, and it does not accumulate since
  each ``s_k`` is rounded from the exact ``k · period``). Choosing ``dt`` dividing ``period``
  (e.g. 2 ms for the 0.25 s sub-intervals of the default split-ZOH) makes it exact. A period
  shorter than ``dt`` is refused.

Each call gets :class:`~odyssey_sim.interfaces.Measurement` of the true state plus, if the scenario
has sensor noise, one :meth:`~odyssey_sim.closed_loop.scenarios.MeasurementNoise.sample`
(seeded with ``seed``: the same seed gives a bitwise-identical run). The command is held until the
next call.

Logging and metrics
-------------------
Every physics step is logged, and the metrics are computed on that full-rate trajectory;
``log_every`` only thins the trajectory returned (and so the recording): every ``log_every``-th
row plus the last. Metrics never depend on how much is logged.

Row 0 is the initial state at ``t_0`` with the first command. Row ``j`` (``j >= 1``) is the
state at the end of a physics step together with the forces MuJoCo *delivered during* that
step (``actuator_force`` of its ``mj_fwdActuation``: lagged and clipped). Raw MuJoCo arrays are
copied per row and converted to paper coordinates in one vectorised pass at the end
(:mod:`odyssey_sim.plant.state`, the same formulas the controllers' measurements use).
Trajectory fields:

* ``applied_force = sum_j thrust_actual_j · d_j(α) + ideal force`` (N, body x, y, z), with
  ``d_j(α)`` thruster ``j``'s direction turned by its unit's angle;
* ``azimuth``: the unit angles for runs that command physical thrusters; for an ideal-force
  run (no thrust command at all, some ideal-force command) the unwrapped
  ``atan2(u_V, u_U)`` of the *commanded* ideal force, evaluated only where
  ``|u| > max(0.5 N, 0.01 · max|u|)`` and held at the last such value elsewhere (before the first
  one: the first one), so the undefined direction of a vanishing force adds no travel.
* ``subinterval``: ``PlantCommand.subinterval`` in force, -1 when ``None``.

A :class:`~odyssey_sim.errors.DivergenceError` (from the plant or a non-finite command) ends
the run: the trajectory is cut at the last good row and the metrics are computed on it with
``diverged=True``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from odyssey_sim.closed_loop.estimation import make_estimator
from odyssey_sim.closed_loop.metrics import compute_metrics
from odyssey_sim.closed_loop.scenarios import Scenario, get_scenario
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand
from odyssey_sim.plant import compiled_step
from odyssey_sim.plant.compiled_step import FeedbackRun
from odyssey_sim.plant.mjcf import IDEAL_ACTUATORS
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP, Simulator, StepLog
from odyssey_sim.plant.state import body_velocities, paper_states, poses
from odyssey_sim.registry import make_controller
from odyssey_sim.validation import integer, real_number
from odyssey_sim.vehicles.catalog import get_vehicle, rebuild
from odyssey_sim.vehicles.spec import VehicleSpec, rotate_about

__all__ = [
    "RunResult",
    "run_closed_loop",
    "sweep_cycle_times",
    "AZIMUTH_FORCE_FLOOR_N",
    "ClosedLoop",
    "update_period",
]

#: Most physics steps in one run: every step is logged for the metrics (~30 floats a row,
#: 2e6 rows = 0.5 GB), e.g. 4000 s at the 2 ms step.
MAX_STEPS = 2_000_000
#: ``compiled=None`` picks the compiled plant for runs of at least this many physics steps
#: (when numba is installed): loading the cached compiled loop costs ~1 s per process, and it
#: saves 7-17 ms per simulated second (split-zoh, direct-lqr; benchmarks/bench_peer.py), so it
#: pays from ~60-150 simulated s. Once loaded in a process, every run uses it.
AUTO_COMPILED_STEPS = 50_000
#: Default simulated time (s) between calls of a run's observer (live streaming).
OBSERVE_EVERY_S = 0.25
#: Absolute floor (N) of the force magnitude below which an ideal-force azimuth is held.
AZIMUTH_FORCE_FLOOR_N = 0.5
#: Relative part of that threshold (fraction of the run's peak commanded ideal force).
AZIMUTH_FORCE_REL = 0.01


@dataclass
class RunResult:
    """One closed-loop run: its trajectory, its metrics dict (docs/design.md keys), divergence,
    and the compiled MuJoCo model and vehicle the plant used (for recordings)."""

    trajectory: Trajectory
    metrics: dict[str, Any]
    diverged: bool
    model: mujoco.MjModel | None = None
    vehicle: VehicleSpec | None = None


def ideal_force_azimuth(force_cmd: np.ndarray) -> np.ndarray:
    """Unwrapped ``atan2(u_V, u_U)`` (rad) of an (N, 2) force series, held where it is small.

    Threshold ``max(AZIMUTH_FORCE_FLOOR_N, AZIMUTH_FORCE_REL · max |u|)`` (N). All zeros if the
    force never exceeds it.
    """
    mag = np.hypot(force_cmd[:, 0], force_cmd[:, 1])
    if mag.size == 0:
        return np.zeros(0)
    thresh = max(AZIMUTH_FORCE_FLOOR_N, AZIMUTH_FORCE_REL * float(mag.max()))
    big = np.flatnonzero(mag > thresh)
    if big.size == 0:
        return np.zeros(mag.size)
    ang = np.unwrap(np.arctan2(force_cmd[big, 1], force_cmd[big, 0]))
    # index of the latest "big" sample at or before each row (the first one before it)
    pos = np.searchsorted(big, np.arange(mag.size), side="right") - 1
    return ang[np.maximum(pos, 0)]


def _plant_vehicle(
    controller: Controller, vehicle: VehicleSpec | str | None, params: object
) -> VehicleSpec:
    if vehicle is not None and params is not None:
        raise InputError("give the plant as vehicle or as params, not both")
    if params is not None:
        return rebuild(controller.vehicle, params)
    return controller.vehicle if vehicle is None else get_vehicle(vehicle)


# ---- shared stepping (run_closed_loop, odyssey_sim.viewer, odyssey_sim.envs) -----------------
def update_period(controller: Controller, dt: float) -> float:
    """The controller's call period (s) on a ``dt`` physics grid (module docstring, Timing).

    A continuous-time law with a period below ``dt`` is sampled every step; a discrete design
    with such a period is refused (:class:`InputError`).
    """
    period = controller.update_period
    if isinstance(period, bool) or not (
        isinstance(period, (int, float)) and math.isfinite(period) and period > 0
    ):
        raise InputError(f"controller update period must be > 0 s, got {period!r}")
    if period < dt * (1.0 - 1e-9):
        if not controller.continuous_time:
            raise InputError(
                f"controller update period {period!r} s is shorter than the physics step {dt} s"
            )
        period = dt  # a continuous-time law sampled as often as the plant allows
    return period


class ClosedLoop:
    """A :class:`Simulator` stepped on the runner's schedule (module docstring, Timing).

    The one implementation of that schedule, shared by :func:`run_closed_loop`, the live viewer
    and the Gymnasium environment. :meth:`advance` steps the plant to a physics-step count,
    calling ``controller.update`` at steps ``round(k * period / dt)`` and holding its command;
    with ``controller=None`` the commands come from :meth:`command` (an agent, a user), held
    likewise. With a ``log`` every physics step is recorded and :meth:`trajectory` builds the
    run's :class:`Trajectory`; ``commands`` then lists ``(first log row, command, time)``.

    Call ``sim.reset(...)`` first, then :meth:`start` once, then :meth:`advance` as often as
    wanted (any chunking gives the same run: the schedule is in physics steps).
    """

    def __init__(
        self,
        sim: Simulator,
        controller: Controller | None = None,
        *,
        noise: Any = None,
        log: StepLog | None = None,
        estimator: Any = None,
    ) -> None:
        self.sim = sim
        self.controller = controller
        self.noise = noise
        #: What the controller sees instead of the true state (issue 12): ``None`` = truth
        #: (bitwise the historical run), else e.g. a
        #: :class:`~odyssey_sim.closed_loop.estimation.KalmanEstimator`.
        self.estimator = estimator
        self.log = log
        self.period = None if controller is None else update_period(controller, sim.dt)
        self.commands: list[tuple[int, PlantCommand, float]] = []
        self.steps = 0  # physics steps done since start()
        self._k = 0  # controller calls made
        self._next = 0  # physics step of the next call
        self._first: Measurement | None = None
        #: Compiled fast path (issue 13): the controller's LinearFeedback evaluated inside the
        #: compiled step loop every physics step (set by :func:`run_closed_loop`), else None.
        self.fast: FeedbackRun | None = None
        self.fast_axes: tuple[int, ...] = ()  # ideal-wrench components of its outputs

    def measure(self) -> Measurement:
        """The true state, plus one noise sample when the scenario has noise (or the
        estimator's estimate)."""
        if self.estimator is not None:
            return self.estimator.measure(self.sim)
        m = self.sim.measurement()
        if self.noise is not None:
            # the paper-state noise also corrupts the same entries of the 6-DOF pose and rate
            # (X, Z, theta and their rates), so every view of the measurement agrees
            state = m.state + self.noise.sample()
            pose, rate = m.pose.copy(), m.pose_rate.copy()
            pose[[0, 2, 4]], rate[[0, 2, 4]] = state[:3], state[3:]
            m = dataclasses.replace(m, state=state, pose=pose, pose_rate=rate)
        return m

    def start(self) -> None:
        """Reset the controller on the first measurement (the one its first update sees)."""
        if self.controller is not None:
            self._first = self.measure()
            self.controller.reset(self._first)

    def command(self, cmd: PlantCommand) -> None:
        """Apply ``cmd`` and hold it from now on (the first one also records log row 0)."""
        if not isinstance(cmd, PlantCommand):
            name = getattr(self.controller, "name", "agent")
            raise InputError(f"controller {name!r} returned {cmd!r}, not a PlantCommand")
        sim, log = self.sim, self.log
        sim.apply_command(cmd)
        if self.estimator is not None:  # the input its prediction uses
            self.estimator.command(cmd, sim.unit_angles())
        if log is not None:
            self.commands.append((log.rows, cmd, float(sim.data.time)))
            if log.rows == 0:
                log.record(sim.data)

    def advance(self, until: int) -> None:
        """Step the plant up to physics step ``until`` (counted from :meth:`start`)."""
        sim, ctrl = self.sim, self.controller
        if self.fast is not None:
            self._advance_fast(until)
            return
        while self.steps < until:
            if ctrl is not None and self.steps == self._next:
                meas = self._first if self.steps == 0 else self.measure()
                self.command(ctrl.update(meas))
                self._k += 1
                self._next = int(round(self._k * self.period / sim.dt))
            stop = until if ctrl is None else min(self._next, until)
            sim.step(stop - self.steps, self.log)
            self.steps = stop

    # ---- compiled linear-feedback fast path (issue 13) ----
    def _advance_fast(self, until: int) -> None:
        """:meth:`advance` for a controller updated every step by a :class:`LinearFeedback`:
        the first command goes through Python as usual (log row 0, actuator set-up), then the
        compiled loop evaluates the same law before every step (bitwise the same commands)."""
        fast, sim = self.fast, self.sim
        if self.steps == 0 and self.steps < until:
            self.command(self.controller.update(self._first))
        if self.steps < until:
            fast.row = self.steps
            sim.step_compiled(until - self.steps, self.log, fast)
            self.steps = until
            if fast.bad:
                raise DivergenceError(
                    f"non-finite actuator command at t = {sim.time:.3f} s", sim.time
                )
        self._k = self._next = self.steps

    def _fast_wrench(self, rows: int) -> np.ndarray:
        """(rows, 6) ideal wrench in force per log row: row j >= 1 holds the command of step
        ``j - 1`` (the one applied during the step that ended there), row 0 the first."""
        u = self.fast.out[np.maximum(np.arange(rows) - 1, 0)]
        wrench = np.zeros((rows, 6))
        wrench[:, list(self.fast_axes)] = u
        return wrench

    # ---- end of the fast path ----

    def trajectory(self) -> Trajectory:
        """The logged run (needs a ``log``); after a divergence it ends at the last good row."""
        if self.log is None:
            raise InputError("trajectory() needs a ClosedLoop built with a log")
        if self.log.rows == 0:  # diverged before the first row (non-finite first command)
            self.log.record(self.sim.data)
        commands = self.commands or [(0, PlantCommand(), 0.0)]
        if self.fast is not None:
            return _trajectory(self.sim, self.log, commands, self._fast_wrench(self.log.rows))
        return _trajectory(self.sim, self.log, commands)


# ---- end of the shared stepping --------------------------------------------------------------


def run_closed_loop(
    controller: Controller,
    scenario: Scenario | str,
    *,
    vehicle: VehicleSpec | str | None = None,
    params: object = None,
    duration: float | None = None,
    seed: int = 0,
    timestep: float = DEFAULT_TIMESTEP,
    thrust_lag: bool = True,
    log_every: int = 1,
    spin_up: bool = False,
    estimator: str = "truth",
    observer: Callable[[Trajectory], None] | None = None,
    observe_every: float = OBSERVE_EVERY_S,
    compiled: bool | None = None,
    integrator: str = "euler",
) -> RunResult:
    """Run ``controller`` against the MuJoCo plant on ``scenario`` and score it.

    Parameters
    ----------
    controller : any :class:`~odyssey_sim.interfaces.Controller`.
    scenario : a :class:`~odyssey_sim.closed_loop.scenarios.Scenario` or a registered name.
    vehicle : the plant (default: the vehicle the controller was designed for). A different
        description of the same actuator layout is a perturbed plant.
    params : instead of ``vehicle``: the controller's registered vehicle rebuilt from these
        parameters (e.g. a perturbed :class:`~odyssey_sim.vehicles.params.VehicleParams`).
    duration : run length (s, > 0), default the scenario's.
    seed : noise seed (non-negative int), used only if the scenario has noise.
    timestep : physics step (s). thrust_lag : the plant's first-order thrust lag on/off.
    log_every : keep one row every this many physics steps in the returned trajectory
        (integer >= 1; the metrics always use every step).
    estimator : what the controller sees: ``"truth"`` (the state, plus the scenario's state
        noise) or ``"kalman"`` (:mod:`odyssey_sim.closed_loop.estimation`: the navigation
        sensors through a Kalman filter on the controller's design model, seeded by ``seed``;
        the trajectory's ``estimate*`` and ``innovation`` fields hold its output).
    spin_up : start the units at rest instead of at the controller's ``steady_unit_rates``
        (the default is the steady cycle the paper's design assumes; spinning up from rest
        adds the drive's reaction torque on the hull).
    observer : called as the run goes (e.g. a live Rerun stream) with a :class:`Trajectory` of
        the full-rate rows logged since its previous call, every ``observe_every`` s of
        simulated time and once at the end; every row is passed exactly once. It changes no
        value of the run (the schedule is in physics steps, so any chunking gives the same
        run). The blocks' ``meta`` holds ``vehicle`` and ``held_dofs``.
    observe_every : simulated seconds between observer calls (> 0).
    compiled : step the plant through the numba-compiled loop
        (:mod:`odyssey_sim.plant.compiled_step`; bitwise the same run). ``None`` (default):
        when numba is installed and the run has at least :data:`AUTO_COMPILED_STEPS` physics
        steps (enough to pay loading the compiled code, ~1 s per process). A controller whose
        :meth:`~odyssey_sim.interfaces.Controller.linear_feedback` is not ``None``, updated every
        physics step with no noise, estimator or observer, then runs with no Python call per
        step (the law is evaluated in the compiled loop, same commands bit for bit).
    integrator : the plant's MuJoCo integrator, ``"euler"`` or ``"implicitfast"``
        (:class:`~odyssey_sim.plant.simulator.Simulator`; stable at 10-20 ms steps).

    Returns
    -------
    RunResult
        ``metrics`` from :func:`odyssey_sim.closed_loop.metrics.compute_metrics` with the
        controller's name and its ``cycle_s``, scored on the vehicle's held DOFs.

    Raises
    ------
    InputError
        Bad scenario, duration, seed, timestep, ``log_every``, too many steps, a controller
        update period that is not a positive number >= ``timestep``, or a controller whose
        commands do not fit the vehicle.
    """
    if isinstance(scenario, str):
        scenario = get_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise InputError(f"scenario must be a Scenario or a scenario name, got {scenario!r}")
    if not isinstance(controller, Controller):
        raise InputError(
            f"controller must be a odyssey_sim.interfaces.Controller, got {controller!r}"
        )
    log_every = integer(log_every, "log_every", low=1)
    seed = integer(seed, "seed", low=0)
    total = (
        scenario.duration_s
        if duration is None
        else real_number(duration, "duration", low=0.0, low_open=True, high=1e9)
    )
    plant = _plant_vehicle(controller, vehicle, params)
    noise = scenario.noise_generator(seed) if scenario.has_noise else None

    # ---- compiled plant (issue 13) ----
    if compiled is None:
        steps_guess = round(total / real_number(timestep, "timestep", low=1e-6, high=1.0))
        compiled = compiled_step.AVAILABLE and (
            steps_guess >= AUTO_COMPILED_STEPS or compiled_step.loaded()
        )
    elif not isinstance(compiled, bool):
        raise InputError(f"compiled must be True, False or None, got {compiled!r}", "compiled")
    elif compiled and not compiled_step.AVAILABLE:
        raise InputError(
            "compiled: the compiled plant needs numba (pip install 'odyssey-sim[fast]')",
            "compiled",
        )
    # ---- end of the compiled plant ----
    sim = Simulator(
        plant,
        compiled=compiled,
        integrator=integrator,
        timestep=timestep,
        thrust_lag=thrust_lag,
        current=scenario.current,
        ideal_wrench=controller.uses_ideal_wrench,
    )
    dt = sim.dt
    n_steps = max(1, int(round(total / dt)))
    if n_steps > MAX_STEPS:
        raise InputError(
            f"duration: a {total:g} s run at a {dt:g} s physics step is {n_steps:.3g} steps; "
            f"the limit is {MAX_STEPS:.0e} (choose a larger timestep or a shorter duration)",
            "duration",
        )
    loop = ClosedLoop(
        sim, controller, noise=noise, log=StepLog(sim.model, n_steps + 2, 1)
    )  # validates the controller's update period
    period = loop.period
    # ---- estimator hook (issue 12): truth leaves the loop exactly as before ----
    if estimator != "truth":
        loop.estimator = make_estimator(estimator, controller, sim.model, period, seed=seed)
    # ---- end of the estimator hook ----
    rates0 = {} if spin_up else dict(controller.steady_unit_rates)
    angles0 = scenario.unit_angles(getattr(controller, "steady_unit_angles", {}))
    if scenario.initial_pose is None:
        sim.reset(scenario.x0, angles0, rates0)
    else:  # a 6-DOF start (issue 11)
        sim.reset(
            None,
            angles0,
            rates0,
            pose=scenario.initial_pose,
            velocity=scenario.initial_velocity,
        )
    # the DOFs scored are the controller's (a 6-DOF design on odyssey4 holds all six; the
    # paper's designs the vehicle's X, Z, theta)
    held = tuple(getattr(controller, "held_dofs", plant.held_dofs))

    # ---- observer hook (live streaming): the same run, stepped in observe_every blocks ----
    every = n_steps
    if observer is not None:
        if not callable(observer):
            raise InputError(f"observer must be callable, got {observer!r}", "observer")
        period_s = real_number(observe_every, "observe_every", low=0.0, low_open=True)
        every = max(1, round(period_s / dt))
    block_meta = {"vehicle": plant.name, "held_dofs": list(held)}
    sent = 0  # log rows already passed to the observer
    # ---- compiled linear-feedback fast path (issue 13) ----
    feedback = controller.linear_feedback() if compiled else None
    if (
        feedback is not None
        and noise is None
        and loop.estimator is None
        and observer is None
        and period == dt
    ):
        ids = [sim.model.actuator(IDEAL_ACTUATORS[a]).id for a in feedback.axes]
        loop.fast = FeedbackRun(np.array(feedback.K), feedback.limit, ids, n_steps + 2)
        loop.fast_axes = tuple(feedback.axes)
    # ---- end of the fast path ----
    diverged = False
    try:
        loop.start()
        if observer is None:
            loop.advance(n_steps)
        else:
            for until in range(every, n_steps + every, every):
                loop.advance(min(until, n_steps))
                sent = _notify(observer, loop, sent, block_meta)
    except DivergenceError:
        diverged = True
    traj = loop.trajectory()
    if observer is not None:
        _notify(observer, loop, sent, block_meta)
    # ---- end of the observer hook ----
    if loop.estimator is not None:
        traj = dataclasses.replace(traj, **loop.estimator.trajectory_fields())
    info = controller.describe()
    traj.meta = {
        "controller": controller.name,
        "controller_params": info,
        "vehicle": plant.name,
        "scenario": scenario.describe(),
        "seed": int(seed),
        "estimator": estimator,
        "timestep_s": dt,
        "thrust_lag": bool(thrust_lag),
        "log_every": log_every,
        "duration_s": total,
        "update_period_s": period,
        "diverged": diverged,
        "held_dofs": list(held),
    }
    metrics = compute_metrics(
        traj, controller.name, controller.cycle_s, diverged=diverged, held=held
    )
    if log_every > 1:
        keep = np.arange(0, len(traj), log_every)
        if keep[-1] != len(traj) - 1:
            keep = np.append(keep, len(traj) - 1)
        traj = traj.rows(keep)
    return RunResult(
        trajectory=traj,
        metrics=metrics,
        diverged=bool(metrics["diverged"]),
        model=sim.model,
        vehicle=plant,
    )


# ---- observer hook: the rows logged since the last call, as a Trajectory ------------------
def _notify(
    observer: Callable[[Trajectory], None], loop: ClosedLoop, sent: int, meta: dict[str, object]
) -> int:
    """Pass log rows ``sent:`` to ``observer`` (if any); return the rows passed so far."""
    log = loop.log
    rows = 0 if log is None else log.rows
    if log is None or rows <= sent:
        return sent
    block = StepLog.__new__(StepLog)  # a view of rows sent:rows, re-based to row 0
    block.t, block.qpos = log.t[sent:rows], log.qpos[sent:rows]
    block.qvel, block.force = log.qvel[sent:rows], log.force[sent:rows]
    block.every, block.rows, block.pending = log.every, rows - sent, 0
    commands = loop.commands or [(0, PlantCommand(), 0.0)]
    starts = [c[0] for c in commands]
    first = max(int(np.searchsorted(starts, sent, side="right")) - 1, 0)  # in force at row sent
    rebased = [(max(r - sent, 0), c, tc) for r, c, tc in commands[first:] if r < rows]
    traj = _trajectory(loop.sim, block, rebased)
    traj.meta = dict(meta)
    observer(traj)
    return rows


# ---- end of the observer hook ------------------------------------------------------------------


def _command_table(
    sim: Simulator, commands: list[tuple[int, PlantCommand, float]], t: np.ndarray
) -> dict[str, np.ndarray]:
    """Per log row, the commands in force: thrust per thruster, each unit's angle reference
    (``angle + rate (t - t_cmd)``, NaN when rate-commanded), ideal wrench, sub-interval."""
    vehicle = sim.vehicle
    n = t.shape[0]
    starts = np.array([c[0] for c in commands])
    which = np.maximum(np.searchsorted(starts, np.arange(n), side="right") - 1, 0)
    thrust_rows, angle_rows, rate_rows, wrench_rows, subs = [], [], [], [], []
    for _, cmd, _ in commands:
        thrusts, angles, rates = [], [], []
        for unit in vehicle.azimuth_units:
            uc = cmd.units.get(unit.name)
            thrusts += list(uc.thrust) if uc is not None else [0.0] * len(unit.thrusters)
            angles.append(np.nan if uc is None or uc.angle is None else uc.angle)
            rates.append(0.0 if uc is None else uc.rate)
        thrusts += [cmd.fixed.get(f.name, 0.0) for f in vehicle.fixed_thrusters]
        thrust_rows.append(thrusts)
        angle_rows.append(angles)
        rate_rows.append(rates)
        wrench_rows.append((0.0,) * 6 if cmd.ideal_wrench is None else cmd.ideal_wrench)
        subs.append(-1 if cmd.subinterval is None else cmd.subinterval)
    k = len(vehicle.azimuth_units)
    t_cmd = np.array([tc for _, _, tc in commands])
    angle = np.array(angle_rows, dtype=float).reshape(len(commands), k)
    rate = np.array(rate_rows, dtype=float).reshape(len(commands), k)
    ref = angle[which] + rate[which] * (t - t_cmd[which])[:, None]
    m = len(vehicle.all_thrusters)
    return {
        "thrust": np.array(thrust_rows, dtype=float).reshape(len(commands), m)[which],
        "angle_ref": ref,
        "wrench": np.array(wrench_rows, dtype=float)[which],
        "subinterval": np.array(subs, dtype=np.int64)[which],
    }


def _thrust_directions(vehicle: VehicleSpec, unit_angle: np.ndarray) -> np.ndarray:
    """(N, m, 3) body-frame direction of every thruster, unit thrusters turned by their unit."""
    n = unit_angle.shape[0]
    out = []
    for k, unit in enumerate(vehicle.azimuth_units):
        for thr in unit.thrusters:
            out.append(rotate_about(unit.axis, unit_angle[:, k], thr.direction))
    for thr in vehicle.fixed_thrusters:
        out.append(np.tile(thr.direction, (n, 1)))
    return np.stack(out, axis=1) if out else np.zeros((n, 0, 3))


def _trajectory(
    sim: Simulator,
    log: StepLog,
    commands: list[tuple[int, PlantCommand, float]],
    wrench: np.ndarray | None = None,
) -> Trajectory:
    """The logged run as a :class:`Trajectory`; ``wrench`` (rows, 6): the ideal wrench in
    force per row when the commands were not recorded one by one (the compiled fast path)."""
    vehicle, model = sim.vehicle, sim.model
    rows = log.rows
    t, qpos, qvel, force = log.t[:rows], log.qpos[:rows], log.qvel[:rows], log.force[:rows]
    cmd = _command_table(sim, commands, t)
    if wrench is not None:
        cmd["wrench"] = wrench
    unit_angle = qpos[:, [u.qpos for u in sim.units]]
    unit_rate = qvel[:, [u.dof for u in sim.units]]
    names = tuple(thr.name for thr in vehicle.all_thrusters)
    thrust_actual = force[:, [model.actuator(name).id for name in names]]
    if sim.has_ideal_wrench:
        wrench_actual = force[:, [model.actuator(name).id for name in IDEAL_ACTUATORS]]
    else:
        wrench_actual = np.zeros((rows, 6))
    directions = _thrust_directions(vehicle, unit_angle)
    applied = np.einsum("nm,nmk->nk", thrust_actual, directions) + wrench_actual[:, :3]
    ideal_cmd = cmd["wrench"]
    ideal_run = not np.any(cmd["thrust"] != 0.0) and np.any(ideal_cmd != 0.0)
    if ideal_run:
        azimuth = ideal_force_azimuth(ideal_cmd[:, [0, 2]])[:, None]
    else:
        azimuth = unit_angle.copy()
    groups, col = [], 0
    for unit in vehicle.azimuth_units:
        groups.append(tuple(range(col, col + len(unit.thrusters))))
        col += len(unit.thrusters)
    return Trajectory(
        t=t.copy(),
        state=paper_states(qpos, qvel),
        pose=poses(qpos),
        nu=body_velocities(qpos, qvel),
        pos_mj=qpos[:, 0:3].copy(),
        quat_mj=qpos[:, 3:7].copy(),
        unit_names=tuple(u.name for u in vehicle.azimuth_units),
        unit_angle=unit_angle,
        unit_angle_ref=cmd["angle_ref"],
        unit_rate=unit_rate,
        thruster_names=names,
        unit_thrusters=tuple(groups),
        thrust_cmd=cmd["thrust"],
        thrust_actual=thrust_actual,
        ideal_wrench_cmd=ideal_cmd,
        ideal_wrench_actual=wrench_actual,
        applied_force=applied,
        azimuth=azimuth,
        subinterval=cmd["subinterval"],
    )


def sweep_cycle_times(
    controller: str | Callable[[float], Controller],
    cycles: Iterable[float],
    *,
    scenario: Scenario | str = "default",
    options: Mapping[str, object] | None = None,
    **run_kwargs: Any,
) -> list[dict[str, Any]]:
    """Metrics of one run per cycle time (s), in the order given.

    ``controller`` is a controller name (built with ``cycle=Δt`` and ``options``) or a factory
    ``Δt -> Controller``. ``run_kwargs`` go to :func:`run_closed_loop`. Sequential; the studies
    parallelise over cycle times (:mod:`odyssey_sim.studies.sweep`).
    """
    if isinstance(controller, str):
        name, opts = controller, dict(options or {})

        def factory(cycle: float) -> Controller:
            return make_controller(name, cycle=cycle, **opts)

    elif callable(controller):
        if options:
            raise InputError("options are only used with a controller name")
        factory = controller
    else:
        raise InputError(f"controller must be a name or a factory, got {controller!r}")
    return [run_closed_loop(factory(float(c)), scenario, **run_kwargs).metrics for c in cycles]
