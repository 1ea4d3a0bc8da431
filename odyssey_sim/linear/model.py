"""Analytic continuous-time 3-DOF (surge, heave, pitch) model of a vehicle about hover.

State ``x = [X, Z, theta, Xdot, Zdot, thetadot]`` and inputs ``u = [u_U, u_V]`` (body-frame
force at the assembly axis), as fixed in :mod:`odyssey_sim.conventions`. Linearizing Fossen's
equations about hover (``nu = 0``, ``theta = 0``, neutral buoyancy; the quadratic drag, the
Coriolis/Munk terms and the fin lift are all second order there and drop out)::

    M3 qddot + D3 qdot + G3 q = T u,        q = [X, Z, theta]

    M3 = (M_RB + M_A)[u,w,q]   = [[m - X_udot, 0, 0], [0, m - Z_wdot, -Z_qdot],
                                   [0, -M_wdot, I_yy - M_qdot]]
    D3 = D_L[u,w,q]            = [[-X_u, 0, 0], [0, -Z_w, -Z_q], [0, -M_w, -M_q]]
    G3 = diag(0, 0, B BG)      (hydrostatic pitch stiffness, buoyancy B at the CB a height BG
                                above the CG; none in surge or heave)
    T  = [[1, 0], [0, 1], [z_a, -x_a]]   (moment r_a x F about y for F = (u_U, 0, u_V) applied
                                          at r_a: the ideal-wrench point or a unit's axis)

so ``A = [[0, I], [-M3^-1 G3, -M3^-1 D3]]`` and ``B = [[0], [M3^-1 T]]``. The thrust of the
vectored pair at assembly angle ``alpha`` enters as ``B @ [cos alpha, sin alpha] * u_t``.

Every coefficient comes from the vehicle description
(:class:`~odyssey_sim.vehicles.spec.VehicleSpec`). This module needs no MuJoCo: controllers
import it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from odyssey_sim.conventions import INPUT_NAMES, STATE_NAMES
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.vehicles.spec import VehicleSpec

_LONGITUDINAL = [0, 2, 4]  # u, w, q in the 6-DOF body velocity


@dataclass(frozen=True)
class LinearModel:
    """A continuous-time model ``xdot = A x + B u`` with named states and inputs."""

    A: np.ndarray
    B: np.ndarray
    state_names: tuple[str, ...] = STATE_NAMES
    input_names: tuple[str, ...] = INPUT_NAMES


def mass_matrix_3dof(vehicle: VehicleSpec | str = DEFAULT_VEHICLE) -> np.ndarray:
    """``M3`` (3x3): rigid-body plus added mass in (surge, heave, pitch)."""
    hull = get_vehicle(vehicle).hull
    m6 = hull.rigid_body_mass_matrix() + hull.added_mass_matrix()
    return m6[np.ix_(_LONGITUDINAL, _LONGITUDINAL)]


def damping_matrix_3dof(vehicle: VehicleSpec | str = DEFAULT_VEHICLE) -> np.ndarray:
    """``D3`` (3x3): the linear damping in (surge, heave, pitch)."""
    return get_vehicle(vehicle).hull.linear_damping_matrix()[np.ix_(_LONGITUDINAL, _LONGITUDINAL)]


def pitch_stiffness(vehicle: VehicleSpec | str = DEFAULT_VEHICLE) -> float:
    """``B BG`` (N m/rad): buoyancy times the CB's height above the CG (z down: ``-z_CB``)."""
    hull = get_vehicle(vehicle).hull
    return hull.buoyancy * -hull.center_of_buoyancy[2]


def control_point(vehicle: VehicleSpec | str = DEFAULT_VEHICLE) -> tuple[float, float, float]:
    """Where the inputs ``(u_U, u_V)`` act (m, body frame): the ideal-wrench point, else the
    first azimuth unit's axis."""
    spec = get_vehicle(vehicle)
    if spec.ideal_wrench is not None:
        return spec.ideal_wrench.point
    if spec.azimuth_units:
        return spec.azimuth_units[0].axis_point
    raise ValueError(f"vehicle {spec.name!r} has neither an ideal-wrench point nor a unit")


def force_map_3dof(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE, point: tuple[float, float, float] | None = None
) -> np.ndarray:
    """``T`` (3x2): generalized (X, Z, M) force of a body force ``(u_U, u_V)`` at ``point``
    (default :func:`control_point`)."""
    x_a, _, z_a = control_point(vehicle) if point is None else point
    return np.array([[1.0, 0.0], [0.0, 1.0], [z_a, -x_a]])


def hover_linear_model(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE, point: tuple[float, float, float] | None = None
) -> LinearModel:
    """The analytic linear model about hover (see the module docstring for the derivation)."""
    m3 = mass_matrix_3dof(vehicle)
    d3 = damping_matrix_3dof(vehicle)
    g3 = np.diag([0.0, 0.0, pitch_stiffness(vehicle)])
    m_inv = np.linalg.inv(m3)
    a = np.zeros((6, 6))
    a[:3, 3:] = np.eye(3)
    a[3:, :3] = -m_inv @ g3
    a[3:, 3:] = -m_inv @ d3
    b = np.zeros((6, 2))
    b[3:, :] = m_inv @ force_map_3dof(vehicle, point)
    return LinearModel(A=a, B=b)


def thrust_direction_input(model: LinearModel, alpha: float) -> np.ndarray:
    """Input column ``b(alpha) = B [cos alpha, sin alpha]`` of a unit thrust at angle alpha."""
    return model.B @ np.array([np.cos(alpha), np.sin(alpha)])


def position_output_matrix() -> np.ndarray:
    """``C`` selecting ``[X, Z]`` from the state (for transmission zeros)."""
    c = np.zeros((2, 6))
    c[0, 0] = c[1, 1] = 1.0
    return c


def transmission_zeros(model: LinearModel) -> np.ndarray:
    """Finite transmission zeros from ``[u_U, u_V]`` to ``[X, Z]`` (a square 2x2 system).

    Computed as the finite generalized eigenvalues of the Rosenbrock pencil
    ``[[A, B], [C, 0]] - s [[I, 0], [0, 0]]``.
    """
    c = position_output_matrix()
    n, m = model.B.shape
    p = c.shape[0]
    pencil_a = np.block([[model.A, model.B], [c, np.zeros((p, m))]])
    pencil_e = np.block([[np.eye(n), np.zeros((n, m))], [np.zeros((p, n + m))]])
    eig = scipy.linalg.eigvals(pencil_a, pencil_e)
    return np.sort_complex(eig[np.isfinite(eig)])
