"""The Odyssey IV plant: MuJoCo rigid-body dynamics + our hydrodynamics, one step at a time.

Step (DESIGN.md, exact added-mass route)::

    servo rate command  ->  mj_step1  ->  mj_fwdActuation  ->  Hydrodynamics.apply  ->  mj_step2

MuJoCo's semi-implicit Euler integrator is used: the split step supports it and it uses the
``qfrc_applied`` written in the same step (RK4 cannot be split this way). It is first order:
with the gyroscopic and Munk terms explicit, a tumbling vehicle with damping off gains energy
roughly in proportion to the step (0.12 % over 20 s for a moderate tumble, 0.95 % for a
0.9 rad/s one at 2 ms; ``tests/test_hydrodynamics.py``). The slew limit is enforced on the drive's
rate command; the actual relative rate can exceed it by the servo's finite stiffness while the
hull reacts (2e-5 relative, measured in ``tests/test_slip_ring.py``).

Physics step
------------
``DEFAULT_TIMESTEP = 2 ms``. Justification (``tests/test_sim.py::test_timestep_convergence``):
halving it to 1 ms changes a 20 s thrust-driven trajectory by well under 0.1 % of its range.
The fastest dynamics are the assembly's velocity servo (time constant
``I_axial / kv`` = 10 ms, explicit Euler stable for ``dt < 2 tau``) and the 68 ms thrust lag,
which ``filterexact`` integrates exactly.

State in the paper's coordinates: :mod:`odyssey_sim.conventions`.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import mujoco
import numpy as np

from controllers.base import Measurement, PlantCommand
from odyssey_sim.conventions import FLIP, pitch_quat_mj, quat_to_rotation
from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.plant.hydrodynamics import Hydrodynamics, HydroSwitches
from odyssey_sim.plant.mjcf import ACTUATORS, build_odyssey_mjcf
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

DEFAULT_TIMESTEP = 0.002  # s, see module docstring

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
    params: VehicleParams = DEFAULT_PARAMS,
    *,
    timestep: float = DEFAULT_TIMESTEP,
    thrust_lag: bool = True,
    mjcf_path: str | Path | None = None,
) -> mujoco.MjModel:
    """Compile the Odyssey IV model: generated from ``params``, or read from ``mjcf_path``.

    A model read from a file must have the same mass and inertia as ``params`` (the
    hydrodynamics use ``params``): a mismatch raises :class:`InputError`.
    """
    if not isinstance(params, VehicleParams):
        raise InputError(f"params must be a VehicleParams, got {type(params).__name__}")
    try:
        timestep = float(timestep)
    except (TypeError, ValueError):
        raise InputError(
            f"physics timestep must be a number of seconds, got {timestep!r}"
        ) from None
    if not (math.isfinite(timestep) and timestep > 0):
        raise InputError(f"physics timestep must be a positive number of seconds, got {timestep}")
    if mjcf_path is None:
        model = mujoco.MjModel.from_xml_string(
            build_odyssey_mjcf(params, timestep=timestep, thrust_lag=thrust_lag)
        )
    else:
        path = Path(mjcf_path)
        if not path.is_file():
            raise InputError(f"MJCF file not found or not a file: {path}")
        try:
            model = mujoco.MjModel.from_xml_path(str(path))
        except Exception as exc:  # MuJoCo raises ValueError with its parser message
            raise InputError(f"cannot load MJCF {path}: {exc}") from exc
        model.opt.timestep = timestep
        _check_model_matches(model, params, path)
    return model


def _check_model_matches(model: mujoco.MjModel, params: VehicleParams, path: Path) -> None:
    for name in ("hull", "assembly"):
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) < 0:
            raise InputError(f"MJCF {path} has no body named {name!r}")
    for name in ACTUATORS:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) < 0:
            raise InputError(f"MJCF {path} has no actuator named {name!r}")
    hull = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hull")
    mass = model.body_subtreemass[hull]
    if abs(mass - params.mass) > 1e-6 * params.mass:
        raise InputError(
            f"MJCF {path} has vehicle mass {mass:g} kg but the parameters say {params.mass:g} kg"
        )


class StepLog:
    """Preallocated rows of raw MuJoCo state, filled by :meth:`Simulator.step`.

    ``t`` (s), ``qpos``, ``qvel``, ``force`` (``actuator_force``) have ``capacity`` rows;
    ``rows`` are used. A row is recorded every ``every`` physics steps (``pending`` counts the
    steps since the last one, across calls).
    """

    def __init__(self, model: mujoco.MjModel, capacity: int, every: int = 1) -> None:
        self.t = np.empty(capacity)
        self.qpos = np.empty((capacity, model.nq))
        self.qvel = np.empty((capacity, model.nv))
        self.force = np.empty((capacity, model.nu))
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


class Simulator:
    """Odyssey IV plant stepped in MuJoCo with hydrodynamics applied every step.

    Parameters
    ----------
    params : vehicle parameters.
    timestep : physics step (s).
    thrust_lag : first-order thruster force lag on/off.
    current : steady current in the paper's inertial frame, ``(X, Z)`` or ``(X, Y, Z)`` (m/s).
    hydro : which hydrodynamic terms are on (all by default).
    mjcf_path : optional MJCF file instead of the generated model.
    """

    def __init__(
        self,
        params: VehicleParams = DEFAULT_PARAMS,
        *,
        timestep: float = DEFAULT_TIMESTEP,
        thrust_lag: bool = True,
        current: tuple[float, ...] = (0.0, 0.0),
        hydro: HydroSwitches | None = None,
        mjcf_path: str | Path | None = None,
    ) -> None:
        self.params = params
        self.model = load_model(
            params, timestep=timestep, thrust_lag=thrust_lag, mjcf_path=mjcf_path
        )
        self.data = mujoco.MjData(self.model)
        self._warning_stats = [self.data.warning[w] for w in _BAD_WARNINGS]
        current3 = _current3(current)
        self.hydro = Hydrodynamics(self.model, params, current3, hydro or HydroSwitches())
        self.dt = float(self.model.opt.timestep)
        ids = {n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ACTUATORS}
        self._act = ids
        self._hull = self.hydro.hull_id
        self._hinge_qpos = self.model.jnt_qposadr[
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "assembly")
        ]
        self._hinge_dof = self.model.jnt_dofadr[
            mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "assembly")
        ]
        self._angle_ref: float | None = None
        self._angle_ref_rate = 0.0
        self._rate_cmd = 0.0
        self.reset()

    # ---- state ----------------------------------------------------------------------------
    def reset(
        self,
        state: np.ndarray | None = None,
        assembly_angle: float = 0.0,
        assembly_rate: float = 0.0,
    ) -> None:
        """Put the vehicle at paper state ``state`` (pure surge/heave/pitch; zeros = hover)."""
        x = np.zeros(6) if state is None else np.asarray(state, dtype=float)
        if x.shape != (6,) or not np.all(np.isfinite(x)):
            raise InputError(f"initial state must be 6 finite numbers, got {state!r}")
        if not (np.isfinite(assembly_angle) and np.isfinite(assembly_rate)):
            raise InputError("initial assembly angle and rate must be finite")
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[0:3] = [x[0], 0.0, -x[1]]
        d.qpos[3:7] = pitch_quat_mj(x[2])
        d.qpos[self._hinge_qpos] = assembly_angle
        d.qvel[0:3] = [x[3], 0.0, -x[4]]
        d.qvel[3:6] = [0.0, -x[5], 0.0]
        d.qvel[self._hinge_dof] = assembly_rate
        self._angle_ref = None
        self._angle_ref_rate = 0.0
        self._rate_cmd = 0.0
        self._command_time = 0.0
        self.hydro.external_wrench[:] = 0.0
        mujoco.mj_forward(m, d)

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
        """``[X, Z, theta, Xdot, Zdot, thetadot]`` (see :mod:`odyssey_sim.conventions`).

        With ``R_n = FLIP R_mj FLIP`` (Fossen rotation, ZYX Euler angles):
        ``theta = -asin(R_n[2,0])``, roll ``phi = atan2(R_n[2,1], R_n[2,2])`` and
        ``thetadot = q cos(phi) - r sin(phi)`` (Fossen 2021, eq. 2.29). Scalar code: it runs at
        every controller update.
        """
        d = self.data
        # Third row of R_mj from the qpos quaternion (data.xmat lags qpos by one step after
        # mj_step). FLIP R FLIP negates the entries with exactly one index in {1, 2}:
        # R_n[2,0] = -R[2,0], R_n[2,1] = R[2,1], R_n[2,2] = R[2,2].
        w, x, y, z = d.qpos[3:7].tolist()
        n2 = w * w + x * x + y * y + z * z
        r20 = 2 * (x * z - w * y) / n2
        r21 = 2 * (y * z + w * x) / n2
        r22 = 1 - 2 * (x * x + y * y) / n2
        theta = -math.asin(min(1.0, max(-1.0, -r20)))
        phi = math.atan2(r21, r22)
        qv = d.qvel
        q_f, r_f = -qv[4], -qv[5]  # Fossen body rates q, r
        thetadot = q_f * math.cos(phi) - r_f * math.sin(phi)
        return np.array([d.qpos[0], -d.qpos[2], theta, qv[0], -qv[2], thetadot])

    def body_velocity(self) -> np.ndarray:
        """Fossen body velocities ``[u, v, w, p, q, r]``."""
        d = self.data
        rot = self.rotation()
        v = FLIP @ (rot.T @ d.qvel[0:3])
        w = FLIP @ d.qvel[3:6]
        return np.concatenate((v, w))

    @property
    def assembly_angle(self) -> float:
        return float(self.data.qpos[self._hinge_qpos])

    @property
    def assembly_rate(self) -> float:
        return float(self.data.qvel[self._hinge_dof])

    def measurement(self) -> Measurement:
        """Noise-free measurement of the true state."""
        return Measurement(
            t=self.time,
            state=self.paper_state(),
            assembly_angle=self.assembly_angle,
            assembly_rate=self.assembly_rate,
        )

    def vectored_thrust(self) -> np.ndarray:
        """Delivered thrust of (port, starboard) vectored thrusters (N)."""
        f = self.data.actuator_force
        return np.array([f[self._act["thruster_port"]], f[self._act["thruster_starboard"]]])

    def ideal_force(self) -> np.ndarray:
        """Delivered ideal body force ``(u_U, u_V)`` (N)."""
        f = self.data.actuator_force
        return np.array([f[self._act["ideal_u"]], f[self._act["ideal_v"]]])

    # ---- commands ---------------------------------------------------------------------------
    def apply_command(self, cmd: PlantCommand) -> None:
        """Hold ``cmd`` from now until the next command."""
        values = (cmd.vectored_thrust, cmd.assembly_rate, *cmd.ideal_force, *cmd.cross_thrust)
        if not all(map(math.isfinite, values)) or (
            cmd.assembly_angle is not None and not math.isfinite(cmd.assembly_angle)
        ):
            raise DivergenceError(f"non-finite actuator command {cmd!r}", self.time)
        ctrl = self.data.ctrl
        half = 0.5 * cmd.vectored_thrust
        ctrl[self._act["thruster_port"]] = half
        ctrl[self._act["thruster_starboard"]] = half
        ctrl[self._act["cross_bow"]] = cmd.cross_thrust[0]
        ctrl[self._act["cross_stern"]] = cmd.cross_thrust[1]
        ctrl[self._act["ideal_u"]] = cmd.ideal_force[0]
        ctrl[self._act["ideal_v"]] = cmd.ideal_force[1]
        self._angle_ref = cmd.assembly_angle
        self._angle_ref_rate = cmd.assembly_rate
        self._rate_cmd = cmd.assembly_rate
        self._command_time = self.time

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

    def assembly_reference(self) -> float:
        """The drive's current angle reference (rad), NaN when rate-commanded."""
        if self._angle_ref is None:
            return float("nan")
        return self._angle_ref + self._angle_ref_rate * (self.time - self._command_time)

    def _servo_rate(self) -> float:
        """Drive rate command: feed-forward + position loop, clipped at the slew limit."""
        p = self.params
        if self._angle_ref is None:
            rate = self._rate_cmd
        else:
            ref = self._angle_ref + self._angle_ref_rate * (self.data.time - self._command_time)
            rate = self._angle_ref_rate + p.servo_kp * (ref - self.data.qpos[self._hinge_qpos])
        limit = p.max_slew_rate
        return limit if rate > limit else (-limit if rate < -limit else rate)

    # ---- stepping -----------------------------------------------------------------------------
    def step(self, nsteps: int = 1, log: StepLog | None = None) -> None:
        """Advance ``nsteps`` physics steps; raises :class:`DivergenceError` on blow-up.

        With ``log``, a row of raw state is recorded every ``log.every`` steps inside the loop
        (no Python call per step). If the run diverges, rows recorded after MuJoCo's automatic
        reset (time jumps back) are dropped, so the log ends at the last state before it.
        """
        if isinstance(nsteps, bool) or not isinstance(nsteps, (int, np.integer)) or nsteps < 0:
            raise InputError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        m, d = self.model, self.data
        servo = self._act["assembly_servo"]
        ctrl = d.ctrl
        apply_hydro = self.hydro.apply
        step1, fwd_actuation, step2 = mujoco.mj_step1, mujoco.mj_fwdActuation, mujoco.mj_step2
        if log is None:
            for _ in range(nsteps):
                ctrl[servo] = self._servo_rate()
                step1(m, d)
                fwd_actuation(m, d)
                apply_hydro(d)
                step2(m, d)
            self._check_divergence()
            return
        first_row = log.rows
        record, every = log.record, log.every
        for _ in range(nsteps):
            ctrl[servo] = self._servo_rate()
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
    def derivative(self, state: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """``d/dt [X, Z, theta, Xdot, Zdot, thetadot]`` at ``state`` with ideal force ``inputs``.

        Runs MuJoCo's forward dynamics and this module's hydrodynamic acceleration solve (the
        same code path as :meth:`step`), without integrating. Thrust lag is bypassed (the
        actuator activation is set to the command). The assembly is locked to the hull (zero
        relative rate and acceleration), as its stiff velocity servo holds it at low frequency.
        """
        m, d = self.model, self.data
        self.reset(state)
        d.ctrl[:] = 0.0
        d.ctrl[self._act["ideal_u"]] = inputs[0]
        d.ctrl[self._act["ideal_v"]] = inputs[1]
        if m.na:
            for name in ("ideal_u", "ideal_v"):
                adr = m.actuator_actadr[self._act[name]]
                if adr >= 0:
                    d.act[adr] = d.ctrl[self._act[name]]
        mujoco.mj_forward(m, d)
        qacc, _ = self.hydro.solve(d, lock_assembly=True)
        # Paper-state derivative for pure longitudinal motion: position rates from qvel, and
        # accelerations from qacc (world-frame translation, body-frame rotation).
        x = self.paper_state()
        theta_ddot = -qacc[4]
        return np.array([x[3], x[4], x[5], qacc[0], -qacc[2], theta_ddot])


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
