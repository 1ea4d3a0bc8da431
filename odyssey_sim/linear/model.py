"""Analytic continuous-time linear models of a vehicle about its equilibrium.

:func:`hover_linear_model` is the paper's 3-DOF (surge, heave, pitch) model, derived below;
:func:`six_dof_linear_model` / :func:`dof_linear_model` give any held DOFs (e.g. a surface
vessel's horizontal ``(X, Y, psi)``, :func:`horizontal_linear_model`) with the generalized
forces as inputs, and :func:`thruster_input_matrix` maps every thruster's thrust at given unit
angles to those forces (documented on the function).

State ``x = [X, Z, theta, Xdot, Zdot, thetadot]`` and inputs ``u = [u_U, u_V]`` (body-frame
force at the assembly axis), as fixed in :mod:`odyssey_sim.conventions`. Linearizing Fossen's
equations about hover (``nu = 0``, ``theta = 0``, neutral buoyancy; the quadratic drag, the
Coriolis/Munk terms and the fin lift are all second order there and drop out)::

    M3 qddot + D3 qdot + G3 q = T u,        q = [X, Z, theta]

    M3 = (M_RB + M_A)[u,w,q]   = [[m - X_udot, 0, 0], [0, m - Z_wdot, -Z_qdot],
                                   [0, -M_wdot, I_yy - M_qdot]]
    D3 = D[u,w,q]              = [[-X_u, 0, 0], [0, -Z_w, -Z_q], [0, -M_w, -M_q]]  (see below)
    G3 = diag(0, 0, B BG)      (hydrostatic pitch stiffness, buoyancy B at the CB a height BG
                                above the CG; none in surge or heave)
    T  = [[1, 0], [0, 1], [z_a, -x_a]]   (moment r_a x F about y for F = (u_U, 0, u_V) applied
                                          at r_a: the ideal-wrench point or a unit's axis)

so ``A = [[0, I], [-M3^-1 G3, -M3^-1 D3]]`` and ``B = [[0], [M3^-1 T]]``. The thrust of the
vectored pair at assembly angle ``alpha`` enters as ``B @ [cos alpha, sin alpha] * u_t``.

Damping: the derivative at rest sees only the plant's physical linear damping ``D_L`` (the
quadratic drag is second order), which is what a finite-difference identification of the plant
measures (``damping="plant"``). A linear design model that dropped the drag would be nearly
undamped, so by default (``damping="design"``) ``D_L`` is replaced by the hull's
``design_damping``: ``D_L`` plus the describing-function equivalent of the drag at the
vehicle's working amplitudes (:mod:`odyssey_sim.vehicles.drag`; the paper's "representative"
model, its lightly damped pitch mode). Controllers, estimators and predictions use that one.

Every coefficient comes from the vehicle description
(:class:`~odyssey_sim.vehicles.spec.VehicleSpec`). This module needs no MuJoCo: controllers
import it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from odyssey_sim.conventions import INPUT_NAMES, STATE_NAMES
from odyssey_sim.errors import InputError
from odyssey_sim.validation import choice
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.vehicles.spec import DOF_NAMES, VehicleSpec, rotate_about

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


#: The two linear dampings a model can be built with (module docstring).
DAMPING_CHOICES = ("design", "plant")


def damping_matrix_6dof(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE, damping: str = "design"
) -> np.ndarray:
    """The 6x6 linear damping: the hull's ``design_damping`` (``"design"``) or the plant's
    ``D_L``, its derivative at rest (``"plant"``)."""
    hull = get_vehicle(vehicle).hull
    if choice(damping, "damping", DAMPING_CHOICES) == "plant":
        return hull.linear_damping_matrix()
    return hull.design_damping_matrix()


def damping_matrix_3dof(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE, damping: str = "design"
) -> np.ndarray:
    """``D3`` (3x3): the linear damping in (surge, heave, pitch), as :func:`damping_matrix_6dof`."""
    return damping_matrix_6dof(vehicle, damping)[np.ix_(_LONGITUDINAL, _LONGITUDINAL)]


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
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    point: tuple[float, float, float] | None = None,
    damping: str = "design",
) -> LinearModel:
    """The analytic linear model about hover (see the module docstring for the derivation and
    for ``damping``)."""
    m3 = mass_matrix_3dof(vehicle)
    d3 = damping_matrix_3dof(vehicle, damping)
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


# ---- any held DOFs, any actuator layout (several units, surface vessels) ----------
#: Generalized force names of the DOFs (:data:`~odyssey_sim.vehicles.spec.DOF_NAMES` order).
FORCE_NAMES: dict[str, str] = {"X": "X", "Y": "Y", "Z": "Z", "phi": "K", "theta": "M", "psi": "N"}


def _dof_indices(dofs: Sequence[str]) -> list[int]:
    idx = []
    for d in dofs:
        if d not in DOF_NAMES:
            raise InputError(f"dofs must be among {DOF_NAMES}, got {tuple(dofs)!r}", "dofs")
        idx.append(DOF_NAMES.index(d))
    if not idx or len(set(idx)) != len(idx):
        raise InputError(f"dofs must be distinct and non-empty, got {tuple(dofs)!r}", "dofs")
    return idx


def restoring_matrix_6dof(vehicle: VehicleSpec | str = DEFAULT_VEHICLE) -> np.ndarray:
    """Linear hydrostatic restoring ``G`` (6x6) about the equilibrium, ``g(eta) = G eta``.

    A surface vessel's waterplane matrix (:class:`~odyssey_sim.vehicles.spec.Hull`), plus the
    submerged buoyancy ``B`` at ``r_b = (x_b, y_b, z_b)`` with ``B = W``: to first order in the
    Euler angles the body-frame buoyancy is ``B (theta, -phi, -1)`` (z down), whose moment
    ``r_b x f_b`` gives ``G_44 = G_55 = -z_b B`` (``B BG`` for a CB ``BG`` above the CG),
    ``G_64 = x_b B`` and ``G_65 = y_b B`` (Fossen 2021, eq. 4.17 with ``r_g = 0``).
    """
    hull = get_vehicle(vehicle).hull
    g = hull.restoring_matrix()
    x_b, y_b, z_b = hull.center_of_buoyancy
    b = hull.buoyancy
    g[3, 3] += -z_b * b
    g[4, 4] += -z_b * b
    g[5, 3] += x_b * b
    g[5, 4] += y_b * b
    return g


def six_dof_linear_model(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE, damping: str = "design"
) -> LinearModel:
    """The 12-state linear model about the equilibrium (hover, or floating at the design draft).

    ``x = [eta; eta_dot]`` with ``eta = [X, Y, Z, phi, theta, psi]``, inputs the generalized
    body forces ``tau = [X, Y, Z, K, M, N]`` at the CG. At rest and upright ``J(eta) = I`` and
    the quadratic drag, Coriolis/Munk terms and fin lift are second order, so::

        M eta_ddot + D_L eta_dot + G eta = tau,    M = M_RB + M_A (6x6, every coupling kept)

    ``A = [[0, I], [-M^-1 G, -M^-1 D]]``, ``B = [[0], [M^-1]]``, ``G`` from
    :func:`restoring_matrix_6dof`, ``D`` from :func:`damping_matrix_6dof` (``D_L`` itself for
    ``damping="plant"``).
    """
    hull = get_vehicle(vehicle).hull
    m_inv = np.linalg.inv(hull.rigid_body_mass_matrix() + hull.added_mass_matrix())
    a = np.zeros((12, 12))
    a[:6, 6:] = np.eye(6)
    a[6:, :6] = -m_inv @ restoring_matrix_6dof(vehicle)
    a[6:, 6:] = -m_inv @ damping_matrix_6dof(vehicle, damping)
    b = np.zeros((12, 6))
    b[6:, :] = m_inv
    names = DOF_NAMES + tuple(f"{d}dot" for d in DOF_NAMES)
    return LinearModel(A=a, B=b, state_names=names, input_names=tuple(FORCE_NAMES.values()))


def dof_linear_model(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    dofs: Sequence[str] | None = None,
    damping: str = "design",
) -> LinearModel:
    """The linear model of the held DOFs ``dofs`` (default the vehicle's ``held_dofs``).

    The rows and columns of :func:`six_dof_linear_model` for ``x = [q; q_dot]``,
    ``q = eta[dofs]``, and inputs the generalized forces of those DOFs. It is the exact
    derivative at the equilibrium with the other DOFs *free and at rest* (``M^-1`` is the
    full 6x6 inverse, then restricted), which with ``damping="plant"`` is what a
    finite-difference identification of the plant measures; it neglects the other DOFs' later
    motion (for a surface vessel roll is coupled to sway through ``M_A``: a 0.05 % effect for
    CSAD). For Odyssey IV's
    ``(X, Z, theta)`` it equals :func:`hover_linear_model`'s state part, since ``M_A`` does
    not couple the longitudinal DOFs to the lateral ones.
    """
    spec = get_vehicle(vehicle)
    dofs = tuple(spec.held_dofs if dofs is None else dofs)
    idx = _dof_indices(dofs)
    full = six_dof_linear_model(spec, damping)
    states = idx + [6 + i for i in idx]
    a = full.A[np.ix_(states, states)]
    b = full.B[np.ix_(states, idx)]
    names = tuple(dofs) + tuple(f"{d}dot" for d in dofs)
    return LinearModel(A=a, B=b, state_names=names, input_names=tuple(FORCE_NAMES[d] for d in dofs))


def horizontal_linear_model(
    vehicle: VehicleSpec | str = "csad", damping: str = "design"
) -> LinearModel:
    """The horizontal (surge, sway, yaw) model of a surface vessel: ``dofs = (X, Y, psi)``.

    ``x = [X, Y, psi, Xdot, Ydot, psidot]``, inputs ``[X, Y, N]`` (N, N, N m) at the CG.
    """
    return dof_linear_model(vehicle, ("X", "Y", "psi"), damping)


def unit_angles_tuple(
    vehicle: VehicleSpec, angles: Mapping[str, float] | Sequence[float] | float | None
) -> tuple[float, ...]:
    """Every azimuth unit's angle (rad) from a mapping by name, a sequence in unit order, one
    number for all, or ``None`` (all 0)."""
    k = len(vehicle.azimuth_units)
    if angles is None:
        return (0.0,) * k
    if isinstance(angles, Mapping):
        unknown = sorted(set(angles) - {u.name for u in vehicle.azimuth_units})
        if unknown:
            raise InputError(f"angles: no azimuth unit named {unknown[0]!r}", "angles")
        return tuple(float(angles.get(u.name, 0.0)) for u in vehicle.azimuth_units)
    if isinstance(angles, (int, float)) and not isinstance(angles, bool):
        return (float(angles),) * k
    out = tuple(float(a) for a in angles)
    if len(out) != k:
        raise InputError(f"angles: {len(out)} values for {k} azimuth units", "angles")
    return out


def thruster_geometry(
    vehicle: VehicleSpec | str, angles: Mapping[str, float] | Sequence[float] | float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame position (m, from the CG) and thrust direction of every thruster, ``(m, 3)``
    each, in :attr:`~odyssey_sim.vehicles.spec.VehicleSpec.all_thrusters` order, with each
    unit at its angle: a unit's thruster sits at ``p_u + R(alpha) r`` and pushes along
    ``R(alpha) d`` (``R`` the rotation by the unit angle about its axis, Rodrigues)."""
    spec = get_vehicle(vehicle)
    alphas = unit_angles_tuple(spec, angles)
    pos, dirs = [], []
    for unit, alpha in zip(spec.azimuth_units, alphas, strict=True):
        for t in unit.thrusters:
            pos.append(np.asarray(unit.axis_point) + rotate_about(unit.axis, alpha, t.position))
            dirs.append(rotate_about(unit.axis, alpha, t.direction))
    for t in spec.fixed_thrusters:
        pos.append(np.asarray(t.position, dtype=float))
        dirs.append(np.asarray(t.direction, dtype=float))
    return np.array(pos).reshape(-1, 3), np.array(dirs).reshape(-1, 3)


def thruster_input_matrix(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    dofs: Sequence[str] | None = None,
    angles: Mapping[str, float] | Sequence[float] | float | None = None,
) -> np.ndarray:
    """``T`` (len(dofs) x m): generalized forces of ``dofs`` per newton of thrust *command* of
    each thruster (columns in ``all_thrusters`` order), the units at ``angles``.

    Thruster ``j`` at body position ``r_j`` pushing along the unit vector ``d_j`` with gain
    ``k_j`` (delivered = ``k_j`` x command, in steady state) gives the body wrench
    ``k_j [d_j; r_j x d_j]`` at the CG; at the equilibrium attitude the body axes are the
    inertial ones, so that wrench *is* the generalized force of ``eta = [X, Y, Z, phi, theta,
    psi]`` (force rows X, Y, Z; moment rows K, M, N), and the rows of ``dofs`` are kept::

        tau_dofs = T(alpha) f,      T[:, j] = k_j [d_j; r_j x d_j][dofs]

    With :func:`dof_linear_model` the thrusters' input matrix is ``B @ T`` when the thrust has
    no moment on the other, free DOFs; :func:`dof_thruster_input` is the exact one. ``dofs``
    defaults to the vehicle's held DOFs; ``angles`` as in :func:`unit_angles_tuple`.
    """
    spec = get_vehicle(vehicle)
    idx = _dof_indices(spec.held_dofs if dofs is None else dofs)
    pos, dirs = thruster_geometry(spec, angles)
    gains = np.array([t.gain for t in spec.all_thrusters])
    wrench = np.vstack((dirs.T, np.cross(pos, dirs).T)) * gains  # (6, m)
    return wrench[idx, :]


def dof_thruster_input(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    dofs: Sequence[str] | None = None,
    angles: Mapping[str, float] | Sequence[float] | float | None = None,
) -> np.ndarray:
    """Input matrix (2n x m) of the thrusters for :func:`dof_linear_model`'s state.

    ``[0; (M^-1)[dofs, :] T_6(alpha)]`` with ``T_6`` the full 6-row
    :func:`thruster_input_matrix`: a thrust's moment on a DOF that is not held still
    accelerates the held ones through the couplings of ``M`` (CSAD's pods hang 0.133 m below
    the CG, so sway thrust rolls the hull, and the sway-roll added mass feeds 1.7 % of that
    back into sway). Exact at the equilibrium, as :func:`dof_linear_model` is.
    """
    spec = get_vehicle(vehicle)
    dofs = tuple(spec.held_dofs if dofs is None else dofs)
    idx = _dof_indices(dofs)
    m_inv = six_dof_linear_model(spec).B[6:, :]
    t6 = thruster_input_matrix(spec, DOF_NAMES, angles)
    b = np.zeros((2 * len(idx), t6.shape[1]))
    b[len(idx) :, :] = m_inv[idx, :] @ t6
    return b
