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

* ``applied_force = sum_j thrust_actual_j · d_j(α) + ideal force + sum_c F_c`` (N, body x,
  y, z), with ``d_j(α)`` thruster ``j``'s direction turned by its unit's angle and ``F_c``
  (``control_force_vector``) the force control fin or propeller ``c`` applied: a fin's lift
  along its lift axis plus its drag against ``x``, a propeller's ``(1 - t) T`` along its
  direction;
* ``control_actual`` / ``control_force``: the control fins' angles and the propellers' shaft
  speeds in force, and each one's lift or thrust along its axis. The plant computes these
  forces every step from the state at the step's start (the flow at the hull's flow point and
  the activations); they are evaluated again here, vectorised with the same formulas
  (:meth:`~odyssey_sim.plant.hydrodynamics.Hydrodynamics.control_forces`), from the logged
  state of the previous row (row 0: its own), so row ``j`` holds the force of the step that
  ended there, like ``actuator_force``. This needs the full-rate log, which the runner always
  keeps (``log_every`` thins only the returned trajectory), and both step implementations log
  the same ``qpos``, ``qvel`` and activations bit for bit, so the fields do too;
* ``azimuth``: the unit angles for runs that command physical thrusters; for an ideal-force
  run (no thrust command at all, some ideal-force command) the unwrapped
  ``atan2(u_V, u_U)`` of the *commanded* ideal force, evaluated only where
  ``|u| > max(0.5 N, 0.01 · max|u|)`` and held at the last such value elsewhere (before the first
  one: the first one), so the undefined direction of a vanishing force adds no travel.
* ``subinterval``: ``PlantCommand.subinterval`` in force, -1 when ``None``.

A :class:`~odyssey_sim.errors.DivergenceError` of the plant (a non-finite state, a MuJoCo
bad-state warning) ends the run: the trajectory is cut at the last good row and the metrics are
computed on it with ``diverged=True``. The controller is user code: an exception in its
``reset``/``update`` (``SystemExit`` included), a result that is not a well-formed
:class:`~odyssey_sim.interfaces.PlantCommand` or a non-finite command raises
:class:`~odyssey_sim.errors.UserCodeError` naming the controller, the call and the simulated
time (:class:`ClosedLoop`); no metrics are made of such a run.

The run is built by :func:`odyssey_sim.closed_loop.build.build_run` from a
:class:`~odyssey_sim.closed_loop.build.RunOptions` (the one builder the viewer, the Gymnasium
environment and the noise study use too).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from odyssey_sim.closed_loop.build import (
    DEFAULT_RECORD_HZ,
    MAX_STEPS,
    OBSERVE_EVERY_S,
    RunOptions,
    build_run,
)
from odyssey_sim.closed_loop.faults import Fault, FaultSchedule
from odyssey_sim.closed_loop.metrics import compute_metrics
from odyssey_sim.closed_loop.scenarios import Scenario
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import DivergenceError, InputError, UserCodeError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand, UnitCommand
from odyssey_sim.plant.compiled_step import FeedbackRun
from odyssey_sim.plant.mjcf import IDEAL_ACTUATORS
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP, Simulator, StepLog
from odyssey_sim.plant.state import body_velocities, hull_rotations, paper_states, poses
from odyssey_sim.registry import make_controller
from odyssey_sim.usercode import describe
from odyssey_sim.vehicles.spec import VehicleSpec, rotate_about

__all__ = [
    "RunResult",
    "run",
    "run_closed_loop",
    "sweep_cycle_times",
    "AZIMUTH_FORCE_FLOOR_N",
    "ClosedLoop",
    "MAX_STEPS",
    "OBSERVE_EVERY_S",
    "RunOptions",
    "update_period",
]

#: Absolute floor (N) of the force magnitude below which an ideal-force azimuth is held.
AZIMUTH_FORCE_FLOOR_N = 0.5
#: Relative part of that threshold (fraction of the run's peak commanded ideal force).
AZIMUTH_FORCE_REL = 0.01


@dataclass
class RunResult:
    """One closed-loop run: its trajectory, its metrics dict (docs/design.md keys), divergence,
    the compiled MuJoCo model and vehicle the plant used (for recordings), and the MuJoCo state
    ``qpos``/``qvel`` it started from (row 0 of the full-rate log)."""

    trajectory: Trajectory
    metrics: dict[str, Any]
    diverged: bool
    model: mujoco.MjModel | None = None
    vehicle: VehicleSpec | None = None
    initial_qpos: np.ndarray | None = None
    initial_qvel: np.ndarray | None = None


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


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _check_command(cmd: object) -> str | None:
    """What is wrong with a controller's command (``None``: it is a well-formed PlantCommand
    whose numbers are all real; finiteness is checked by :func:`_finite_command`)."""
    if not isinstance(cmd, PlantCommand):
        return f"returned {_one_line(repr(cmd))[:120]}, not a PlantCommand"
    if not isinstance(cmd.units, Mapping) or not isinstance(cmd.fixed, Mapping):
        return "returned a PlantCommand whose units/fixed are not mappings"
    for name, uc in cmd.units.items():
        if not isinstance(uc, UnitCommand):
            return f"returned a unit command for {name!r} that is not a UnitCommand: {uc!r}"
        seq = isinstance(uc.thrust, (tuple, list)) or (
            isinstance(uc.thrust, np.ndarray) and uc.thrust.ndim == 1
        )
        if not seq or not all(_is_real(v) for v in uc.thrust):
            return f"returned thrust for unit {name!r} that is not a sequence of numbers: " + repr(
                uc.thrust
            )
        if not _is_real(uc.rate) or not (uc.angle is None or _is_real(uc.angle)):
            return f"returned a rate/angle for unit {name!r} that is not a number"
    for name, f in cmd.fixed.items():
        if not _is_real(f):
            return f"returned thrust {f!r} for fixed thruster {name!r}, not a number"
    w = cmd.ideal_wrench
    if w is not None and (
        not isinstance(w, (tuple, list)) or len(w) != 6 or not all(_is_real(v) for v in w)
    ):
        return f"returned an ideal wrench that is not 6 numbers: {w!r}"
    return None


def _is_real(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))


def _finite_command(cmd: PlantCommand) -> bool:
    """Every number of a (well-formed) command is finite."""
    for uc in cmd.units.values():
        if not all(map(math.isfinite, uc.thrust)) or not math.isfinite(uc.rate):
            return False
        if uc.angle is not None and not math.isfinite(uc.angle):
            return False
    if not all(map(math.isfinite, cmd.fixed.values())):
        return False
    return cmd.ideal_wrench is None or all(map(math.isfinite, cmd.ideal_wrench))


class ClosedLoop:
    """A :class:`Simulator` stepped on the runner's schedule (module docstring, Timing).

    The one implementation of that schedule, shared by :func:`run_closed_loop`, the live viewer,
    the Gymnasium environment and the noise study (all built by
    :func:`odyssey_sim.closed_loop.build.build_run`). :meth:`advance` steps the plant to a
    physics-step count, calling ``controller.update`` at steps ``round(k * period / dt)`` and
    holding its command; with ``controller=None`` the commands come from :meth:`command` (an
    agent, a user), held likewise. With a ``log`` every physics step is recorded and
    :meth:`trajectory` builds the run's :class:`Trajectory`; ``commands`` then lists
    ``(first log row, command, time)``.

    The controller is user code: every ``reset``/``update`` call goes through
    :meth:`_call_controller`, which turns an exception it raises (``SystemExit`` included), a
    result that is not a well-formed :class:`PlantCommand` or a non-finite command into
    :class:`~odyssey_sim.errors.UserCodeError` naming the controller, the call and the
    simulated time.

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
        #: What the controller sees instead of the true state: ``None`` = truth (bitwise the
        #: historical run), else e.g. a
        #: :class:`~odyssey_sim.closed_loop.estimation.KalmanEstimator`.
        self.estimator = estimator
        self.log = log
        self.period = None if controller is None else update_period(controller, sim.dt)
        self.commands: list[tuple[int, PlantCommand, float]] = []
        self.steps = 0  # physics steps done since start()
        self._k = 0  # controller calls made
        self._next = 0  # physics step of the next call
        self._first: Measurement | None = None
        #: Compiled fast path: the controller's LinearFeedback evaluated inside the compiled
        #: step loop every physics step (set by the run builder), else None.
        self.fast: FeedbackRun | None = None
        self.fast_axes: tuple[int, ...] = ()  # ideal-wrench components of its outputs
        #: Called as ``on_command(self)`` after every controller command is applied.
        self.on_command: Callable[[ClosedLoop], None] | None = None
        #: The run's actuator faults (set by the run builder; ``None``: none), applied to every
        #: command from their times; ``tell_faults``: the controller's ``on_fault`` is called.
        self.faults: FaultSchedule | None = None
        self.tell_faults = False
        self._held: PlantCommand | None = None  # the last command, as the controller gave it

    @property
    def next_call(self) -> int:
        """Physics step (counted from :meth:`start`) of the next controller call."""
        return self._next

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

    # ---- calls into user code ----
    def _owner(self) -> str:
        ctrl = self.controller
        name = getattr(ctrl, "name", None)
        cls = type(ctrl)
        where = f"{cls.__module__}.{cls.__qualname__}"
        return f"controller {name!r} ({where})" if isinstance(name, str) else f"controller {where}"

    def _user_error(self, call: str, what: str) -> UserCodeError:
        owner, t = self._owner(), self.sim.time
        return UserCodeError(f"{owner}: {call} {what} at t = {t:.3f} s", owner, call, t)

    def _call_controller(self, call: str, meas: Measurement) -> Any:
        """``controller.<call>(meas)``; user-code failures become :class:`UserCodeError`."""
        try:
            out = getattr(self.controller, call)(meas)
        except SystemExit as exc:
            raise self._user_error(call, describe(exc)) from None
        except MemoryError:  # the machine's, not the code's (the CLI reports it as such)
            raise
        except Exception as exc:
            raise self._user_error(call, f"raised {describe(exc)}") from exc
        if call == "update":
            problem = _check_command(out)
            if problem is not None:
                raise self._user_error(call, problem)
            if not _finite_command(out):
                if not np.all(np.isfinite(meas.state)):  # not the law's fault: its input
                    raise DivergenceError(
                        f"non-finite measurement at t = {self.sim.time:.3f} s (the estimate "
                        "diverged)",
                        self.sim.time,
                    )
                raise self._user_error(call, f"returned a non-finite command {_short(out)}")
        return out

    # ---- end of the calls into user code ----

    def start(self) -> None:
        """Reset the controller on the first measurement (the one its first update sees)."""
        if self.controller is not None:
            self._first = self.measure()
            self._call_controller("reset", self._first)

    def command(self, cmd: PlantCommand) -> None:
        """Apply ``cmd`` and hold it from now on (the first one also records log row 0)."""
        if not isinstance(cmd, PlantCommand):
            raise InputError(f"command must be a PlantCommand, got {cmd!r}", "command")
        sim, log = self.sim, self.log
        if self.faults is not None:  # what the failed actuators make of it
            self._held, cmd = cmd, self.faults.apply(cmd)
        sim.apply_command(cmd)
        if self.estimator is not None:  # the input its prediction uses
            self.estimator.command(cmd, sim.unit_angles())
        if log is not None:
            self.commands.append((log.rows, cmd, float(sim.data.time)))
            if log.rows == 0:
                log.record(sim.data)
        if self.on_command is not None:
            self.on_command(self)

    def advance(self, until: int) -> None:
        """Step the plant up to physics step ``until`` (counted from :meth:`start`)."""
        sim, ctrl = self.sim, self.controller
        if self.fast is not None:
            self._advance_fast(until)
            return
        while self.steps < until:
            if self.faults is not None and self.faults.next_step is not None:
                self._fault_due()
            if ctrl is not None and self.steps == self._next:
                meas = self._first if self.steps == 0 else self.measure()
                self.command(self._call_controller("update", meas))
                self._k += 1
                self._next = int(round(self._k * self.period / sim.dt))
            stop = until if ctrl is None else min(self._next, until)
            if self.faults is not None and self.faults.next_step is not None:
                stop = min(stop, max(self.faults.next_step, self.steps + 1))
            observe_at = self._observe_estimator()
            if observe_at is not None:
                stop = min(stop, observe_at)
            sim.step(stop - self.steps, self.log)
            self.steps = stop

    def _observe_estimator(self) -> int | None:
        """Let an estimator that reads every sensor sample (one with ``next_due``, s, and
        ``observe(sim)``) observe the plant at each epoch due now; the physics step of its next
        epoch (``None``: no such estimator). The schedule stays in physics steps: the plant
        steps the same, chunked at the epochs."""
        est = self.estimator
        observe = getattr(est, "observe", None)
        if observe is None:
            return None
        dt = self.sim.dt
        while True:
            due = est.next_due
            ahead = math.ceil((due - self.sim.time) / dt - 1e-3)
            if ahead > 0:
                return self.steps + ahead
            observe(self.sim)
            if est.next_due <= due:  # not due after all (the clock's rounding): a step later
                return self.steps + 1

    def _fault_due(self) -> None:
        """Switch on the faults due at this step: tell the controller (when it is told) and
        re-apply the command in force through them."""
        faults = self.faults
        if faults.next_step > self.steps:
            return
        started = faults.activate(self.steps, self.sim.unit_angles())
        if self.tell_faults and self.controller is not None:
            for fault, angle in started:
                try:
                    self.controller.on_fault(fault, float(self.sim.time), angle)
                except MemoryError:
                    raise
                except InputError:
                    raise
                except Exception as exc:
                    raise self._user_error("on_fault", f"raised {describe(exc)}") from exc
        if self._held is not None:
            self.command(self._held)

    # ---- compiled linear-feedback fast path ----
    def _advance_fast(self, until: int) -> None:
        """:meth:`advance` for a controller updated every step by a :class:`LinearFeedback`:
        the first command goes through Python as usual (log row 0, actuator set-up), then the
        compiled loop evaluates the same law before every step (bitwise the same commands)."""
        fast, sim = self.fast, self.sim
        if self.steps == 0 and self.steps < until:
            self.command(self._call_controller("update", self._first))
        if self.steps < until:
            fast.row = self.steps
            sim.step_compiled(until - self.steps, self.log, fast)
            self.steps = until
            if fast.bad:  # the state is finite (the plant checked it): the law's output is not
                raise self._user_error(
                    "update", "returned a non-finite command (its linear feedback)"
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
        if self.log.rows == 0:  # diverged before the first row
            self.log.record(self.sim.data)
        commands = self.commands or [(0, PlantCommand(), 0.0)]
        if self.fast is not None:
            return _trajectory(self.sim, self.log, commands, self._fast_wrench(self.log.rows))
        return _trajectory(self.sim, self.log, commands)


def _short(cmd: PlantCommand) -> str:
    """The command's numbers on one short line (for error messages)."""
    parts = [f"{n}: thrust {list(u.thrust)} rate {u.rate}" for n, u in cmd.units.items()]
    parts += [f"{n}: {v}" for n, v in cmd.fixed.items()]
    if cmd.ideal_wrench is not None:
        parts.append(f"ideal wrench {list(cmd.ideal_wrench)}")
    return _one_line("(" + "; ".join(parts) + ")")[:200]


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
    record_hz: float | None = DEFAULT_RECORD_HZ,
    faults: tuple[Fault | str, ...] = (),
    fault_aware: bool = False,
) -> RunResult:
    """Run ``controller`` against the MuJoCo plant on ``scenario`` and score it.

    The keyword arguments are the fields of :class:`~odyssey_sim.closed_loop.build.RunOptions`
    (validated there) and the run is :func:`run` of those options: built by
    :func:`~odyssey_sim.closed_loop.build.build_run`, stepped, scored.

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
    timestep : physics step (s). thrust_lag : the plant's first-order thrust lag on/off (bool).
    log_every : keep one row every this many physics steps in the returned trajectory
        (integer >= 1; the metrics always use every step).
    estimator : what the controller sees: ``"truth"`` (the state, plus the scenario's state
        noise) or ``"kalman"`` (:mod:`odyssey_sim.closed_loop.estimation`: the navigation
        sensors through a Kalman filter on the controller's design model, seeded by ``seed``;
        the trajectory's ``estimate*`` and ``innovation`` fields hold its output).
    spin_up : start the units at rest instead of at the controller's ``steady_unit_rates``
        (bool; the default is the steady cycle the paper's design assumes; spinning up from
        rest adds the drive's reaction torque on the hull).
    observer : called as the run goes (e.g. a live Rerun stream) with a :class:`Trajectory` of
        the full-rate rows logged since its previous call, every ``observe_every`` s of
        simulated time and once at the end; every row is passed exactly once. It changes no
        value of the run (the schedule is in physics steps, so any chunking gives the same
        run). The blocks' ``meta`` holds ``vehicle`` and ``held_dofs``.
    observe_every : simulated seconds between observer calls (> 0).
    compiled : step the plant through the numba-compiled loop
        (:mod:`odyssey_sim.plant.compiled_step`; bitwise the same run). ``None`` (default):
        the compiled loop wherever it compiled (numba is a core dependency), else the NumPy
        reference. A controller whose
        :meth:`~odyssey_sim.interfaces.Controller.linear_feedback` is not ``None``, updated every
        physics step with no noise, estimator or observer, then runs with no Python call per
        step (the law is evaluated in the compiled loop, same commands bit for bit).
    integrator : the plant's MuJoCo integrator, ``"euler"`` or ``"implicitfast"``
        (:class:`~odyssey_sim.plant.simulator.Simulator`; stable at 10-20 ms steps).
    record_hz : the rate (Hz) a recording of this run keeps its smooth signals at (``None``:
        every row), stored in ``trajectory.meta["record_hz"]``; the run and its metrics do not
        depend on it.
    faults : actuator faults (:class:`~odyssey_sim.closed_loop.faults.Fault`, or
        ``NAME:KIND@T`` strings) added to the scenario's; none by default (bitwise the run
        without faults).
    fault_aware : tell the controller of each fault at its time (its ``on_fault``).

    Returns
    -------
    RunResult
        ``metrics`` from :func:`odyssey_sim.closed_loop.metrics.compute_metrics` with the
        controller's name and its ``cycle_s``, scored on the controller's held DOFs.

    Raises
    ------
    InputError
        Bad scenario, duration, seed, timestep, ``log_every``, a bool option that is not a
        bool, too many steps, a controller update period that is not a positive number >=
        ``timestep``, or a controller whose commands do not fit the vehicle.
    UserCodeError
        The controller's ``reset``/``update`` raised (or called ``sys.exit``), returned
        something that is not a well-formed :class:`PlantCommand`, or a non-finite command.
    """
    if scenario is None:
        raise InputError("scenario must be a Scenario or a scenario name, got None", "scenario")
    options = RunOptions(
        scenario=scenario,
        vehicle=vehicle,
        params=params,
        duration=duration,
        seed=seed,
        timestep=timestep,
        thrust_lag=thrust_lag,
        log_every=log_every,
        spin_up=spin_up,
        estimator=estimator,
        compiled=compiled,
        integrator=integrator,
        observe_every=observe_every,
        record_hz=record_hz,
        faults=faults,
        fault_aware=fault_aware,
    )
    return run(controller, options, observer=observer)


def run(
    controller: Controller,
    options: RunOptions,
    *,
    observer: Callable[[Trajectory], None] | None = None,
) -> RunResult:
    """Build (:func:`~odyssey_sim.closed_loop.build.build_run`), run and score one closed loop
    (:func:`run_closed_loop` describes the options, the observer and the result)."""
    if not isinstance(controller, Controller):
        raise InputError(
            f"controller must be a odyssey_sim.interfaces.Controller, got {controller!r}",
            "controller",
        )
    if observer is not None and not callable(observer):
        raise InputError(f"observer must be callable, got {observer!r}", "observer")
    built = build_run(controller, options, fast=observer is None, start_loop=False)
    options = built.options
    loop, sim, plant, held = built.loop, built.sim, built.vehicle, built.held
    dt, n_steps = sim.dt, built.n_steps
    # ---- observer hook (live streaming): the same run, stepped in observe_every blocks ----
    every = n_steps if observer is None else max(1, round(options.observe_every / dt))
    block_meta = {"vehicle": plant.name, "held_dofs": list(held)}
    sent = 0  # log rows already passed to the observer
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
        "scenario": built.scenario.describe(),
        "seed": int(options.seed),
        "estimator": options.estimator,
        "timestep_s": dt,
        "thrust_lag": bool(options.thrust_lag),
        "log_every": options.log_every,
        "record_hz": "every row" if options.record_hz is None else options.record_hz,
        "duration_s": built.duration,
        "update_period_s": loop.period,
        "diverged": diverged,
        "held_dofs": list(held),
    }
    if built.faults:
        traj.meta["faults"] = [f.describe() for f in built.faults]
        traj.meta["fault_aware"] = bool(options.fault_aware)
    metrics = compute_metrics(
        traj, controller.name, controller.cycle_s, diverged=diverged, held=held
    )
    log_every = options.log_every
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
        initial_qpos=loop.log.qpos[0].copy(),
        initial_qvel=loop.log.qvel[0].copy(),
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
    block.act = log.act[sent:rows]
    block.every, block.rows, block.pending = log.every, rows - sent, 0
    commands = loop.commands or [(0, PlantCommand(), 0.0)]
    starts = [c[0] for c in commands]
    first = max(int(np.searchsorted(starts, sent, side="right")) - 1, 0)  # in force at row sent
    rebased = [(max(r - sent, 0), c, tc) for r, c, tc in commands[first:] if r < rows]
    before = None if sent == 0 else (log.qpos[sent - 1], log.qvel[sent - 1], log.act[sent - 1])
    traj = _trajectory(loop.sim, block, rebased, before=before)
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


def _control_forces(
    sim: Simulator,
    qpos: np.ndarray,
    qvel: np.ndarray,
    act: np.ndarray,
    before: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per log row, what the control fins and propellers applied during the step that ended
    there: ``(activations (rows, c), force along each one's axis (rows, c), force vector
    (rows, c, 3) Fossen body frame)`` (module docstring). The plant computed them from the
    state at the step's start: the previous row of the full-rate log (``before`` for row 0 of a
    block that starts later in the run; row 0 of a run uses its own state, which is also the
    state at the start of the first step)."""
    model, controls = sim.model, sim.vehicle.controls
    rows = qpos.shape[0]
    if not controls or rows == 0:
        return np.zeros((rows, 0)), np.zeros((rows, 0)), np.zeros((rows, 0, 3))
    first = (qpos[0], qvel[0], act[0]) if before is None else before
    q0, v0, a0 = (
        np.concatenate((row[None, :], arr[:-1]))
        for row, arr in zip(first, (qpos, qvel, act), strict=True)
    )
    adr = [int(model.actuator_actadr[model.actuator(a.name).id]) for a in controls]
    along, vector = sim.hydro.control_forces(hull_rotations(q0), v0, a0)
    return a0[:, adr], along, vector @ FLIP


def _trajectory(
    sim: Simulator,
    log: StepLog,
    commands: list[tuple[int, PlantCommand, float]],
    wrench: np.ndarray | None = None,
    *,
    before: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> Trajectory:
    """The logged run as a :class:`Trajectory`; ``wrench`` (rows, 6): the ideal wrench in
    force per row when the commands were not recorded one by one (the compiled fast path);
    ``before``: the full-rate log's ``(qpos, qvel, act)`` row before ``log``'s first (a block
    of rows later in the run, :func:`_control_forces`)."""
    vehicle, model = sim.vehicle, sim.model
    rows = log.rows
    t, qpos, qvel, force = log.t[:rows], log.qpos[:rows], log.qvel[:rows], log.force[:rows]
    control_actual, control_force, control_vector = _control_forces(
        sim, qpos, qvel, log.act[:rows], before
    )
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
    if vehicle.controls:
        applied = applied + control_vector.sum(axis=1)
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
        control_names=tuple(a.name for a in vehicle.controls),
        control_actual=control_actual,
        control_force=control_force,
        control_force_vector=control_vector,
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
