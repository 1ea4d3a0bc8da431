"""A vehicle's plant: MuJoCo rigid-body dynamics + our hydrodynamics, one step at a time.

The simulator knows a vehicle only through its description
(:class:`~odyssey_sim.vehicles.spec.VehicleSpec`): the model is generated from it and every
actuator is found by name. Step (docs/design.md, exact added-mass route)::

    drive rate commands -> mj_step1 -> mj_fwdActuation -> Hydrodynamics.apply -> mj_step2

MuJoCo's semi-implicit Euler integrator is used: the split step supports it and it uses the
``qfrc_applied`` written in the same step (RK4 cannot be split this way). It is first order:
with the gyroscopic and Munk terms explicit, a tumbling vehicle with damping off gains energy
roughly in proportion to the step. The slew limit is enforced on the drive's rate command; the
actual relative rate can exceed it by the servo's finite stiffness while the hull reacts. The
measured energy drift, slew excess and timestep convergence are in ``docs/findings.md`` §2.

Physics step
------------
``DEFAULT_TIMESTEP = 2 ms``, justified by the timestep-convergence test
(``tests/test_sim.py::test_timestep_convergence``; numbers in ``docs/findings.md`` §2).
The fastest dynamics are the assembly's velocity servo (time constant
``I_axial / kv`` = 10 ms, explicit Euler stable for ``dt < 2 tau``) and the 68 ms thrust lag,
which ``filterexact`` integrates exactly.

State in the paper's coordinates: :mod:`odyssey_sim.conventions`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from pathlib import Path

import mujoco
import numpy as np

from odyssey_sim.conventions import FLIP, pitch_quat_mj, quat_to_rotation
from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.interfaces import LinearFeedback, Measurement, PlantCommand
from odyssey_sim.plant import compiled_step
from odyssey_sim.plant.compiled_step import CompiledStepper
from odyssey_sim.plant.drive import Drive
from odyssey_sim.plant.hydrodynamics import Hydrodynamics, HydroSwitches, RotatingForce
from odyssey_sim.plant.mjcf import IDEAL_ACTUATORS, build_mjcf, drive_name
from odyssey_sim.plant.state import paper_state, pose_and_rate
from odyssey_sim.validation import real_number
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.vehicles.spec import VehicleSpec

DEFAULT_TIMESTEP = 0.002  # s, see module docstring
#: MuJoCo integrators the split step supports (RK4 cannot be split: module docstring).
INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}

_LOG = logging.getLogger("odyssey_sim.mujoco")


def _mujoco_warning(message: str) -> None:
    """MuJoCo's warnings go to :mod:`logging` (debug level): the default handler would append
    them to ``MUJOCO_LOG.TXT`` in the working folder and print them. Divergence is detected
    from ``data.warning`` and raised as :class:`DivergenceError`, whose message names it."""
    _LOG.debug("MuJoCo: %s", message)


mujoco.set_mju_user_warning(_mujoco_warning)

_BAD_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)


def load_model(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    *,
    timestep: float = DEFAULT_TIMESTEP,
    thrust_lag: bool = True,
    ideal_wrench: bool = False,
    mjcf_path: str | Path | None = None,
) -> mujoco.MjModel:
    """Compile ``vehicle``'s model: generated from its description, or read from ``mjcf_path``.

    A model read from a file must have the description's actuators and mass (the
    hydrodynamics use the description): a mismatch raises :class:`InputError`.
    """
    spec = get_vehicle(vehicle)
    timestep = real_number(timestep, "timestep", low=1e-6, high=1.0)
    if mjcf_path is None:
        xml = build_mjcf(spec, timestep=timestep, thrust_lag=thrust_lag, ideal_wrench=ideal_wrench)
        return mujoco.MjModel.from_xml_string(xml)
    path = Path(mjcf_path)
    if not path.is_file():
        raise InputError(f"MJCF file not found or not a file: {path}")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # MuJoCo raises ValueError with its parser message
        raise InputError(f"cannot load MJCF {path}: {exc}") from exc
    model.opt.timestep = timestep
    _check_model_matches(model, spec, path, ideal_wrench)
    return model


def _check_model_matches(
    model: mujoco.MjModel, spec: VehicleSpec, path: Path, ideal_wrench: bool
) -> None:
    names = [t.name for t in spec.all_thrusters] + [drive_name(u) for u in spec.azimuth_units]
    names += [a.name for a in spec.controls]
    if ideal_wrench:
        names += list(IDEAL_ACTUATORS)
    for kind, objs in (
        ("body", ["hull", *(u.name for u in spec.azimuth_units)]),
        ("actuator", names),
    ):
        for name in objs:
            try:
                getattr(model, kind)(name)
            except KeyError:
                raise InputError(f"MJCF {path} has no {kind} named {name!r}") from None
    mass = model.body_subtreemass[model.body("hull").id]
    if abs(mass - spec.hull.mass) > 1e-6 * spec.hull.mass:
        raise InputError(
            f"MJCF {path} has vehicle mass {mass:g} kg but {spec.name!r} has {spec.hull.mass:g} kg"
        )


class StepLog:
    """Preallocated rows of raw MuJoCo state, filled by :meth:`Simulator.step`.

    ``t`` (s), ``qpos``, ``qvel``, ``force`` (``actuator_force``) and ``act`` (the actuators'
    activations: lagged thrusts, fin angles, shaft speeds) have ``capacity`` rows; ``rows``
    are used. A row is recorded every ``every`` physics steps (``pending`` counts the
    steps since the last one, across calls).
    """

    def __init__(self, model: mujoco.MjModel, capacity: int, every: int = 1) -> None:
        self.t = np.empty(capacity)
        self.qpos = np.empty((capacity, model.nq))
        self.qvel = np.empty((capacity, model.nv))
        self.force = np.empty((capacity, model.nu))
        self.act = np.empty((capacity, model.na))
        self.every = int(every)
        self.rows = 0
        self.pending = 0

    def record(self, data: mujoco.MjData) -> None:
        """Append the current state as a row."""
        r = self.rows
        self.t[r] = data.time
        self.qpos[r] = data.qpos
        self.qvel[r] = data.qvel
        self.force[r] = data.actuator_force
        self.act[r] = data.act
        self.rows = r + 1
        self.pending = 0

    def drop_after_reset(self, first_row: int) -> None:
        """Forget the rows from ``first_row`` on that follow the first time time fails to
        increase (MuJoCo resets the data, time included, when it detects a bad state)."""
        start = max(first_row - 1, 0)
        t = self.t[start : self.rows]
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            self.rows = start + int(back[0]) + 1


class _Unit:
    """Indices and drive of one azimuth unit in the compiled model."""

    __slots__ = ("name", "qpos", "dof", "drive_id", "thruster_ids", "drive")

    def __init__(self, model: mujoco.MjModel, unit) -> None:
        joint = model.joint(unit.name)
        self.name = unit.name
        self.qpos = int(joint.qposadr[0])
        self.dof = int(joint.dofadr[0])
        self.drive_id = model.actuator(drive_name(unit)).id
        self.thruster_ids = tuple(model.actuator(t.name).id for t in unit.thrusters)
        self.drive = Drive(unit.servo_kp, unit.rate_limit)


class Simulator:
    """A vehicle stepped in MuJoCo with hydrodynamics applied every step.

    Parameters
    ----------
    vehicle : a :class:`~odyssey_sim.vehicles.spec.VehicleSpec` or a registered name.
    timestep : physics step (s).
    thrust_lag : first-order thruster force lag on/off.
    current : steady current in the paper's inertial frame, ``(X, Z)`` or ``(X, Y, Z)`` (m/s).
    hydro : which hydrodynamic terms are on (all by default).
    disturbance : a :class:`~odyssey_sim.plant.hydrodynamics.RotatingForce` (a world-frame force
        at the CG turning in a plane; None: none), applied by both step implementations.
    ideal_wrench : add the ideal body-wrench actuators (for the direct-LQR idealisation).
    mjcf_path : optional MJCF file instead of the generated model.
    integrator : ``"euler"`` (default, semi-implicit Euler) or ``"implicitfast"`` (MuJoCo's
        implicit-in-velocity update of the actuator and passive damping: the assembly's
        velocity servo, the stiffest term, becomes unconditionally stable, so 10-20 ms steps
        stay stable; the split hydrodynamic step works with either). Convergence of both:
        ``benchmarks/bench_timestep.py``.
    compiled : run :meth:`step`'s loop compiled (:mod:`odyssey_sim.plant.compiled_step`: the
        same trajectory bit for bit as the NumPy reference, ~10x faster; ~5 ms to load from its
        cache, ~3 s to compile the first time). ``None`` (default): whenever numba is installed
        (:data:`~odyssey_sim.plant.compiled_step.AVAILABLE`). When the loop can be neither
        loaded nor compiled the simulator steps with the NumPy reference (one warning line).
    """

    def __init__(
        self,
        vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
        *,
        timestep: float = DEFAULT_TIMESTEP,
        thrust_lag: bool = True,
        current: tuple[float, ...] = (0.0, 0.0),
        hydro: HydroSwitches | None = None,
        disturbance: RotatingForce | None = None,
        ideal_wrench: bool = False,
        mjcf_path: str | Path | None = None,
        compiled: bool | None = None,
        integrator: str = "euler",
    ) -> None:
        self.vehicle = get_vehicle(vehicle)
        self.model = load_model(
            self.vehicle,
            timestep=timestep,
            thrust_lag=thrust_lag,
            ideal_wrench=ideal_wrench,
            mjcf_path=mjcf_path,
        )
        if integrator not in INTEGRATORS:
            raise InputError(
                f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}",
                "integrator",
            )
        self.model.opt.integrator = INTEGRATORS[integrator]
        self.data = mujoco.MjData(self.model)
        self._warning_stats = [self.data.warning[w] for w in _BAD_WARNINGS]
        current3 = _current3(current)
        if disturbance is not None and not isinstance(disturbance, RotatingForce):
            raise InputError(
                f"disturbance must be a RotatingForce, got {disturbance!r}", "disturbance"
            )
        self.hydro = Hydrodynamics(
            self.model,
            self.vehicle.hull,
            current3,
            hydro or HydroSwitches(),
            disturbance,
            control_fins=self.vehicle.control_fins,
            propellers=self.vehicle.propellers,
        )
        self.dt = float(self.model.opt.timestep)
        self.units = tuple(_Unit(self.model, u) for u in self.vehicle.azimuth_units)
        self._unit_by_name = {u.name: u for u in self.units}
        self._fixed = {t.name: self.model.actuator(t.name).id for t in self.vehicle.fixed_thrusters}
        #: actuator id of every thruster by name (all_thrusters order)
        self._thruster_ids = {
            t.name: self.model.actuator(t.name).id for t in self.vehicle.all_thrusters
        }
        #: actuator id of every control fin and propeller by name (VehicleSpec.controls)
        self._controls = {a.name: self.model.actuator(a.name).id for a in self.vehicle.controls}
        self.has_ideal_wrench = bool(ideal_wrench)
        self._ideal = (
            tuple(self.model.actuator(n).id for n in IDEAL_ACTUATORS) if ideal_wrench else ()
        )
        if compiled is None:
            compiled = compiled_step.AVAILABLE
        elif not isinstance(compiled, bool):
            raise InputError(f"compiled must be True, False or None, got {compiled!r}", "compiled")
        self._compiled: CompiledStepper | None = None
        if compiled:
            try:
                self._compiled = CompiledStepper(self)
            except compiled_step.KernelUnavailable as exc:
                compiled_step.note_fallback(exc)
        self.reset()

    # ---- state ----------------------------------------------------------------------------
    def reset(
        self,
        state: np.ndarray | None = None,
        assembly_angle: float | Mapping[str, float] = 0.0,
        assembly_rate: float | Mapping[str, float] = 0.0,
        *,
        pose: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
    ) -> None:
        """Put the vehicle at paper state ``state`` (pure surge/heave/pitch; zeros = hover).

        ``assembly_angle`` / ``assembly_rate``: every unit's angle (rad) and rate (rad/s), one
        number for all units or a mapping by unit name (units left out start at 0).

        ``pose`` / ``velocity`` (6-DOF, instead of ``state``): the Fossen pose
        ``eta = [X, Y, Z, phi, theta, psi]`` (m, rad; ZYX Euler angles, Fossen eq. 2.18) and
        body velocity ``nu = [u, v, w, p, q, r]`` (m/s, rad/s); either may be left out (zero).
        """
        # ---- 6-DOF pose/velocity ----
        six_dof = pose is not None or velocity is not None
        if six_dof:
            if state is not None:
                raise InputError("give the initial state as state or as pose/velocity, not both")
            eta = _six(pose, "initial pose")
            nu = _six(velocity, "initial velocity")
        else:
            x = np.zeros(6) if state is None else np.asarray(state, dtype=float)
            if x.shape != (6,) or not np.all(np.isfinite(x)):
                raise InputError(f"initial state must be 6 finite numbers, got {state!r}")
        angles = self._per_unit(assembly_angle, "initial assembly angle")
        rates = self._per_unit(assembly_rate, "initial assembly rate")
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        if six_dof:
            quat = euler_quat_mj(eta[3], eta[4], eta[5])
            d.qpos[0:3] = FLIP @ eta[:3]
            d.qpos[3:7] = quat
            d.qvel[0:3] = quat_to_rotation(quat) @ (FLIP @ nu[:3])  # world linear velocity
            d.qvel[3:6] = FLIP @ nu[3:]  # body angular velocity
        else:
            d.qpos[0:3] = [x[0], 0.0, -x[1]]
            d.qpos[3:7] = pitch_quat_mj(x[2])
            d.qvel[0:3] = [x[3], 0.0, -x[4]]
            d.qvel[3:6] = [0.0, -x[5], 0.0]
        # ---- end 6-DOF ----
        for unit in self.units:
            d.qpos[unit.qpos] = angles[unit.name]
            d.qvel[unit.dof] = rates[unit.name]
            unit.drive.reset()
        self.hydro.external_wrench[:] = 0.0
        mujoco.mj_forward(m, d)

    def _per_unit(self, value: float | Mapping[str, float], what: str) -> dict[str, float]:
        if isinstance(value, Mapping):
            unknown = sorted(set(value) - set(self._unit_by_name))
            if unknown:
                raise InputError(f"{what}: no azimuth unit named {unknown[0]!r}")
            out = {u.name: float(value.get(u.name, 0.0)) for u in self.units}
        else:
            out = {u.name: real_number(value, what) for u in self.units}
        if not all(map(math.isfinite, out.values())):
            raise InputError(f"{what} must be finite, got {value!r}")
        return out

    @property
    def time(self) -> float:
        return float(self.data.time)

    def rotation(self) -> np.ndarray:
        """Hull world-from-body rotation (MuJoCo frames), from the current ``qpos``.

        Not ``data.xmat``: after ``mj_step`` that still holds the pose *before* the last
        integration, one step behind ``qpos``.
        """
        return quat_to_rotation(self.data.qpos[3:7])

    def paper_state(self) -> np.ndarray:
        """``[X, Z, theta, Xdot, Zdot, thetadot]`` (:func:`odyssey_sim.plant.state.paper_state`)."""
        return paper_state(self.data.qpos, self.data.qvel)

    def body_velocity(self) -> np.ndarray:
        """Fossen body velocities ``[u, v, w, p, q, r]``."""
        d = self.data
        rot = self.rotation()
        v = FLIP @ (rot.T @ d.qvel[0:3])
        w = FLIP @ d.qvel[3:6]
        return np.concatenate((v, w))

    def unit_angles(self) -> dict[str, float]:
        """Accumulated angle of every azimuth unit (rad)."""
        qpos = self.data.qpos
        return {u.name: float(qpos[u.qpos]) for u in self.units}

    def unit_rates(self) -> dict[str, float]:
        """Every unit's rate relative to the hull (rad/s)."""
        qvel = self.data.qvel
        return {u.name: float(qvel[u.dof]) for u in self.units}

    @property
    def assembly_angle(self) -> float:
        """The first azimuth unit's angle (rad) — *the* assembly of a one-unit vehicle."""
        return float(self.data.qpos[self.units[0].qpos])

    @property
    def assembly_rate(self) -> float:
        """The first azimuth unit's rate (rad/s)."""
        return float(self.data.qvel[self.units[0].dof])

    def measurement(self) -> Measurement:
        """Noise-free measurement of the true state (one evaluation of the pose formulas: the
        paper state is the pose's X, Z, theta and their rates)."""
        pose, rate = pose_and_rate(self.data.qpos, self.data.qvel)
        return Measurement(
            t=self.time,
            state=np.concatenate((pose[[0, 2, 4]], rate[[0, 2, 4]])),
            unit_angles=self.unit_angles(),
            unit_rates=self.unit_rates(),
            pose=pose,
            pose_rate=rate,
        )

    def control_states(self) -> dict[str, float]:
        """The actual angle (rad) of every control fin and shaft speed (rpm) of every
        propeller by name (the actuators' activations)."""
        m, act = self.model, self.data.act
        return {n: float(act[m.actuator_actadr[i]]) for n, i in self._controls.items()}

    def thruster_forces(self) -> dict[str, float]:
        """Delivered (lagged, clipped) thrust of every thruster by name (N)."""
        f = self.data.actuator_force
        return {name: float(f[i]) for name, i in self._thruster_ids.items()}

    # ---- commands ---------------------------------------------------------------------------
    def apply_command(self, cmd: PlantCommand) -> None:
        """Hold ``cmd`` from now until the next command.

        Raises :class:`InputError` for a command naming an actuator the vehicle lacks (or an
        ideal wrench on a plant built without it) and :class:`DivergenceError` for a
        non-finite value (a controller that blew up).
        """
        ctrl = self.data.ctrl
        t = self.time
        units = cmd.units
        for unit in self.units:
            uc = units.get(unit.name)
            if uc is None:
                for i in unit.thruster_ids:
                    ctrl[i] = 0.0
                unit.drive.command(0.0, None, t)
                continue
            if len(uc.thrust) != len(unit.thruster_ids):
                raise InputError(
                    f"command for unit {unit.name!r} has {len(uc.thrust)} thrust values; the "
                    f"unit has {len(unit.thruster_ids)} thrusters"
                )
            if not (
                all(map(math.isfinite, uc.thrust))
                and math.isfinite(uc.rate)
                and (uc.angle is None or math.isfinite(uc.angle))
            ):
                raise DivergenceError(f"non-finite actuator command {cmd!r}", t)
            for i, f in zip(unit.thruster_ids, uc.thrust, strict=True):
                ctrl[i] = f
            unit.drive.command(uc.rate, uc.angle, t)
        if len(units) > len(self.units) or any(n not in self._unit_by_name for n in units):
            raise InputError(f"command names unknown azimuth units {sorted(units)}")
        for name, act in self._fixed.items():
            f = cmd.fixed.get(name, 0.0)
            if not math.isfinite(f):
                raise DivergenceError(f"non-finite actuator command {cmd!r}", t)
            ctrl[act] = f
        if any(n not in self._fixed for n in cmd.fixed):
            raise InputError(f"command names unknown fixed thrusters {sorted(cmd.fixed)}")
        for name, act in self._controls.items():
            value = cmd.controls.get(name, 0.0)
            if not math.isfinite(value):
                raise DivergenceError(f"non-finite actuator command {cmd!r}", t)
            ctrl[act] = value
        if any(n not in self._controls for n in cmd.controls):
            raise InputError(
                f"command names unknown control fins or propellers {sorted(cmd.controls)}"
            )
        wrench = cmd.ideal_wrench
        if wrench is not None:
            if not self.has_ideal_wrench:
                raise InputError("ideal_wrench command on a plant built without ideal actuators")
            if len(wrench) != 6 or not all(map(math.isfinite, wrench)):
                raise DivergenceError(f"non-finite or malformed ideal wrench {wrench!r}", t)
            for i, f in zip(self._ideal, wrench, strict=True):
                ctrl[i] = f
        elif self._ideal:
            for i in self._ideal:
                ctrl[i] = 0.0

    def set_body_wrench(
        self, force: tuple[float, float, float], moment: tuple[float, float, float] = (0, 0, 0)
    ) -> None:
        """Hold an external wrench at the CG, Fossen body frame (N, N m), e.g. a disturbance.

        It goes through the hydrodynamic solve, so the added-mass inertia resists it (MuJoCo's
        ``xfrc_applied`` would bypass that and must stay zero).
        """
        wrench = np.concatenate((FLIP @ np.asarray(force, float), FLIP @ np.asarray(moment, float)))
        if not np.all(np.isfinite(wrench)):
            raise InputError(f"body wrench must be finite, got {force!r}, {moment!r}")
        self.hydro.external_wrench[:] = wrench

    def assembly_reference(self, unit: str | None = None) -> float:
        """A unit's current angle reference (rad; the first unit's by default), NaN when
        rate-commanded."""
        u = self.units[0] if unit is None else self._unit_by_name[unit]
        return u.drive.reference(self.time)

    # ---- stepping -----------------------------------------------------------------------------
    def _drive_rates(self) -> None:
        """Write every unit's clipped rate command into ``ctrl``."""
        d = self.data
        t, qpos, ctrl = d.time, d.qpos, d.ctrl
        for u in self.units:
            ctrl[u.drive_id] = u.drive.rate(t, qpos[u.qpos])

    def step(self, nsteps: int = 1, log: StepLog | None = None) -> None:
        """Advance ``nsteps`` physics steps; raises :class:`DivergenceError` on blow-up.

        With ``log``, a row of raw state is recorded every ``log.every`` steps inside the loop
        (no Python call per step). If the run diverges, rows recorded after MuJoCo's automatic
        reset (time jumps back) are dropped, so the log ends at the last state before it.
        """
        if isinstance(nsteps, bool) or not isinstance(nsteps, (int, np.integer)) or nsteps < 0:
            raise InputError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        if self._compiled is not None:
            self._compiled.step(nsteps, log)
            return
        m, d = self.model, self.data
        drive_rates = self._drive_rates
        apply_hydro = self.hydro.apply
        step1, fwd_actuation, step2 = mujoco.mj_step1, mujoco.mj_fwdActuation, mujoco.mj_step2
        if log is None:
            for _ in range(nsteps):
                drive_rates()
                step1(m, d)
                fwd_actuation(m, d)
                apply_hydro(d)
                step2(m, d)
            self._check_divergence()
            return
        first_row = log.rows
        record, every = log.record, log.every
        for _ in range(nsteps):
            drive_rates()
            step1(m, d)
            fwd_actuation(m, d)
            apply_hydro(d)
            step2(m, d)
            log.pending += 1
            if log.pending == every:
                record(d)
        try:
            self._check_divergence()
        except DivergenceError:
            log.drop_after_reset(first_row)
            raise

    @property
    def compiled(self) -> bool:
        """Whether :meth:`step` runs the compiled loop (else the NumPy reference)."""
        return self._compiled is not None

    def step_compiled(self, nsteps: int, log: StepLog | None, feedback) -> int:
        """:meth:`step` with a linear state feedback evaluated before every step
        (:class:`~odyssey_sim.plant.compiled_step.FeedbackRun`), inside the compiled loop (or,
        on a simulator without it, by its reference :meth:`LinearFeedback.evaluate` in Python:
        the same commands bit for bit). Returns the steps done."""
        first_row = None if log is None else log.rows
        try:
            if self._compiled is not None:
                return self._compiled.step(nsteps, log, feedback)
            return self._step_feedback(nsteps, log, feedback)
        except DivergenceError:
            if log is not None:
                log.drop_after_reset(first_row)
            raise

    def _step_feedback(self, nsteps: int, log: StepLog | None, feedback) -> int:
        """:meth:`step_compiled` without the compiled loop: the reference, one step a call."""
        law = LinearFeedback(K=tuple(map(tuple, feedback.gain)), limit=feedback.limit, axes=())
        ctrl, ids = self.data.ctrl, feedback.ctrl.tolist()
        feedback.bad = False
        for done in range(nsteps):
            u = law.evaluate(self.paper_state())
            feedback.out[feedback.row] = u
            for i, v in zip(ids, u, strict=True):
                ctrl[i] = v
            if not all(map(math.isfinite, u)):
                feedback.bad = True  # a non-finite command ends the run before it is applied
                return done
            feedback.row += 1
            self.step(1, log)
        return nsteps

    def _check_divergence(self) -> None:
        """Raise on MuJoCo's bad-state warnings or a non-finite state.

        MuJoCo itself checks qpos, qvel and qacc every step (it warns and resets the data), so
        its warning counters catch a blow-up inside a multi-step call; the dot products are a
        cheap finiteness test of the final state (NaN and inf propagate into them).
        """
        d = self.data
        for w, stat in zip(_BAD_WARNINGS, self._warning_stats, strict=True):
            if stat.number > 0:
                raise DivergenceError(
                    f"MuJoCo reported {mujoco.mjtWarning(w).name} at t = {d.time:.3f} s "
                    "(simulation unstable)",
                    float(d.time),
                )
        qpos, qvel = d.qpos, d.qvel
        if not (math.isfinite(qpos.dot(qpos)) and math.isfinite(qvel.dot(qvel))):
            raise DivergenceError(f"non-finite state at t = {d.time:.3f} s", float(d.time))

    # ---- continuous-time derivative (for linearization) ---------------------------------------
    def locked_acceleration(self, commands: Mapping[int, float]) -> np.ndarray:
        """``qacc`` of the current state with actuator ``id -> value`` commands (others 0),
        the thrust lag bypassed (activation = command) and the units locked to the hull:
        MuJoCo's forward dynamics plus the hydrodynamic solve every step uses."""
        m, d = self.model, self.data
        d.ctrl[:] = 0.0
        for i, value in commands.items():
            d.ctrl[i] = value
            adr = m.actuator_actadr[i]
            if adr >= 0:
                d.act[adr] = value
        mujoco.mj_forward(m, d)
        return self.hydro.solve(d, lock_assembly=True)[0]

    def derivative(self, state: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """``d/dt [X, Z, theta, Xdot, Zdot, thetadot]`` at ``state`` with ideal force ``inputs``.

        ``inputs = (u_U, u_V)``: the ideal body force at the ideal-wrench point (the plant must
        be built with ``ideal_wrench=True``). Runs MuJoCo's forward dynamics and this module's
        hydrodynamic acceleration solve (the same code path as :meth:`step`), without
        integrating. Thrust lag is bypassed (the activation is set to the command). The units
        are locked to the hull (zero relative rate and acceleration), as their stiff velocity
        servos hold them at low frequency.
        """
        if not self.has_ideal_wrench:
            raise InputError("derivative() needs a plant built with ideal_wrench=True")
        self.reset(state)
        ids = (self._ideal[0], self._ideal[2])  # X (surge) and Z (heave) force axes
        qacc = self.locked_acceleration(dict(zip(ids, inputs, strict=True)))
        # Paper-state derivative for pure longitudinal motion: position rates from qvel, and
        # accelerations from qacc (world-frame translation, body-frame rotation).
        x = self.paper_state()
        theta_ddot = -qacc[4]
        return np.array([x[3], x[4], x[5], qacc[0], -qacc[2], theta_ddot])


def _six(value: np.ndarray | None, what: str) -> np.ndarray:
    """A finite 6-vector (zeros for ``None``)."""
    v = np.zeros(6) if value is None else np.asarray(value, dtype=float)
    if v.shape != (6,) or not np.all(np.isfinite(v)):
        raise InputError(f"{what} must be 6 finite numbers, got {value!r}")
    return v


def euler_quat_mj(phi: float, theta: float, psi: float) -> np.ndarray:
    """MuJoCo quaternion (wxyz, world-from-hull) of Fossen ZYX Euler angles (rad).

    Fossen's NED-from-body quaternion of ``(phi, theta, psi)`` mapped through the frame flip
    ``diag(1, -1, -1)`` (a rotation by pi about x): its ``y`` and ``z`` components change sign.
    """
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    return np.array([w, x, -y, -z])


def _current3(current: tuple[float, ...]) -> tuple[float, float, float]:
    try:
        c = tuple(float(v) for v in current)
    except (TypeError, ValueError):
        raise InputError(f"current must be (X, Z) or (X, Y, Z) in m/s, got {current!r}") from None
    if not all(map(math.isfinite, c)):
        raise InputError(f"current must be finite, got {current!r}")
    if len(c) == 2:
        return (c[0], 0.0, c[1])
    if len(c) == 3:
        return (c[0], c[1], c[2])
    raise InputError(f"current must be (X, Z) or (X, Y, Z) in m/s, got {current!r}")
