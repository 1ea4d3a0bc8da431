"""Finite-difference linearization of the MuJoCo plant *through our own step's dynamics*.

Kept apart from :mod:`odyssey_sim.linear.model` (the analytic model), so controllers never
pull in MuJoCo. The derivative is :meth:`odyssey_sim.plant.simulator.Simulator.derivative`: MuJoCo's
forward dynamics plus the hydrodynamic acceleration solve used by every step, so added mass,
damping, buoyancy and the assembly's inertia are all in it. Central differences::

    D_h[:, j] = (f(x0 + h e_j, u0) - f(x0 - h e_j, u0)) / (2 h)

The plant is smooth near hover except for the ``|nu| nu`` drag. Its derivative at 0 is 0,
but its central difference is **not**: ``(d h|h| - d(-h)|-h|) / (2h) = d h``, a bias exactly
linear in ``h`` (with ``h = 1e-5`` and the Odyssey drag it is the whole 5e-4 relative A
difference the plain difference shows). So ``A`` is the Richardson combination

    A = 2 D_{h/2} - D_h

which cancels the ``d h`` term exactly (``2 d h/2 - d h = 0``) and leaves the smooth part's
``O(h^2)`` error (``-c h^2 / 2``). ``B`` is a plain central difference (the thrust enters
linearly). The assembly is locked to the hull (its servo is stiff: 10 ms velocity-loop time
constant), as in the analytic model's composite inertia.

What is identified is the plant's derivative at rest: its damping is the hull's physical
linear part ``D_L`` alone, the drag being second order. Its analytic counterpart is therefore
the model with ``damping="plant"``, not the design model (:mod:`odyssey_sim.linear.model`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from odyssey_sim.conventions import FLIP
from odyssey_sim.linear.model import LinearModel
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE
from odyssey_sim.vehicles.spec import DOF_NAMES, VehicleSpec


def linearize_mujoco(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    *,
    state_step: float = 1e-4,
    input_step: float = 1e-2,
    simulator: Simulator | None = None,
) -> LinearModel:
    """Identify ``(A, B)`` about hover from the MuJoCo plant by central differences
    (``A`` with the Richardson step of the module docstring; ``state_step`` is its ``h``).

    The inputs are the ideal force ``(u_U, u_V)`` at the vehicle's ideal-wrench point (the
    analytic model's inputs), so the plant is built with the ideal-wrench actuators. The
    analytic counterpart is ``hover_linear_model(v, damping="plant")``.
    """
    sim = simulator or Simulator(vehicle, ideal_wrench=True)
    x0 = np.zeros(6)
    u0 = np.zeros(2)
    a = np.zeros((6, 6))
    b = np.zeros((6, 2))

    def central(j: int, h: float) -> np.ndarray:
        dx = np.zeros(6)
        dx[j] = h
        return (sim.derivative(x0 + dx, u0) - sim.derivative(x0 - dx, u0)) / (2 * h)

    for j in range(6):
        # Richardson: cancels the |nu| nu drag's bias d h exactly (module docstring)
        a[:, j] = 2.0 * central(j, state_step / 2.0) - central(j, state_step)
    for j in range(2):
        du = np.zeros(2)
        du[j] = input_step
        b[:, j] = (sim.derivative(x0, u0 + du) - sim.derivative(x0, u0 - du)) / (2 * input_step)
    sim.reset()
    return LinearModel(A=a, B=b)


def max_relative_difference(reference: np.ndarray, other: np.ndarray, floor: float = 1e-6) -> float:
    """Largest ``|other - reference| / |reference|`` over entries with ``|reference|`` above
    ``floor`` times the largest entry; entries below are compared against that floor."""
    scale = float(np.abs(reference).max())
    denom = np.maximum(np.abs(reference), floor * scale)
    return float(np.max(np.abs(other - reference) / denom))


# ---- any held DOFs, thrusters as inputs ------------------------------------------
def dof_derivative(
    sim: Simulator,
    dofs: Sequence[str],
    state: np.ndarray,
    thrust: np.ndarray,
    angles: Mapping[str, float] | None = None,
) -> np.ndarray:
    """``d/dt [q; q_dot]`` of the DOFs ``dofs`` (``q = eta[dofs]``) with the other DOFs at the
    equilibrium and at rest, every thruster at ``thrust`` (N, ``all_thrusters`` order; the lag
    bypassed) and the units locked at ``angles``.

    Position rates are ``nu[dofs]`` and accelerations ``nu_dot[dofs]`` (body frame, from the
    hydrodynamic solve of every step): near the equilibrium ``eta_dot = J(eta) nu`` and
    ``eta_ddot = J nu_dot + J_dot nu`` differ from these only at second order, which central
    differences cancel.
    """
    idx = [DOF_NAMES.index(d) for d in dofs]
    n = len(idx)
    eta, nu = np.zeros(6), np.zeros(6)
    eta[idx] = state[:n]
    nu[idx] = state[n:]
    m, d = sim.model, sim.data
    sim.reset(None, angles or 0.0, 0.0, pose=eta, velocity=nu)
    thrusters = sim.vehicle.all_thrusters
    ids = [m.actuator(t.name).id for t in thrusters]
    qacc = sim.locked_acceleration(dict(zip(ids, thrust, strict=True)))
    rot = sim.rotation()
    v_body = rot.T @ d.qvel[:3]
    lin = FLIP @ (rot.T @ qacc[:3] - np.cross(d.qvel[3:6], v_body))
    nu_dot = np.concatenate((lin, FLIP @ qacc[3:6]))
    return np.concatenate((sim.body_velocity()[idx], nu_dot[idx]))


def linearize_mujoco_dofs(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    dofs: Sequence[str] | None = None,
    angles: Mapping[str, float] | None = None,
    *,
    state_step: float = 1e-4,
    input_step: float = 1e-2,
    simulator: Simulator | None = None,
) -> LinearModel:
    """Identify ``(A, B)`` of the DOFs ``dofs`` (default the vehicle's held DOFs) about the
    equilibrium, with the thrusters (``all_thrusters`` order, units at ``angles``) as inputs.

    ``A`` by the Richardson central difference of the module docstring, ``B`` by a plain one.
    The analytic counterpart is ``dof_linear_model(v, dofs, damping="plant")`` with inputs
    ``B @ thruster_input_matrix(v, dofs, angles)`` (:mod:`odyssey_sim.linear.model`).
    """
    sim = simulator or Simulator(vehicle)
    dofs = tuple(sim.vehicle.held_dofs if dofs is None else dofs)
    n = len(dofs)
    m_thr = len(sim.vehicle.all_thrusters)
    u0 = np.zeros(m_thr)

    def f(x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return dof_derivative(sim, dofs, x, u, angles)

    def central(j: int, h: float) -> np.ndarray:
        dx = np.zeros(2 * n)
        dx[j] = h
        return (f(dx, u0) - f(-dx, u0)) / (2 * h)

    a = np.column_stack(
        [2.0 * central(j, state_step / 2.0) - central(j, state_step) for j in range(2 * n)]
    )
    b = np.zeros((2 * n, m_thr))
    for j in range(m_thr):
        du = np.zeros(m_thr)
        du[j] = input_step
        b[:, j] = (f(np.zeros(2 * n), du) - f(np.zeros(2 * n), -du)) / (2 * input_step)
    sim.reset()
    names = dofs + tuple(f"{d}dot" for d in dofs)
    thrusters = tuple(t.name for t in sim.vehicle.all_thrusters)
    return LinearModel(A=a, B=b, state_names=names, input_names=thrusters)


# ---- a transit vehicle: linear model about straight, level cruise, the controls as inputs ------
#: States of :func:`linearize_transit`: the body velocity, then roll, pitch, heading and depth.
TRANSIT_STATES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "Z")


def transit_derivative(sim: Simulator, state: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """``d/dt`` of :data:`TRANSIT_STATES` at ``state`` with the control fins and propellers
    (``VehicleSpec.controls`` order) at ``controls`` (their activations: angles in rad, shaft
    speeds in rpm): the body accelerations from the hydrodynamic solve of every step, the
    Euler-angle rates ``T(phi, theta) w`` and the depth rate ``(R(eta) v)_Z`` (Fossen 2021
    eqs. 2.18, 2.28); ``X``, ``Y`` do not enter."""
    nu = np.asarray(state[:6], float)
    phi, theta, psi, depth = (float(c) for c in state[6:10])
    sim.reset(pose=np.array([0.0, 0.0, depth, phi, theta, psi]), velocity=nu)
    m, d = sim.model, sim.data
    for actuator, value in zip(sim.vehicle.controls, controls, strict=True):
        d.act[m.actuator_actadr[m.actuator(actuator.name).id]] = value
    mujoco.mj_forward(m, d)
    qacc = sim.hydro.solve(d, lock_assembly=True)[0]
    rot = sim.rotation()
    v_body = rot.T @ d.qvel[:3]
    lin = FLIP @ (rot.T @ qacc[:3] - np.cross(d.qvel[3:6], v_body))
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    p, q, r = nu[3:]
    euler_rates = (p + (sf * q + cf * r) * st / ct, cf * q - sf * r, (sf * q + cf * r) / ct)
    depth_rate = -st * nu[0] + ct * sf * nu[1] + ct * cf * nu[2]
    return np.concatenate((lin, FLIP @ qacc[3:6], euler_rates, [depth_rate]))


def linearize_transit(
    vehicle: VehicleSpec | str,
    rpm: float,
    *,
    speed_guess: float = 1.0,
    state_step: float = 1e-5,
    input_step: float = 1e-4,
) -> tuple[LinearModel, float]:
    """``(A, B)`` of :data:`TRANSIT_STATES` about straight, level cruise at shaft speed ``rpm``
    (every propeller) with the fins at zero, the fins' angles as inputs (their lag left out),
    by central differences of :func:`transit_derivative`; and the cruise speed ``u_0`` (m/s,
    where the surge acceleration vanishes, Newton's method from ``speed_guess``).

    The cruise point is an equilibrium in surge; a published model's small roll and pitch
    moments at cruise (propeller torque, thrust line) are not trimmed out (a design with
    integral action absorbs them)."""
    sim = Simulator(vehicle, compiled=False)
    spec = sim.vehicle
    n_fins = len(spec.control_fins)
    base = np.array([0.0] * n_fins + [float(rpm)] * len(spec.propellers))
    x0 = np.zeros(10)
    u0 = float(speed_guess)
    for _ in range(20):
        x0[0] = u0
        f0 = transit_derivative(sim, x0, base)[0]
        x0[0] = u0 + 1e-4
        slope = (transit_derivative(sim, x0, base)[0] - f0) / 1e-4
        step = f0 / slope
        u0 -= step
        if abs(step) < 1e-10:
            break
    x0[0] = u0

    def central(dx: np.ndarray, du: np.ndarray) -> np.ndarray:
        return (
            transit_derivative(sim, x0 + dx, base + du)
            - transit_derivative(sim, x0 - dx, base - du)
        ) / 2

    a = np.column_stack([central(state_step * e, 0 * base) / state_step for e in np.eye(10)])
    b = np.column_stack(
        [central(np.zeros(10), input_step * e) / input_step for e in np.eye(len(base))[:n_fins]]
    )
    names = tuple(f.name for f in spec.control_fins)
    return LinearModel(A=a, B=b, state_names=TRANSIT_STATES, input_names=names), u0


def transit_trim_residual(
    vehicle: VehicleSpec | str, rpm: float, speed: float, simulator: Simulator | None = None
) -> np.ndarray:
    """``d/dt`` of :data:`TRANSIT_STATES` at the cruise point of :func:`linearize_transit`
    (straight and level at ``speed``, fins at zero, propellers at ``rpm``): zero in surge by
    construction; what is left is the moments the trim does not remove (the propeller
    torque's roll, the thrust line's and the hull's pitch)."""
    sim = simulator or Simulator(vehicle, compiled=False)
    spec = sim.vehicle
    x0 = np.zeros(10)
    x0[0] = speed
    base = np.array([0.0] * len(spec.control_fins) + [float(rpm)] * len(spec.propellers))
    return transit_derivative(sim, x0, base)


def transit_step_response(
    vehicle: VehicleSpec | str,
    model: LinearModel,
    speed: float,
    rpm: float,
    fin: str,
    angle: float,
    duration: float = 2.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant's response to a step of one fin's command from the cruise trim, next to the
    linear model's prediction: ``(t (n,), plant (n, 10), linear (n, 10))``, both deviations
    of :data:`TRANSIT_STATES` from the same run without the step (which cancels the trim's
    untrimmed drift, :func:`transit_trim_residual`, to first order).

    Both plant runs start straight and level at ``speed`` with the shaft already at ``rpm``
    (its activation set, no spin-up) and the fins at zero; the stepped one commands ``angle``
    (rad) on ``fin`` from ``t = 0``. The fin reaches it through its servo lag; the linear model
    (whose inputs are the fin angles, the lag left out) is driven by the fin angle the plant
    actually had in each step (its logged activation), with the exact zero-order hold over
    each physics step."""
    from scipy.linalg import expm

    from odyssey_sim.interfaces import PlantCommand
    from odyssey_sim.plant.simulator import StepLog
    from odyssey_sim.plant.state import body_velocities, poses

    sim = Simulator(vehicle)
    spec, m, d = sim.vehicle, sim.model, sim.data
    names = [f.name for f in spec.control_fins]
    if fin not in names:
        raise ValueError(f"{spec.name!r} has no control fin {fin!r} (fins: {', '.join(names)})")
    adr = [int(m.actuator_actadr[m.actuator(a.name).id]) for a in spec.controls]
    n = int(round(duration / sim.dt))

    def run(step: float) -> tuple[np.ndarray, np.ndarray]:
        sim.reset(pose=np.zeros(6), velocity=np.array([speed, 0.0, 0.0, 0.0, 0.0, 0.0]))
        for p in spec.propellers:
            d.act[m.actuator_actadr[m.actuator(p.name).id]] = rpm
        mujoco.mj_forward(m, d)
        controls = {p.name: float(rpm) for p in spec.propellers}
        controls[fin] = float(step)
        sim.apply_command(PlantCommand(controls=controls))
        log = StepLog(m, n + 1)
        log.record(d)
        sim.step(n, log)
        eta = poses(log.qpos)
        nu = body_velocities(log.qpos, log.qvel)
        x = np.column_stack((nu, eta[:, 3:6], eta[:, 2]))
        return x, log.act[:, adr[: len(names)]]

    base, _ = run(0.0)
    stepped, fins = run(angle)
    p = model.A.shape[0]
    aug = np.zeros((p + model.B.shape[1], p + model.B.shape[1]))
    aug[:p, :p], aug[:p, p:] = model.A * sim.dt, model.B * sim.dt
    e = expm(aug)
    phi, gamma = e[:p, :p], e[:p, p:]
    linear = np.zeros_like(stepped)
    for j in range(1, n + 1):  # the step ending at row j applied the angles of row j - 1
        linear[j] = phi @ linear[j - 1] + gamma @ fins[j - 1]
    return np.arange(n + 1) * sim.dt, stepped - base, linear
