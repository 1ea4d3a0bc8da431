"""One way to build a run: :class:`RunOptions` and :func:`build_run`.

Every closed loop of the project — ``odyssey-sim run`` (:func:`~odyssey_sim.closed_loop.runner.
run_closed_loop`), the live viewer (:mod:`odyssey_sim.viewer.live`), the Gymnasium environment
(:mod:`odyssey_sim.envs.hover`) and the noise study (:mod:`odyssey_sim.studies.noise`) — is
built here, so the four cannot drift apart: the same options give the same simulator, the same
start state bit for bit, the same noise stream, estimator and compiled fast path.

What :func:`build_run` assembles
--------------------------------
1. The plant vehicle: ``options.vehicle``, or the controller's rebuilt from ``options.params``,
   or the controller's own, or (no controller) :data:`~odyssey_sim.vehicles.catalog.
   DEFAULT_VEHICLE`.
2. The scenario: ``options.scenario``, or the plant vehicle's ``default_scenario`` (``default``
   for odyssey4, ``surface-dp`` for csad), as ``odyssey-sim run`` picks it.
3. The :class:`~odyssey_sim.plant.simulator.Simulator` (timestep ``dt`` s, thrust lag,
   integrator, the scenario's current and rotating disturbance (:meth:`Scenario.rotating_force`
   on the plant vehicle), the ideal-wrench actuators when the controller uses
   them, the compiled step loop when ``options.compiled``).
4. The run length ``N = max(1, round(T / dt))`` physics steps, ``T`` the duration (s).
5. The start state (:func:`start_state`): the scenario's 6-DOF pose ``eta0`` and body velocity
   ``nu0`` when it has one, else its paper state ``x0 = [X, Z, theta, Xdot, Zdot, thetadot]``;
   the unit angles ``alpha0`` (the scenario's forced angle, else the controller's
   ``steady_unit_angles``, rad) and rates (the controller's ``steady_unit_rates`` in rad/s,
   or rest with ``spin_up`` or without a controller).
6. The measurement noise (the scenario's ``noise_std``, seeded by ``seed``), the estimator
   (``truth`` or ``kalman``, seeded by ``seed``), the full-rate :class:`StepLog` and
   the :class:`~odyssey_sim.closed_loop.runner.ClosedLoop` schedule.
7. The compiled linear-feedback fast path, when the plant is compiled and the controller's law
   is a :class:`~odyssey_sim.interfaces.LinearFeedback` evaluated every physics step with no
   noise, estimator, observer, per-call hook or actuator fault (the same commands bit for bit).
8. The actuator faults (:mod:`odyssey_sim.closed_loop.faults`): the scenario's and
   ``options.faults``, applied by the loop to every command from their times; with
   ``options.fault_aware`` the controller is told of each (its ``on_fault``).

Every option is validated once, in :class:`RunOptions`; a bad one raises
:class:`~odyssey_sim.errors.InputError` whose message starts with the option's name and uses the
wording of :mod:`odyssey_sim.validation` (``spin_up must be True or False, got 'false'``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from odyssey_sim.closed_loop.estimation import ESTIMATORS, make_estimator
from odyssey_sim.closed_loop.faults import Fault, FaultSchedule, check_faults, faults_option
from odyssey_sim.closed_loop.scenarios import Scenario, get_scenario
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller
from odyssey_sim.plant import compiled_step
from odyssey_sim.plant.compiled_step import FeedbackRun
from odyssey_sim.plant.mjcf import IDEAL_ACTUATORS
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP, INTEGRATORS, Simulator, StepLog
from odyssey_sim.validation import boolean, choice, integer, real_number
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle, rebuild
from odyssey_sim.vehicles.spec import VehicleSpec

if TYPE_CHECKING:
    from odyssey_sim.closed_loop.runner import ClosedLoop

__all__ = [
    "BuiltRun",
    "DEFAULT_RECORD_HZ",
    "MAX_STEPS",
    "OBSERVE_EVERY_S",
    "RunOptions",
    "StartState",
    "build_run",
    "start_state",
]

#: Most physics steps in one logged run: every step is logged for the metrics (~30 floats a
#: row, 2e6 rows = 0.5 GB), e.g. 4000 s at the 2 ms step.
MAX_STEPS = 2_000_000
#: Default simulated time (s) between calls of a run's observer (live streaming).
OBSERVE_EVERY_S = 0.25
#: Default recording rate (Hz) of the smooth signals and 3-D poses
#: (= :data:`odyssey_sim.io.recording.series.DEFAULT_MAX_RATE_HZ`, kept equal by a test; written
#: here so that building a run imports no Rerun). ``None`` records every logged row.
DEFAULT_RECORD_HZ = 50.0
#: Longest run (s) an option may ask for (the step limit :data:`MAX_STEPS` bites first for a
#: logged run; an unlogged viewer run may be that long).
MAX_DURATION_S = 1e9
#: Highest recording rate (Hz) accepted: above the 1 MHz of a 1 us physics step it means nothing.
MAX_RECORD_HZ = 1e6


def _scenario(value: object) -> Scenario | None:
    if value is None or isinstance(value, Scenario):
        return value
    if isinstance(value, str):
        return get_scenario(value)
    raise InputError(f"scenario must be a Scenario or a scenario name, got {value!r}", "scenario")


def _vehicle(value: object) -> VehicleSpec | None:
    return None if value is None else get_vehicle(value)  # type: ignore[arg-type]


def _duration(value: object) -> float | None:
    if value is None:
        return None
    return real_number(value, "duration", low=0.0, low_open=True, high=MAX_DURATION_S)


def _compiled(value: object) -> bool:
    """``None`` -> the compiled plant whenever numba is importable; a bool is checked."""
    if value is None:
        return compiled_step.AVAILABLE
    if not isinstance(value, bool):
        raise InputError(f"compiled must be True, False or None, got {value!r}", "compiled")
    if value and not compiled_step.AVAILABLE:
        raise InputError("compiled: the compiled plant needs numba (pip install numba)", "compiled")
    return value


def _record_hz(value: object) -> float | None:
    if value is None:
        return None
    return real_number(value, "record_hz", low=0.0, low_open=True, high=MAX_RECORD_HZ)


def _opt(default: Any, help: str, check: Callable[[Any, str], Any]) -> Any:
    """A :class:`RunOptions` field: its default, its help and the check that validates it
    (``check(value, name) -> stored value``, raising :class:`InputError`)."""
    return field(default=default, metadata={"help": help, "check": check})


@dataclass(frozen=True)
class RunOptions:
    """Everything that sets up a closed-loop run except the controller (module docstring).

    Each field validates itself on construction (also through :func:`dataclasses.replace`) with
    the check in its metadata; the stored value is the checked one (a scenario name becomes
    its :class:`Scenario`, a vehicle name its :class:`VehicleSpec`, ``compiled=None`` the
    resolved choice). Fields and units: see each field's ``metadata["help"]``.
    """

    scenario: Scenario | str | None = _opt(
        None, "the scenario or its name; None: the plant vehicle's default scenario",
        lambda v, n: _scenario(v),
    )  # fmt: skip
    vehicle: VehicleSpec | str | None = _opt(
        None, "the plant (default: the controller's vehicle)", lambda v, n: _vehicle(v)
    )
    params: object = _opt(
        None, "instead of vehicle: the controller's vehicle rebuilt from these parameters",
        lambda v, n: v,
    )  # fmt: skip
    duration: float | None = _opt(
        None, "run length (s, > 0); None: the scenario's", lambda v, n: _duration(v)
    )
    seed: int = _opt(
        0, "seed of the sensor noise and the estimator (integer >= 0)",
        lambda v, n: integer(v, n, low=0),
    )  # fmt: skip
    timestep: float = _opt(
        DEFAULT_TIMESTEP, "physics step (s)", lambda v, n: real_number(v, n, low=1e-6, high=1.0)
    )
    thrust_lag: bool = _opt(True, "the plant's first-order thrust lag on/off", boolean)
    log_every: int = _opt(
        1, "keep one row every this many physics steps in the returned trajectory (>= 1)",
        lambda v, n: integer(v, n, low=1),
    )  # fmt: skip
    spin_up: bool = _opt(
        False, "start the units at rest instead of at the controller's steady rates", boolean
    )
    estimator: str = _opt(
        "truth", "what the controller sees: truth or kalman",
        lambda v, n: choice(v, n, tuple(ESTIMATORS)),
    )  # fmt: skip
    compiled: bool | None = _opt(
        None, "step the plant through the numba-compiled loop (None: whenever numba is there)",
        lambda v, n: _compiled(v),
    )  # fmt: skip
    integrator: str = _opt(
        "euler", "the MuJoCo integrator: euler or implicitfast",
        lambda v, n: choice(v, n, tuple(INTEGRATORS)),
    )  # fmt: skip
    observe_every: float = _opt(
        OBSERVE_EVERY_S, "simulated seconds between a run observer's calls (> 0)",
        lambda v, n: real_number(v, n, low=0.0, low_open=True),
    )  # fmt: skip
    record_hz: float | None = _opt(
        DEFAULT_RECORD_HZ,
        "highest recorded rate (Hz) of the smooth signals and 3-D poses; None: every logged row",
        lambda v, n: _record_hz(v),
    )
    faults: tuple[Fault, ...] = _opt(
        (), "actuator faults added to the scenario's (Fault objects or NAME:KIND@T strings)",
        faults_option,
    )  # fmt: skip
    fault_aware: bool = _opt(
        False, "tell the controller of each fault at its time (its on_fault method)", boolean
    )

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, f.metadata["check"](getattr(self, f.name), f.name))
        if self.vehicle is not None and self.params is not None:
            raise InputError("vehicle: give the plant as vehicle or as params, not both", "vehicle")

    def replace(self, **changes: Any) -> RunOptions:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


# ---- the start state ------------------------------------------------------------------------
@dataclass(frozen=True)
class StartState:
    """Where a run starts (what :meth:`Simulator.reset` takes).

    ``state``: the paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` (m, rad, m/s, rad/s) of a
    vertical-plane start, else ``None`` and ``pose`` = ``eta0 = [X, Y, Z, phi, theta, psi]``
    (m, rad) with ``velocity`` = ``nu0 = [u, v, w, p, q, r]`` (m/s, rad/s; ``None``: rest).
    ``unit_angles``: one angle (rad) for every unit or a mapping by unit name (left out: 0);
    ``unit_rates``: rate relative to the hull (rad/s) by unit name (left out: 0).
    """

    state: tuple[float, ...] | None
    pose: tuple[float, ...] | None
    velocity: tuple[float, ...] | None
    unit_angles: float | Mapping[str, float]
    unit_rates: Mapping[str, float]

    def apply(self, sim: Simulator) -> None:
        """Reset ``sim`` to this start (``mj_forward`` included)."""
        if self.pose is None:
            sim.reset(np.array(self.state, dtype=float), self.unit_angles, self.unit_rates)
        else:
            sim.reset(
                None, self.unit_angles, self.unit_rates, pose=self.pose, velocity=self.velocity
            )


def start_state(
    scenario: Scenario, controller: Controller | None, spin_up: bool = False
) -> StartState:
    """The start of ``scenario`` for ``controller`` (module docstring, item 5)."""
    steady_angles = {} if controller is None else getattr(controller, "steady_unit_angles", {})
    steady_rates = {} if controller is None else getattr(controller, "steady_unit_rates", {})
    rates = {} if spin_up else dict(steady_rates)
    angles = scenario.unit_angles(steady_angles)
    if scenario.initial_pose is None:
        return StartState(tuple(scenario.initial_state), None, None, angles, rates)
    return StartState(None, scenario.initial_pose, scenario.initial_velocity, angles, rates)


# ---- the builder ----------------------------------------------------------------------------
def _plant_vehicle(controller: Controller | None, options: RunOptions) -> VehicleSpec:
    if options.vehicle is not None:
        return options.vehicle  # type: ignore[return-value]
    base = get_vehicle(DEFAULT_VEHICLE) if controller is None else controller.vehicle
    if options.params is not None:
        return rebuild(base, options.params)
    return base


@dataclass
class BuiltRun:
    """A closed loop ready to step (what :func:`build_run` returns).

    ``loop`` is started (:meth:`ClosedLoop.start`: the controller reset on the first
    measurement) when ``start_loop`` was true; :meth:`restart` builds a fresh loop on the same
    simulator (a new episode: new noise seed, optionally another start).
    """

    options: RunOptions
    controller: Controller | None
    scenario: Scenario
    vehicle: VehicleSpec
    sim: Simulator
    duration: float
    n_steps: int
    held: tuple[str, ...]
    start: StartState
    loop: ClosedLoop | None = None
    log: bool = True
    fast: bool = True
    on_command: Callable[[ClosedLoop], None] | None = None
    #: The run's actuator faults (the scenario's, then the options'), checked on the plant.
    faults: tuple[Fault, ...] = ()

    @property
    def dt(self) -> float:
        """The physics step (s)."""
        return self.sim.dt

    def restart(self, seed: int | None = None, start: StartState | None = None) -> ClosedLoop:
        """A fresh :class:`ClosedLoop` on this run's simulator, the plant reset to ``start``
        (default: the run's start state), noise and estimator seeded by ``seed`` (default
        ``options.seed``). Returns the loop (not yet started)."""
        from odyssey_sim.closed_loop.runner import ClosedLoop  # the runner imports this module

        seed = self.options.seed if seed is None else integer(seed, "seed", low=0)
        sc, sim, ctrl = self.scenario, self.sim, self.controller
        noise = sc.noise_generator(seed) if sc.has_noise else None
        log = StepLog(sim.model, self.n_steps + 2, 1) if self.log else None
        loop = ClosedLoop(sim, ctrl, noise=noise, log=log)  # validates the update period
        loop.on_command = self.on_command
        if self.faults:
            loop.faults = FaultSchedule(self.faults, sim.vehicle, sim.dt)
            loop.tell_faults = self.options.fault_aware
        if ctrl is not None and self.options.estimator != "truth":
            loop.estimator = make_estimator(
                self.options.estimator,
                ctrl,
                sim.model,
                loop.period,
                seed=seed,
                thrust_lag=self.options.thrust_lag,
            )
        (self.start if start is None else start).apply(sim)
        feedback = ctrl.linear_feedback() if ctrl is not None and self.options.compiled else None
        if (
            self.fast
            and feedback is not None
            and noise is None
            and loop.estimator is None
            and self.on_command is None
            and not self.faults
            and loop.period == sim.dt
        ):
            ids = [sim.model.actuator(IDEAL_ACTUATORS[a]).id for a in feedback.axes]
            loop.fast = FeedbackRun(np.array(feedback.K), feedback.limit, ids, self.n_steps + 2)
            loop.fast_axes = tuple(feedback.axes)
        self.loop = loop
        return loop


def _check_run_faults(
    faults: tuple[Fault, ...],
    plant: VehicleSpec,
    controller: Controller | None,
    options: RunOptions,
) -> None:
    """InputError for faults the run cannot have: an actuator the plant lacks, a controller
    that commands the ideal wrench (no thruster of it can fail), ``fault_aware`` for a
    controller that cannot be told (no ``on_fault``)."""
    if not faults:
        return
    check_faults(faults, plant, "faults")
    if controller is not None and controller.uses_ideal_wrench:
        raise InputError(
            f"faults: controller {controller.name!r} commands the ideal body wrench, not the "
            "thrusters or units that fail",
            "faults",
        )
    if options.fault_aware and controller is not None and not hasattr(controller, "on_fault"):
        raise InputError(
            f"fault_aware: controller {controller.name!r} cannot be told of a fault (it has no "
            "on_fault method)",
            "fault_aware",
        )


def build_run(
    controller: Controller | None,
    options: RunOptions | None = None,
    *,
    ideal_wrench: bool | None = None,
    log: bool = True,
    fast: bool = True,
    start_loop: bool = True,
    on_command: Callable[[ClosedLoop], None] | None = None,
) -> BuiltRun:
    """Build the closed loop of ``controller`` (``None``: commands come from outside, e.g. an
    agent) with ``options`` (module docstring).

    Parameters
    ----------
    controller : any :class:`~odyssey_sim.interfaces.Controller`, or ``None``.
    options : the run's :class:`RunOptions` (default ``RunOptions()``).
    ideal_wrench : build the plant with the ideal body-wrench actuators (default: when the
        controller uses them).
    log : log every physics step (the runner and the environment score the log); a run
        without a log has no step limit (the viewer).
    fast : allow the compiled linear-feedback fast path (the runner forbids it with an
        observer, which needs every command in Python).
    start_loop : start the loop (reset the controller on its first measurement).
    on_command : called as ``on_command(loop)`` after every controller command is applied
        (e.g. the noise study's disturbance, drawn per controller call); forbids the fast path.

    Raises
    ------
    InputError
        Bad options (see :class:`RunOptions`), a controller that is not a ``Controller``, a run
        of more than :data:`MAX_STEPS` logged physics steps, a controller update period that is
        not a positive number >= the timestep.
    """
    if options is None:
        options = RunOptions()
    if not isinstance(options, RunOptions):
        raise InputError(f"options must be a RunOptions, got {options!r}", "options")
    if controller is not None and not isinstance(controller, Controller):
        raise InputError(
            f"controller must be a odyssey_sim.interfaces.Controller, got {controller!r}",
            "controller",
        )
    log, fast = boolean(log, "log"), boolean(fast, "fast")
    start_loop = boolean(start_loop, "start_loop")
    if on_command is not None and not callable(on_command):
        raise InputError(f"on_command must be callable, got {on_command!r}", "on_command")
    plant = _plant_vehicle(controller, options)
    scenario = options.scenario or get_scenario(plant.default_scenario)
    if ideal_wrench is None:
        ideal_wrench = controller is not None and controller.uses_ideal_wrench
    total = scenario.duration_s if options.duration is None else options.duration
    sim = Simulator(
        plant,
        compiled=options.compiled,
        integrator=options.integrator,
        timestep=options.timestep,
        thrust_lag=options.thrust_lag,
        current=scenario.current,
        disturbance=scenario.rotating_force(plant),
        ideal_wrench=boolean(ideal_wrench, "ideal_wrench"),
    )
    dt = sim.dt
    n_steps = max(1, int(round(total / dt)))
    if log and n_steps > MAX_STEPS:
        raise InputError(
            f"duration: a {total:g} s run at a {dt:g} s physics step is {n_steps:.3g} steps; "
            f"the limit is {MAX_STEPS:.0e} (choose a larger timestep or a shorter duration)",
            "duration",
        )
    # the DOFs scored are the controller's (a 6-DOF design on odyssey4 holds all six; the
    # paper's designs the vehicle's X, Z, theta)
    held = tuple(getattr(controller, "held_dofs", plant.held_dofs))
    faults = scenario.faults + options.faults
    _check_run_faults(faults, plant, controller, options)
    built = BuiltRun(
        options=options,
        controller=controller,
        scenario=scenario,
        vehicle=plant,
        sim=sim,
        duration=total,
        n_steps=n_steps,
        held=held,
        start=start_state(scenario, controller, options.spin_up),
        log=log,
        fast=fast,
        on_command=on_command,
        faults=faults,
    )
    loop = built.restart()
    if start_loop:
        loop.start()
    return built
