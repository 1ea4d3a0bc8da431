"""Closed-loop runs: one controller against the MuJoCo plant on one scenario, scored.

:func:`run_closed_loop` takes *any* :class:`controllers.base.Controller` (it never imports a
concrete controller) and returns a :class:`RunResult` (trajectory, metrics, divergence flag).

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

Each call gets :class:`~controllers.base.Measurement` of the true state plus, if the scenario
has sensor noise, one :meth:`~odyssey_sim.closed_loop.scenarios.MeasurementNoise.sample`
(seeded with ``seed``: the same seed gives a bitwise-identical run). The command is held until the
next call.

Logging (every ``log_every`` steps, plus ``t_0`` and the final step)
-------------------------------------------------------------------
Row 0 is the initial state at ``t_0`` with the first command. Row ``j`` (``j >= 1``) is the
state at the end of a physics step together with the forces MuJoCo *delivered during* that
step (``actuator_force`` of its ``mj_fwdActuation``: lagged and clipped). Raw MuJoCo arrays are
copied per row and converted to paper coordinates in one vectorised pass at the end (the same
formulas as :meth:`odyssey_sim.plant.simulator.Simulator.paper_state` / ``body_velocity``,
checked in ``tests/test_runner.py``). Trajectory fields:

* ``applied_force = sum(thrust_actual) · (cos α, sin α) + ideal_force_actual`` (N, body x, z);
* ``azimuth``: the assembly angle α for runs that command the physical vectored thrusters; for
  an ideal-force run (no vectored-thrust command at all, some ideal-force command) the unwrapped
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

from controllers.base import Controller, Measurement, PlantCommand
from odyssey_sim.closed_loop.metrics import compute_metrics
from odyssey_sim.closed_loop.scenarios import Scenario, get_scenario
from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP, Simulator, StepLog
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

__all__ = ["RunResult", "run_closed_loop", "sweep_cycle_times", "AZIMUTH_FORCE_FLOOR_N"]

#: Most physics steps in one run (the log is preallocated, ~37 floats a row: 1e7 rows = 3 GB).
MAX_STEPS = 10_000_000
#: Absolute floor (N) of the force magnitude below which an ideal-force azimuth is held.
AZIMUTH_FORCE_FLOOR_N = 0.5
#: Relative part of that threshold (fraction of the run's peak commanded ideal force).
AZIMUTH_FORCE_REL = 0.01


@dataclass
class RunResult:
    """One closed-loop run: its trajectory, its metrics dict (DESIGN.md keys), divergence, and
    the compiled MuJoCo model the plant used (for recordings)."""

    trajectory: Trajectory
    metrics: dict[str, Any]
    diverged: bool
    model: mujoco.MjModel | None = None


def _duration(value: float | None, scenario: Scenario) -> float:
    if value is None:
        return scenario.duration_s
    if isinstance(value, bool):
        raise InputError(f"duration must be a number of seconds, got {value!r}")
    try:
        d = float(value)
    except (TypeError, ValueError):
        raise InputError(f"duration must be a number of seconds, got {value!r}") from None
    if not math.isfinite(d) or d <= 0:
        raise InputError(f"duration must be a finite number of seconds > 0, got {value!r}")
    return d


def _ids(model: mujoco.MjModel) -> dict[str, int]:
    def act(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "assembly")
    return {
        "hull": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hull"),
        "hinge_qpos": int(model.jnt_qposadr[joint]),
        "hinge_dof": int(model.jnt_dofadr[joint]),
        "port": act("thruster_port"),
        "stbd": act("thruster_starboard"),
        "ideal_u": act("ideal_u"),
        "ideal_v": act("ideal_v"),
    }


def paper_coordinates(
    qpos: np.ndarray, qvel: np.ndarray, xmat: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised paper state (N, 6) and Fossen body velocity (N, 6) from raw MuJoCo rows.

    ``qpos[:, 0:3]``, ``qvel[:, 0:6]`` are the hull free joint's; ``xmat`` (N, 9) the hull's
    world rotation. Same formulas as :meth:`Simulator.paper_state` and
    :meth:`Simulator.body_velocity` (see :mod:`odyssey_sim.conventions`): with
    ``R_n = FLIP R FLIP``, ``theta = -asin(R_n[2, 0])``, ``phi = atan2(R_n[2, 1], R_n[2, 2])``,
    ``thetadot = q cos(phi) - r sin(phi)``.
    """
    rot = xmat.reshape(-1, 3, 3)
    rot_n = FLIP @ rot @ FLIP
    theta = -np.arcsin(np.clip(rot_n[:, 2, 0], -1.0, 1.0))
    phi = np.arctan2(rot_n[:, 2, 1], rot_n[:, 2, 2])
    q_f, r_f = -qvel[:, 4], -qvel[:, 5]
    thetadot = q_f * np.cos(phi) - r_f * np.sin(phi)
    state = np.column_stack((qpos[:, 0], -qpos[:, 2], theta, qvel[:, 0], -qvel[:, 2], thetadot))
    v_body = np.einsum("nji,nj->ni", rot, qvel[:, 0:3]) @ FLIP  # FLIP (R^T v), FLIP symmetric
    w_body = qvel[:, 3:6] @ FLIP
    return state, np.column_stack((v_body, w_body))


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


def run_closed_loop(
    controller: Controller,
    scenario: Scenario | str,
    *,
    params: VehicleParams = DEFAULT_PARAMS,
    duration: float | None = None,
    seed: int = 0,
    timestep: float = DEFAULT_TIMESTEP,
    thrust_lag: bool = True,
    log_every: int = 1,
    spin_up: bool = False,
) -> RunResult:
    """Run ``controller`` against the MuJoCo plant on ``scenario`` and score it.

    Parameters
    ----------
    controller : any :class:`~controllers.base.Controller`.
    scenario : a :class:`~odyssey_sim.closed_loop.scenarios.Scenario` or a registered name.
    params : plant parameters (the controller carries its own design parameters).
    duration : run length (s, > 0), default the scenario's.
    seed : noise seed (non-negative int), used only if the scenario has noise.
    timestep : physics step (s). thrust_lag : the plant's first-order thrust lag on/off.
    log_every : log one row every this many physics steps (integer >= 1).
    spin_up : start the assembly at rest instead of at the controller's
        ``steady_assembly_rate`` (the default is the steady cycle the paper's design assumes;
        spinning up from rest adds the drive's reaction torque on the hull).

    Returns
    -------
    RunResult
        ``metrics`` from :func:`odyssey_sim.closed_loop.metrics.compute_metrics` with the
        controller's name and its ``describe()["cycle_s"]`` (``None`` for continuous controllers).

    Raises
    ------
    InputError
        Bad scenario, duration, seed, timestep, ``log_every``, or a controller update period
        that is not a positive number >= ``timestep``.
    """
    if isinstance(scenario, str):
        scenario = get_scenario(scenario)
    if not isinstance(scenario, Scenario):
        raise InputError(f"scenario must be a Scenario or a scenario name, got {scenario!r}")
    if not isinstance(controller, Controller):
        raise InputError(f"controller must be a controllers.base.Controller, got {controller!r}")
    if isinstance(log_every, bool) or not isinstance(log_every, int) or log_every < 1:
        raise InputError(f"log_every must be an integer >= 1, got {log_every!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    total = _duration(duration, scenario)
    noise = scenario.noise_generator(seed) if scenario.has_noise else None

    sim = Simulator(params, timestep=timestep, thrust_lag=thrust_lag, current=scenario.current)
    dt = sim.dt
    n_steps = max(1, int(round(total / dt)))
    if n_steps > MAX_STEPS:
        raise InputError(
            f"a {total:g} s run at a {dt:g} s physics step is {n_steps:.3g} steps; the limit is "
            f"{MAX_STEPS:.0e} (choose a larger --timestep or a shorter --duration)"
        )
    period = controller.update_period
    if period is not None:
        if isinstance(period, bool) or not (math.isfinite(period) and period > 0):
            raise InputError(f"controller update period must be > 0 s, got {period!r}")
        if period < dt * (1.0 - 1e-9):
            raise InputError(
                f"controller update period {period!r} s is shorter than the physics step {dt} s"
            )
    rate0 = 0.0 if spin_up else float(getattr(controller, "steady_assembly_rate", 0.0))
    sim.reset(scenario.x0, scenario.initial_assembly_angle, rate0)
    ids = _ids(sim.model)
    data = sim.data

    log = StepLog(sim.model, n_steps // log_every + 2, log_every)
    # (first log row, command, time applied): rows from first_row on ran under that command
    commands: list[tuple[int, PlantCommand, float]] = []

    def measure() -> Measurement:
        m = sim.measurement()
        if noise is not None:
            m = dataclasses.replace(m, state=m.state + noise.sample())
        return m

    diverged = False
    try:
        first = measure()
        controller.reset(first)
        k_update = 0
        next_update = 0
        i = 0
        while i < n_steps:
            if i == next_update:
                meas = first if i == 0 else measure()
                cmd = controller.update(meas)
                if not isinstance(cmd, PlantCommand):
                    raise InputError(
                        f"controller {controller.name!r} returned {cmd!r}, not a PlantCommand"
                    )
                sim.apply_command(cmd)
                commands.append((log.rows, cmd, float(data.time)))
                if i == 0:
                    log.record(data)
                k_update += 1
                next_update = i + 1 if period is None else int(round(k_update * period / dt))
            stop = min(next_update, n_steps)
            sim.step(stop - i, log)
            i = stop
        if log.pending:
            log.record(data)
    except DivergenceError:
        diverged = True
    if log.rows == 0:  # diverged before the first row (non-finite first command)
        log.record(data)
    if not commands:
        commands.append((0, PlantCommand(), 0.0))
    row = log.rows
    cmd_log, ref_log, sub_log = _command_columns(commands, log.t[:row])
    xmat_log = _hull_rotations(log.qpos[:row])

    traj = _trajectory(
        ids,
        log.t[:row],
        log.qpos[:row],
        log.qvel[:row],
        xmat_log,
        log.force[:row],
        cmd_log,
        ref_log,
        sub_log,
    )
    info = controller.describe()
    cycle_s = info.get("cycle_s") if isinstance(info, Mapping) else None
    traj.meta = {
        "controller": controller.name,
        "controller_params": info,
        "scenario": scenario.describe(),
        "seed": int(seed),
        "timestep_s": dt,
        "thrust_lag": bool(thrust_lag),
        "log_every": log_every,
        "duration_s": total,
        "diverged": diverged,
    }
    metrics = compute_metrics(traj, controller.name, cycle_s, diverged=diverged)
    return RunResult(
        trajectory=traj, metrics=metrics, diverged=bool(metrics["diverged"]), model=sim.model
    )


def _command_columns(
    commands: list[tuple[int, PlantCommand, float]], t: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per log row: ``[vectored thrust, u_U, u_V]`` commanded, the drive's angle reference
    (``angle + rate (t - t_cmd)``, NaN when rate-commanded) and the sub-interval (-1 if none),
    from the list of ``(first row, command, time applied)``."""
    n = t.shape[0]
    starts = np.array([c[0] for c in commands])
    which = np.searchsorted(starts, np.arange(n), side="right") - 1
    which = np.maximum(which, 0)
    table = np.array([(c.vectored_thrust, *c.ideal_force) for _, c, _ in commands], dtype=float)
    angle = np.array(
        [np.nan if c.assembly_angle is None else c.assembly_angle for _, c, _ in commands]
    )
    rate = np.array([c.assembly_rate for _, c, _ in commands])
    t_cmd = np.array([tc for _, _, tc in commands])
    sub = np.array([-1 if c.subinterval is None else c.subinterval for _, c, _ in commands])
    ref = angle[which] + rate[which] * (t - t_cmd[which])
    return table[which], ref, sub[which].astype(np.int64)


def _hull_rotations(qpos: np.ndarray) -> np.ndarray:
    """(N, 9) row-major world rotation of the hull from its free-joint quaternion (wxyz)."""
    w, x, y, z = (qpos[:, 3 + k] for k in range(4))
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return np.column_stack(
        (
            1 - 2 * (y * y + z * z),
            2 * (x * y - w * z),
            2 * (x * z + w * y),
            2 * (x * y + w * z),
            1 - 2 * (x * x + z * z),
            2 * (y * z - w * x),
            2 * (x * z - w * y),
            2 * (y * z + w * x),
            1 - 2 * (x * x + y * y),
        )
    )


def _trajectory(
    ids: dict[str, int],
    t: np.ndarray,
    qpos: np.ndarray,
    qvel: np.ndarray,
    xmat: np.ndarray,
    force: np.ndarray,
    cmd: np.ndarray,
    ref: np.ndarray,
    sub: np.ndarray,
) -> Trajectory:
    state, nu = paper_coordinates(qpos, qvel, xmat)
    alpha = qpos[:, ids["hinge_qpos"]].copy()
    thrust_actual = force[:, [ids["port"], ids["stbd"]]]
    ideal_actual = force[:, [ids["ideal_u"], ids["ideal_v"]]]
    ideal_cmd = cmd[:, 1:3].copy()
    thrust_cmd = np.column_stack((0.5 * cmd[:, 0], 0.5 * cmd[:, 0]))
    level = thrust_actual.sum(axis=1)
    applied = np.column_stack((level * np.cos(alpha), level * np.sin(alpha))) + ideal_actual
    ideal_run = not np.any(cmd[:, 0] != 0.0) and np.any(ideal_cmd != 0.0)
    azimuth = ideal_force_azimuth(ideal_cmd) if ideal_run else alpha.copy()
    return Trajectory(
        t=t.copy(),
        state=state,
        nu=nu,
        pos_mj=qpos[:, 0:3].copy(),
        quat_mj=qpos[:, 3:7].copy(),
        assembly_angle=alpha,
        assembly_angle_ref=ref.copy(),
        assembly_rate=qvel[:, ids["hinge_dof"]].copy(),
        thrust_cmd=thrust_cmd,
        thrust_actual=thrust_actual,
        ideal_force_cmd=ideal_cmd,
        ideal_force_actual=ideal_actual,
        applied_force=applied,
        azimuth=azimuth,
        subinterval=sub.copy(),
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

    ``controller`` is a registered name (looked up lazily in :mod:`controllers.registry`,
    with ``cycle=Δt`` and ``options`` as keyword options) or a factory ``Δt -> Controller``.
    ``run_kwargs`` go to :func:`run_closed_loop` (``duration``, ``seed``, ``timestep``, ...).
    Sequential; the CLI may parallelise over cycle times.
    """
    if isinstance(controller, str):
        from controllers.registry import make_controller

        name, opts = controller, dict(options or {})

        def factory(cycle: float) -> Controller:
            return make_controller(name, cycle=cycle, **opts)

    elif callable(controller):
        if options:
            raise InputError("options are only used with a controller name")
        factory = controller
    else:
        raise InputError(f"controller must be a name or a factory, got {controller!r}")
    out = []
    for cycle in cycles:
        ctrl = factory(float(cycle))
        out.append(run_closed_loop(ctrl, scenario, **run_kwargs).metrics)
    return out
