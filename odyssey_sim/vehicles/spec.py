"""A vehicle as data: hull coefficients, geometry and actuator layout.

Everything downstream is generated from a :class:`VehicleSpec` — the MJCF model
(:mod:`odyssey_sim.plant.mjcf`), the hydrodynamics (:mod:`odyssey_sim.plant.hydrodynamics`), the
analytic linear model (:mod:`odyssey_sim.linear.model`), the recording's 3-D scene and the
metrics — so a new vehicle is a new description, not new simulator code.

Frames (:mod:`odyssey_sim.conventions`): every position and direction here is in the paper's
(Fossen) body frame, origin at the composite CG, ``x`` forward, ``y`` starboard, ``z`` down
(coefficients published about another reference point are moved here exactly by
:func:`hull_about_reference_point`; ``docs/vehicles.md``);
coefficients follow Fossen's signs through the matrices they build (``M_A`` and ``D_L`` are
the positive matrices of ``M_A nu_dot`` and ``D_L nu``, force ``= -D_L nu - diag(d) |nu| nu``).

Actuators
---------
* An :class:`AzimuthUnit` is a hinge about ``axis`` through ``axis_point``, turned by a velocity
  servo (rate limit, gains) and carrying one or more :class:`Thruster`\\ s. A unit thruster's
  ``position`` is relative to the unit's axis point and its ``direction`` is the thrust
  direction at unit angle 0; both rotate with the unit. The unit's angle is positive by the
  right-hand rule about ``axis``.
* A fixed :class:`Thruster` sits on the hull (``position`` from the CG).
* :class:`IdealWrench` is the paper's direct-LQR idealisation: a body wrench at a point with no
  azimuth dynamics. The plant gets its actuators only when a controller asks for them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from odyssey_sim.errors import InputError
from odyssey_sim.validation import finite_vector, positive_number, real_number

Vector3 = tuple[float, float, float]
Matrix3 = tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]
Matrix6 = tuple[tuple[float, ...], ...]
#: Fossen's DOF names, in the order of ``nu`` and of every 6x6 matrix's rows and columns.
AXIS_NAMES: tuple[str, ...] = ("surge", "sway", "heave", "roll", "pitch", "yaw")
#: Relative tolerance of the symmetry and definiteness checks. Entry ``(i, j)`` of a mass-like
#: matrix has the units of ``sqrt(M_ii M_jj)`` (kg, kg m, kg m^2), so it is compared with that
#: scale: the checks do not depend on the vehicle's size or the units mix of the DOFs.
REL_TOL = 1e-9


def _unit_vector(value: object, name: str) -> Vector3:
    v = np.array(finite_vector(value, name, 3))
    norm = float(np.linalg.norm(v))
    if norm < 1e-12:
        raise InputError(f"{name} must be a non-zero direction, got {value!r}", name)
    return tuple(float(c) for c in v / norm)  # type: ignore[return-value]


def _matrix6(value: object, name: str) -> Matrix6:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a 6x6 matrix, got {value!r}", name) from None
    if arr.shape != (6, 6) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite 6x6 matrix, got shape {arr.shape}", name)
    return tuple(tuple(float(c) for c in row) for row in arr)


def skew(r: object) -> np.ndarray:
    """Fossen's ``S(r)`` (2021 eq. 2.10): ``S(r) a = r x a``."""
    x, y, z = (float(c) for c in np.asarray(r, dtype=float))
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def transport(r: object) -> np.ndarray:
    """Fossen's system transformation matrix ``H(r) = [[I, S(r)^T], [0, I]]`` (2021 eq. 3.42).

    With ``r`` the position of point P from point O (body frame), the velocities satisfy
    ``nu_P = H(r) nu_O`` (``v_P = v_O + w x r``) and the wrenches ``tau_O = H(r)^T tau_P``; a
    matrix of ``M nu_dot``, ``D nu`` or ``G eta`` form about P is ``H(r)^T M_P H(r)`` about O.
    """
    h = np.eye(6)
    h[:3, 3:] = skew(r).T
    return h


def move_matrix(matrix: object, r: object) -> np.ndarray:
    """A 6x6 matrix given about point O expressed about point P, ``r`` = P's position from O:
    ``H(-r)^T M_O H(-r)`` (exact: ``nu_O = H(-r) nu_P``, ``tau_P = H(-r)^T tau_O``)."""
    h = transport(-np.asarray(r, dtype=float))
    return h.T @ np.asarray(matrix, dtype=float) @ h


def _entry_scale(matrix: np.ndarray) -> np.ndarray:
    """``sqrt(|M_ii M_jj|)``: the natural scale of entry ``(i, j)`` (at least 1e-300)."""
    d = np.sqrt(np.abs(np.diag(matrix)))
    return np.maximum(np.outer(d, d), 1e-300)


def _axis(i: int, n: int) -> str:
    return AXIS_NAMES[i] if n == 6 else "xyz"[i]


def check_symmetric(matrix: np.ndarray, name: str, field_name: str) -> None:
    """Raise :class:`InputError` naming the worst asymmetric entry of ``matrix`` (relative to
    the entry scale ``sqrt(M_ii M_jj)``, tolerance :data:`REL_TOL`)."""
    n = matrix.shape[0]
    rel = np.abs(matrix - matrix.T) / _entry_scale(matrix)
    i, j = np.unravel_index(int(np.argmax(rel)), rel.shape)
    if rel[i, j] > REL_TOL:
        i, j = min(i, j), max(i, j)
        raise InputError(
            f"{name} is not symmetric: entry [{i}, {j}] ({_axis(i, n)}-{_axis(j, n)}) = "
            f"{matrix[i, j]:.6g} but [{j}, {i}] = {matrix[j, i]:.6g} (difference "
            f"{rel[i, j]:.2g} of sqrt(M_ii M_jj), tolerance {REL_TOL:g})",
            field_name,
        )


def check_positive_definite(matrix: np.ndarray, name: str, field_name: str) -> None:
    """Raise :class:`InputError` unless the symmetric ``matrix`` is positive definite, naming a
    non-positive diagonal entry or the smallest eigenvalue of the diagonally scaled matrix
    ``S M S`` (``S = diag(M_ii^-1/2)``, scale-free) and the DOFs of its eigenvector."""
    n = matrix.shape[0]
    diag = np.diag(matrix)
    if diag.min() <= 0:
        i = int(np.argmin(diag))
        raise InputError(
            f"{name} is not positive definite: diagonal entry [{i}, {i}] ({_axis(i, n)}) = "
            f"{diag[i]:.6g} <= 0",
            field_name,
        )
    s = 1.0 / np.sqrt(diag)
    eig, vec = np.linalg.eigh(matrix * np.outer(s, s))
    if eig[0] <= REL_TOL:
        mode = vec[:, 0]
        dofs = ", ".join(
            f"{_axis(k, n)} {mode[k]:+.2f}" for k in np.argsort(-np.abs(mode))[:3] if mode[k]
        )
        raise InputError(
            f"{name} is not positive definite: the diagonally scaled matrix has eigenvalue "
            f"{eig[0]:.3g} (tolerance {REL_TOL:g}; 1 = uncoupled), mode ({dofs})",
            field_name,
        )


def _inertia(value: object) -> Vector3 | Matrix3:
    """A principal ``(I_xx, I_yy, I_zz)`` or a full symmetric 3x3 tensor about the CG, checked:
    positive definite and physical (each principal moment at most the sum of the others)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.shape not in ((3,), (3, 3)) or not np.all(np.isfinite(arr)):
        raise InputError(
            f"hull.inertia must be 3 moments (I_xx, I_yy, I_zz) or a finite 3x3 tensor about "
            f"the CG, got {value!r}",
            "hull.inertia",
        )
    tensor = np.diag(arr) if arr.ndim == 1 else arr
    check_symmetric(tensor, "hull.inertia", "hull.inertia")
    check_positive_definite(tensor, "hull.inertia", "hull.inertia")
    principal = np.linalg.eigvalsh(0.5 * (tensor + tensor.T))
    excess = 2 * principal.max() - principal.sum()
    if excess > REL_TOL * principal.sum():
        raise InputError(
            f"hull.inertia is not a rigid body's: principal moments {np.round(principal, 6)} "
            f"break the triangle inequality (the largest, {principal.max():.6g}, exceeds the "
            f"sum of the other two, {principal.sum() - principal.max():.6g})",
            "hull.inertia",
        )
    if arr.ndim == 1:
        return tuple(float(c) for c in arr)  # type: ignore[return-value]
    return tuple(tuple(float(c) for c in row) for row in arr)  # type: ignore[return-value]


@dataclass(frozen=True)
class Thruster:
    """One propeller: thrust ``f`` (N, signed) along ``direction`` at ``position``.

    Parameters
    ----------
    name : actuator name (unique in the vehicle).
    position : (m) body frame from the CG (fixed thruster) or from the unit's axis point.
    direction : thrust direction (unit vector; normalised here), at unit angle 0 for a unit's.
    max_thrust : ahead limit (N, > 0): the command is clipped to ``f <= max_thrust``;
        reversible propellers.
    time_constant : first-order force lag (s, >= 0; 0 = instantaneous).
    gain : delivered / commanded thrust in steady state (> 0).
    max_thrust_astern : astern limit (N, > 0): the command is clipped to
        ``f >= -max_thrust_astern``; ``None`` (default) the same as ``max_thrust`` (symmetric).
    """

    name: str
    position: Vector3
    direction: Vector3
    max_thrust: float
    time_constant: float = 0.0
    gain: float = 1.0
    max_thrust_astern: float | None = None

    def __post_init__(self) -> None:
        _check_name(self.name, "thruster name")
        object.__setattr__(
            self, "position", finite_vector(self.position, f"{self.name}.position", 3)
        )
        object.__setattr__(
            self, "direction", _unit_vector(self.direction, f"{self.name}.direction")
        )
        positive_number(self.max_thrust, f"{self.name}.max_thrust")
        positive_number(self.time_constant, f"{self.name}.time_constant", allow_zero=True)
        positive_number(self.gain, f"{self.name}.gain")
        if self.max_thrust_astern is not None:
            what = f"{self.name}.max_thrust_astern"
            try:
                astern = positive_number(self.max_thrust_astern, what)
            except InputError as exc:
                raise InputError(
                    f"{exc} (the astern limit in N, against max_thrust {self.max_thrust:g} N "
                    "ahead; None for the same)",
                    what,
                ) from None
            object.__setattr__(self, "max_thrust_astern", astern)

    @property
    def astern_limit(self) -> float:
        """The astern limit (N, > 0): ``max_thrust_astern``, or ``max_thrust`` when symmetric."""
        return self.max_thrust if self.max_thrust_astern is None else self.max_thrust_astern

    @property
    def thrust_scale(self) -> float:
        """The larger of the ahead and astern limits (N): the thruster's size, by which
        allocation weights and normalises its thrust."""
        return max(self.max_thrust, self.astern_limit)

    def limit_towards(self, sign: float) -> float:
        """The limit (N) a thrust command moving towards ``sign`` meets: ``max_thrust`` for
        ``sign > 0`` (ahead), the astern limit otherwise."""
        return self.max_thrust if sign > 0.0 else self.astern_limit


@dataclass(frozen=True)
class AzimuthUnit:
    """A rotating (azimuthing) assembly on a hinge, driven by a velocity servo.

    Parameters
    ----------
    name : unit (and hinge joint) name.
    axis_point : (m) a point of the hinge axis, body frame from the CG.
    axis : hinge axis direction (unit vector), body frame.
    thrusters : the thrusters it carries (positions relative to ``axis_point``).
    rate_limit : slew-rate limit of the drive (rad/s, > 0); the rate command is clipped to it.
    angle_range : ``(low, high)`` hard angle limit (rad), or ``None`` for a slip ring (no limit).
    mass : (kg) part of the vehicle mass; centre on the axis at ``axis_point``.
    inertia_axial : (kg m^2) about the axis.
    inertia_transverse : (kg m^2) about the two transverse axes (equal: symmetric about the
        axis, so the composite inertia does not change with the unit angle).
    servo_kv : velocity-servo gain (N m s). servo_kp : position-loop gain (1/s) used when the
        command carries an angle reference.
    """

    name: str
    axis_point: Vector3
    axis: Vector3
    thrusters: tuple[Thruster, ...]
    rate_limit: float
    angle_range: tuple[float, float] | None = None
    mass: float = 1.0
    inertia_axial: float = 0.01
    inertia_transverse: float = 0.01
    servo_kv: float = 1.0
    servo_kp: float = 10.0

    def __post_init__(self) -> None:
        _check_name(self.name, "azimuth unit name")
        object.__setattr__(
            self, "axis_point", finite_vector(self.axis_point, f"{self.name}.axis_point", 3)
        )
        object.__setattr__(self, "axis", _unit_vector(self.axis, f"{self.name}.axis"))
        object.__setattr__(self, "thrusters", tuple(self.thrusters))
        if not self.thrusters or not all(isinstance(t, Thruster) for t in self.thrusters):
            raise InputError(f"azimuth unit {self.name!r} needs at least one Thruster")
        positive_number(self.rate_limit, f"{self.name}.rate_limit")
        if self.angle_range is not None:
            low, high = finite_vector(self.angle_range, f"{self.name}.angle_range", 2)
            if not low < high:
                raise InputError(f"{self.name}.angle_range must have low < high, got {low, high}")
            object.__setattr__(self, "angle_range", (low, high))
        for attr in ("mass", "inertia_axial", "inertia_transverse", "servo_kv", "servo_kp"):
            positive_number(getattr(self, attr), f"{self.name}.{attr}")

    @property
    def max_total_thrust(self) -> float:
        """Sum of the unit's ahead thrust limits (N)."""
        return float(sum(t.max_thrust for t in self.thrusters))

    @property
    def max_total_astern(self) -> float:
        """Sum of the unit's astern thrust limits (N, > 0): the bound of a negative unit
        thrust."""
        return float(sum(t.astern_limit for t in self.thrusters))


@dataclass(frozen=True)
class ControlFin:
    """A control fin (rudder, stern plane) whose commanded angle is the actuator input.

    The fin turns to its commanded angle ``delta`` (rad, clipped to ``+-max_angle``) through a
    first-order servo lag ``time_constant`` (s, > 0: the angle is a state). The flow it meets
    is the hull's at ``Hull.flow_point`` (Fossen's form: the speed in the fin's plane, not the
    fin's own local velocity; the hull's damping carries the fin's share of the rotational
    damping): with ``n`` = ``lift_axis`` and ``U_f^2 = u_P^2 + (v_P . n)^2`` (the plane of the
    hull axis ``x`` and ``n``) the fin makes the lift ``1/2 rho area lift_slope U_f^2 delta``
    along ``n`` and the drag ``1/2 rho area drag_coefficient U_f^2 delta^2`` along ``-x``, both
    at ``position`` (m from the CG; moment ``r x F``). Nothing at zero speed.

    Parameters
    ----------
    name : actuator name (unique in the vehicle).
    position : (m) where the fin force acts, body frame from the CG.
    lift_axis : the direction of the lift for a positive angle (unit vector; normalised).
    area : S (m^2) of the fin (a pair: both).
    lift_slope : ``C_L_delta`` (1/rad).
    max_angle : |angle| limit (rad, > 0).
    time_constant : servo lag (s, > 0).
    drag_coefficient : coefficient of ``delta^2`` in the fin's drag (1/rad^2, default 0).
    """

    name: str
    position: Vector3
    lift_axis: Vector3
    area: float
    lift_slope: float
    max_angle: float
    time_constant: float
    drag_coefficient: float = 0.0

    def __post_init__(self) -> None:
        _check_name(self.name, "control fin name")
        object.__setattr__(
            self, "position", finite_vector(self.position, f"{self.name}.position", 3)
        )
        object.__setattr__(
            self, "lift_axis", _unit_vector(self.lift_axis, f"{self.name}.lift_axis")
        )
        if abs(self.lift_axis[0]) > 1e-9:
            raise InputError(
                f"{self.name}.lift_axis must be normal to the hull axis x, got {self.lift_axis}",
                f"{self.name}.lift_axis",
            )
        positive_number(self.area, f"{self.name}.area")
        positive_number(self.lift_slope, f"{self.name}.lift_slope")
        real_number(self.max_angle, f"{self.name}.max_angle", low=1e-9, high=math.pi / 2)
        positive_number(self.time_constant, f"{self.name}.time_constant")
        positive_number(self.drag_coefficient, f"{self.name}.drag_coefficient", allow_zero=True)


@dataclass(frozen=True)
class Propeller:
    """A propeller whose shaft speed ``n`` (rpm) is the actuator input; the thrust depends on
    the speed through the advance ratio (Fossen's REMUS 100 propeller).

    The shaft speed follows its command (clipped to ``+-max_rpm``) through a first-order lag
    ``time_constant`` (s, > 0). With ``n_s = n / 60`` (rev/s), the advance speed ``V_a = (1 -
    wake_fraction) U`` (``U`` the relative speed at ``Hull.flow_point``) and ``J = V_a / (n_s
    D)``, the open-water coefficients are linear in ``J``: ``K_T = thrust_coefficient +
    thrust_slope J``, ``K_Q = torque_coefficient + torque_slope J``. Ahead (``n > 0``) the
    thrust is ``T = rho D^4 K_T n_s^2 = rho D^4 (K_T0 |n_s| n_s + slope (V_a / D) |n_s|)``
    and the torque ``Q = rho D^5 K_Q n_s^2`` likewise; astern (``n <= 0``) the ``J = 0``
    coefficients alone (``rho D^4 K_T0 |n_s| n_s``). The hull gets the force ``(1 -
    thrust_deduction) T`` along ``direction`` at ``position`` and the moment ``torque_factor
    Q`` about ``direction`` (the shaft torque's reaction; signed by the propeller's sense of
    rotation, and a fraction where the published model scales it).

    Parameters
    ----------
    name : actuator name. position : (m) from the CG. direction : thrust direction (unit).
    diameter : D (m). thrust_coefficient, thrust_slope : ``K_T0``, ``dK_T/dJ``.
    torque_coefficient, torque_slope : ``K_Q0``, ``dK_Q/dJ``.
    max_rpm : |shaft speed| limit (rpm, > 0). time_constant : shaft-speed lag (s, > 0).
    wake_fraction : w of ``V_a = (1 - w) U``. thrust_deduction : t of ``(1 - t) T``.
    torque_factor : the moment on the hull per unit of ``Q`` about ``direction``.
    """

    name: str
    position: Vector3
    direction: Vector3
    diameter: float
    thrust_coefficient: float
    thrust_slope: float
    torque_coefficient: float
    torque_slope: float
    max_rpm: float
    time_constant: float
    wake_fraction: float = 0.0
    thrust_deduction: float = 0.0
    torque_factor: float = 1.0

    def __post_init__(self) -> None:
        _check_name(self.name, "propeller name")
        object.__setattr__(
            self, "position", finite_vector(self.position, f"{self.name}.position", 3)
        )
        object.__setattr__(
            self, "direction", _unit_vector(self.direction, f"{self.name}.direction")
        )
        positive_number(self.diameter, f"{self.name}.diameter")
        positive_number(self.thrust_coefficient, f"{self.name}.thrust_coefficient")
        for attr in ("thrust_slope", "torque_slope", "torque_factor"):
            real_number(getattr(self, attr), f"{self.name}.{attr}")
        positive_number(self.torque_coefficient, f"{self.name}.torque_coefficient", allow_zero=True)
        positive_number(self.max_rpm, f"{self.name}.max_rpm")
        positive_number(self.time_constant, f"{self.name}.time_constant")
        for attr in ("wake_fraction", "thrust_deduction"):
            real_number(getattr(self, attr), f"{self.name}.{attr}", low=0.0, high=0.99)

    def thrust(self, rpm: float, speed: float, rho: float) -> tuple[float, float]:
        """``((1 - t) T, Q)`` (N, N m) at shaft speed ``rpm`` and relative speed ``speed``
        (m/s) in water of density ``rho`` (kg/m^3): the formula of the class docstring."""
        n = rpm / 60.0
        d = self.diameter
        va = (1.0 - self.wake_fraction) * speed
        if n > 0:
            kt = self.thrust_coefficient * abs(n) * n + self.thrust_slope * (va / d) * abs(n)
            kq = self.torque_coefficient * abs(n) * n + self.torque_slope * (va / d) * abs(n)
        else:
            kt = self.thrust_coefficient * abs(n) * n
            kq = self.torque_coefficient * abs(n) * n
        return (1.0 - self.thrust_deduction) * rho * d**4 * kt, rho * d**5 * kq


@dataclass(frozen=True)
class IdealWrench:
    """The idealised body wrench ``[X, Y, Z, K, M, N]`` (N, N m) at ``point`` (direct LQR).

    It has the thrusters' ``time_constant`` and ``gain`` ("apply to all actuators") and
    per-axis limits ``force_limit`` (N) and ``moment_limit`` (N m).
    """

    point: Vector3
    force_limit: float
    moment_limit: float
    time_constant: float = 0.0
    gain: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", finite_vector(self.point, "ideal_wrench.point", 3))
        positive_number(self.force_limit, "ideal_wrench.force_limit")
        positive_number(self.moment_limit, "ideal_wrench.moment_limit")
        positive_number(self.time_constant, "ideal_wrench.time_constant", allow_zero=True)
        positive_number(self.gain, "ideal_wrench.gain")


@dataclass(frozen=True)
class PointLoad:
    """A constant force fixed in the inertial frame acting at a body point: e.g. a payload's
    weight ``(0, 0, m_p g)`` at its location (Fossen's Otter, ``g_0``).

    ``position`` (m) body frame from the CG (it turns with the hull); ``force`` (N) in the
    inertial frame (``X`` forward, ``Y`` starboard, ``Z`` down: a weight is ``+Z``). The plant
    applies ``R^T force`` at ``position``, exactly at every attitude.
    """

    position: Vector3
    force: Vector3

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", finite_vector(self.position, "load.position", 3))
        object.__setattr__(self, "force", finite_vector(self.force, "load.force", 3))


@dataclass(frozen=True)
class CrossFlowStrips:
    """Strip-theory cross-flow drag on the hull (Fossen's ``crossFlowDrag``): a sum over
    strips at body stations ``x_i`` (m, from the CG) on a line at height ``z`` (m, from the
    CG, body frame, ``z`` down) with coefficients ``k_i`` (N s^2/m^2, e.g. ``1/2 rho T C_D
    dx``).

    Each strip meets the local sway velocity ``v_i = v_r + x_i r - z p`` (``(nu_r + w x r_i)_y``
    at ``r_i = (x_i, 0, z)``) and makes the sway force ``Y_i = -k_i |v_i| v_i`` at ``r_i``: its
    moments about the CG are ``K_i = -z Y_i`` and ``N_i = x_i Y_i``. The strips are the
    quadrature of the integral over the hull length: the points and weights are the
    description's (Fossen's are ``n + 1`` equal strips of ``L/n`` from ``-L/2`` to ``L/2``).
    """

    stations: tuple[float, ...]
    coefficients: tuple[float, ...]
    z: float = 0.0

    def __post_init__(self) -> None:
        stations = tuple(float(c) for c in self.stations)
        coefficients = tuple(float(c) for c in self.coefficients)
        if not stations or len(stations) != len(coefficients):
            raise InputError(
                f"cross_flow needs one coefficient per station, got {len(stations)} stations "
                f"and {len(coefficients)} coefficients",
                "hull.cross_flow",
            )
        finite_vector(stations, "cross_flow.stations", len(stations))
        for k in coefficients:
            positive_number(k, "cross_flow.coefficients", allow_zero=True)
        real_number(self.z, "cross_flow.z")
        object.__setattr__(self, "stations", stations)
        object.__setattr__(self, "coefficients", coefficients)
        object.__setattr__(self, "z", float(self.z))


@dataclass(frozen=True)
class FinPair:
    """A horizontal fin pair at ``x`` (m) of planform ``area`` S (m^2, both fins).

    On the local cross-flow ``w_f = w_r - x q`` it makes the heave force ``-1/2 rho S (C_La
    |u_r| + C_D |w_f|) w_f``: lift (zero at hover, no axial flow) plus the plates' cross-flow
    drag ``drag_coefficient`` ``C_D`` (default 0: none), both acting at the fin station, so
    their pitch moment is ``-x`` times the force. ``roll_drag`` ``k`` (N m s^2, default 0:
    none) is the same plates' drag when the hull rolls, ``K = -k |p| p`` (the cross-flow ``p y``
    at span station ``y``, integrated over the span:
    :func:`~odyssey_sim.vehicles.drag.rotating_plate_drag`).
    """

    x: float
    area: float
    lift_slope: float
    aspect_ratio: float
    drag_coefficient: float = 0.0
    roll_drag: float = 0.0

    def __post_init__(self) -> None:
        real_number(self.x, "fin.x")
        positive_number(self.area, "fin.area", allow_zero=True)
        positive_number(self.lift_slope, "fin.lift_slope", allow_zero=True)
        positive_number(self.aspect_ratio, "fin.aspect_ratio")
        positive_number(self.drag_coefficient, "fin.drag_coefficient", allow_zero=True)
        positive_number(self.roll_drag, "fin.roll_drag", allow_zero=True)


@dataclass(frozen=True)
class HullLiftDrag:
    """Lift and drag of the hull with the angle of attack in the ``x``-``z`` plane (Fossen's
    ``forceLiftDrag``, a slender body as a wing of low aspect ratio; Beard and McLain 2012).

    At the hull's flow point (``Hull.flow_point``) the relative velocity ``(u, v, w)`` gives
    the angle of attack ``alpha = atan2(w, u)`` and the speed ``U = |(u, v, w)|``; with
    ``C_L = lift_slope alpha`` and ``C_D = drag_coefficient + induced_drag C_L^2`` the lift
    ``L = 1/2 rho U^2 area C_L`` and drag ``D = 1/2 rho U^2 area C_D`` act in the flow axes and
    become the body force ``X = -cos(alpha) D + sin(alpha) L``, ``Z = -sin(alpha) D -
    cos(alpha) L`` at the flow point (its moment about the CG is ``r_P x F``).
    :meth:`wing` derives the lift slope and the induced-drag factor from a span and an area.
    """

    area: float
    lift_slope: float
    drag_coefficient: float
    induced_drag: float = 0.0

    def __post_init__(self) -> None:
        positive_number(self.area, "lift_drag.area")
        for attr in ("lift_slope", "drag_coefficient", "induced_drag"):
            positive_number(getattr(self, attr), f"lift_drag.{attr}", allow_zero=True)

    @classmethod
    def wing(
        cls, span: float, area: float, drag_coefficient: float, oswald: float = 0.7
    ) -> HullLiftDrag:
        """A wing of ``span`` b (m) and ``area`` S (m^2): aspect ratio ``AR = b^2 / S``, lift
        slope ``pi AR / (1 + sqrt(1 + (AR / 2)^2))`` and induced drag ``C_L^2 / (pi e AR)``
        (``e`` the Oswald efficiency ``oswald``)."""
        positive_number(span, "lift_drag.span")
        positive_number(area, "lift_drag.area")
        positive_number(oswald, "lift_drag.oswald")
        ar = span**2 / area
        slope = math.pi * ar / (1 + math.sqrt(1 + (ar / 2) ** 2))
        return cls(area, slope, drag_coefficient, 1 / (math.pi * oswald * ar))


@dataclass(frozen=True)
class Hull:
    """Rigid-body and hydrodynamic coefficients of the hull (SI, Fossen body frame at the CG).

    ``inertia`` is the composite (hull + units) inertia about the CG: the principal moments
    ``(I_xx, I_yy, I_zz)`` or the full symmetric tensor ``I_g`` (3x3, Fossen's
    ``[[I_x, -I_xy, -I_xz], ...]``, products of inertia allowed); it must be a rigid body's
    (positive, each principal moment at most the sum of the other two). ``added_mass``
    ``M_A`` and ``linear_damping`` ``D_L`` are 6x6; ``quadratic_damping`` the diagonal ``d``
    of ``diag(d)|nu|nu``; ``buoyancy`` ``B`` (N) acts up at ``center_of_buoyancy``;
    ``length``/``diameter`` give the visual ellipsoid of a submerged hull (a surface vessel
    gives ``length``, ``beam`` and ``draft`` instead, ``diameter`` may then be left out).
    Coefficients published about another reference point: :func:`hull_about_reference_point`.

    Model form
    ----------
    * ``coriolis`` (default True): the rigid-body and added-mass Coriolis-centripetal terms
      ``C_RB(nu) nu + C_A(nu_r) nu_r``. ``False`` is Fossen's *linear low-speed* (DP) model
      ``M nu_dot + D nu_r + G eta = tau`` (the supply vessel, the semi-submersible): the
      plant then removes the rigid-body terms MuJoCo computes and the Munk terms, keeping
      the added mass as inertia (unlike ``HydroSwitches(added_mass=False)``).
    * ``restoring_point`` (m, from the CG): the point whose heave ``G`` measures and about
      which ``G eta`` acts (a linear model given about a reference point CO other than the
      CG). ``restoring_matrix()`` is its exact linearization about the CG, ``H^T G H``.
    * ``loads``: world-fixed forces at body points (:class:`PointLoad`), e.g. a payload's
      weight that the published model adds on top of its restoring matrix.
    * ``cross_flow``: strip-theory cross-flow drag in sway and yaw (:class:`CrossFlowStrips`,
      Fossen's ``crossFlowDrag``), on top of ``D_L`` and ``d`` (off with the damping).

    Flow-dependent terms (all read the relative velocity ``nu_P`` of one body point, the
    **flow point** ``flow_point`` P, m from the CG: the point a published model writes them
    about, e.g. Fossen's CO; :func:`hull_about_reference_point` sets it to CO):

    * ``speed_damping`` ``D_U`` (6x6, ``D nu`` form about the CG) and ``speed_damping_decay``
      ``k`` (s/m): the linear damping ``exp(-k U) D_U nu_r`` on top of ``D_L``, ``U = |v_P|``
      the relative speed at P (Fossen's REMUS 100: the surge and sway parts of ``D`` scaled by
      ``exp(-3 U)``, linear damping that fades where the quadratic drag and lift take over).
    * ``lift_drag``: hull lift and drag with the angle of attack at P
      (:class:`HullLiftDrag`, off with the damping).
    * ``munk_mask`` (6x6 of weights, 1 keeps an entry): the added-mass Coriolis-centripetal
      matrix is formed as Fossen's ``C_A = m2c(M_A^P, nu_P)`` about P (``M_A^P`` the added
      mass moved there exactly) and multiplied entry by entry by the mask before it acts
      (its wrench moved back to the CG). Fossen zeroes eight entries for REMUS 100 (the Munk
      moments, which destabilise a model without quadratic rotational damping);
      ``None`` (default) is the full, frame-independent ``C_A``.

    Damping: the plant applies ``D_L nu_r + diag(d)|nu_r|nu_r`` (and the fins' drag), so
    ``D_L`` is the physical linear part only (skin friction, radiation) — the derivative at
    rest. ``design_damping`` (6x6, default ``D_L``) is what linear *design* models use instead:
    ``D_L`` plus the describing-function equivalent of the quadratic terms at the amplitudes
    the vehicle works at (:mod:`odyssey_sim.vehicles.drag`). Keeping the two apart stops the
    plant from counting its drag twice.

    Surface vessels
    ---------------
    A floating hull's buoyancy changes with heave, roll and pitch (its waterplane), which a
    constant ``B`` at a CB cannot give (a submerged body has no heave stiffness). For it:

    * ``restoring`` — Fossen's linear hydrostatic restoring matrix ``G`` (6x6, 2021 eq. 4.35)
      about the **floating equilibrium** (design draft, upright): the generalized restoring
      force is ``g(eta) = G eta`` with ``eta = [X, Y, Z, phi, theta, psi]`` measured from that
      equilibrium (``Z`` down, the paper frame), i.e. the hydrodynamics add ``-G eta`` to the
      body wrench. Heave ``G_33 = rho g A_wp``, roll ``G_44 = rho g V GM_T``, pitch
      ``G_55 = rho g V GM_L``, and the heave-pitch coupling ``G_35 = G_53`` of a waterplane
      whose centroid is not under the CG. Only the ``Z``, ``phi`` and ``theta`` columns may be
      non-zero (water does not care where the vessel is or where it points), and the symmetric
      part must be positive semidefinite (otherwise the water would create energy).
      ``buoyancy`` must then equal the weight and act at the CG (``center_of_buoyancy`` 0):
      it cancels gravity exactly at the equilibrium and ``G`` carries every change.
    * ``beam`` and ``draft`` (m) — the visual box of a ship-like hull (``diameter`` is then
      unused by the visuals).
    """

    mass: float
    inertia: Vector3 | Matrix3
    added_mass: Matrix6
    linear_damping: Matrix6
    quadratic_damping: tuple[float, ...]
    buoyancy: float
    center_of_buoyancy: Vector3
    length: float
    diameter: float | None = None
    fins: tuple[FinPair, ...] = ()
    design_damping: Matrix6 | None = None
    rho: float = 1025.0
    gravity: float = 9.81
    restoring: Matrix6 | None = None
    beam: float | None = None
    draft: float | None = None
    coriolis: bool = True
    restoring_point: Vector3 = (0.0, 0.0, 0.0)
    loads: tuple[PointLoad, ...] = ()
    cross_flow: CrossFlowStrips | None = None
    flow_point: Vector3 = (0.0, 0.0, 0.0)
    speed_damping: Matrix6 | None = None
    speed_damping_decay: float = 0.0
    lift_drag: HullLiftDrag | None = None
    munk_mask: Matrix6 | None = None

    def __post_init__(self) -> None:
        positive_number(self.mass, "hull.mass")
        object.__setattr__(self, "flow_point", finite_vector(self.flow_point, "hull.flow_point", 3))
        positive_number(self.speed_damping_decay, "hull.speed_damping_decay", allow_zero=True)
        if self.lift_drag is not None and not isinstance(self.lift_drag, HullLiftDrag):
            raise InputError("hull.lift_drag must be a HullLiftDrag", "hull.lift_drag")
        if self.munk_mask is not None:
            object.__setattr__(self, "munk_mask", _matrix6(self.munk_mask, "hull.munk_mask"))
        if self.cross_flow is not None and not isinstance(self.cross_flow, CrossFlowStrips):
            raise InputError("hull.cross_flow must be a CrossFlowStrips", "hull.cross_flow")
        object.__setattr__(self, "loads", tuple(self.loads))
        if not all(isinstance(x, PointLoad) for x in self.loads):
            raise InputError("hull.loads must be PointLoad entries", "hull.loads")
        object.__setattr__(self, "inertia", _inertia(self.inertia))
        if not isinstance(self.coriolis, bool):
            raise InputError(f"hull.coriolis must be True or False, got {self.coriolis!r}")
        object.__setattr__(
            self,
            "restoring_point",
            finite_vector(self.restoring_point, "hull.restoring_point", 3),
        )
        object.__setattr__(self, "added_mass", _matrix6(self.added_mass, "hull.added_mass"))
        object.__setattr__(
            self, "linear_damping", _matrix6(self.linear_damping, "hull.linear_damping")
        )
        quad = finite_vector(self.quadratic_damping, "hull.quadratic_damping", 6)
        if min(quad) < 0:
            raise InputError(f"hull.quadratic_damping must be >= 0, got {quad}")
        object.__setattr__(self, "quadratic_damping", quad)
        positive_number(self.buoyancy, "hull.buoyancy", allow_zero=True)
        object.__setattr__(
            self,
            "center_of_buoyancy",
            finite_vector(self.center_of_buoyancy, "hull.center_of_buoyancy", 3),
        )
        for attr in ("length", "rho", "gravity"):
            positive_number(getattr(self, attr), f"hull.{attr}")
        if self.diameter is not None:
            positive_number(self.diameter, "hull.diameter")
        elif self.beam is None or self.draft is None:
            raise InputError(
                "hull: give the diameter (a submerged hull's visual) or the beam and draft (a "
                "surface vessel's)",
                "hull.diameter",
            )
        object.__setattr__(self, "fins", tuple(self.fins))
        check_symmetric(self.added_mass_matrix(), "hull.added_mass M_A", "hull.added_mass")
        check_positive_definite(
            self.rigid_body_mass_matrix() + self.added_mass_matrix(),
            "hull: M_RB + M_A",
            "hull.added_mass",
        )
        if self.design_damping is not None:
            object.__setattr__(
                self, "design_damping", _matrix6(self.design_damping, "hull.design_damping")
            )
        damping_checks = [
            ("linear_damping", self.linear_damping_matrix()),
            ("design_damping", self.design_damping_matrix()),
        ]
        if self.speed_damping is not None:
            object.__setattr__(
                self, "speed_damping", _matrix6(self.speed_damping, "hull.speed_damping")
            )
            # at every speed the linear damping is D_L + e^(-k U) D_U, e^(-k U) in (0, 1]
            damping_checks.append(("speed_damping", np.array(self.speed_damping)))
        for attr, d_lin in damping_checks:
            sym = 0.5 * (d_lin + d_lin.T)
            s = 1.0 / np.sqrt(np.maximum(np.abs(np.diag(sym)), 1e-300))
            eig, vec = np.linalg.eigh(sym * np.outer(s, s))
            if eig[0] < -REL_TOL:
                k = int(np.argmax(np.abs(vec[:, 0])))
                raise InputError(
                    f"hull.{attr} is not positive semidefinite (it would create energy): its "
                    f"diagonally scaled symmetric part has eigenvalue {eig[0]:.3g}, mode "
                    f"mostly {AXIS_NAMES[k]} (diagonal {np.round(np.diag(d_lin), 6).tolist()})",
                    f"hull.{attr}",
                )
        for attr in ("beam", "draft"):
            if getattr(self, attr) is not None:
                positive_number(getattr(self, attr), f"hull.{attr}")
        if self.restoring is not None:
            object.__setattr__(self, "restoring", _matrix6(self.restoring, "hull.restoring"))
            g = self.restoring_matrix()
            scale = max(float(np.abs(g).max()), 1e-300)
            if np.abs(g[:, [0, 1, 5]]).max() > 1e-12 * scale:
                raise InputError(
                    "hull.restoring: only the Z, phi and theta columns may be non-zero",
                    "hull.restoring",
                )
            eig = np.linalg.eigvalsh(0.5 * (g + g.T))
            if eig.min() < -1e-9 * scale:
                raise InputError(
                    "hull.restoring is not positive semidefinite (the water would create "
                    f"energy): eigenvalue {eig.min():.6g} of its symmetric part, largest entry "
                    f"{scale:.6g}",
                    "hull.restoring",
                )
            if abs(self.buoyancy - self.weight) > 1e-12 * self.weight or any(
                c != 0.0 for c in self.center_of_buoyancy
            ):
                raise InputError(
                    "hull: with a restoring matrix the buoyancy must equal the weight and act "
                    f"at the CG (the equilibrium part; G carries every change): buoyancy "
                    f"{self.buoyancy:.10g} N, weight m g = {self.mass:.10g} x {self.gravity:g} "
                    f"= {self.weight:.10g} N (difference {self.buoyancy - self.weight:.3g} N), "
                    f"center_of_buoyancy {self.center_of_buoyancy}",
                    "hull.buoyancy",
                )
        elif any(c != 0.0 for c in self.restoring_point):
            raise InputError(
                "hull.restoring_point is the point of a restoring matrix G; this hull has none",
                "hull.restoring_point",
            )

    def inertia_tensor(self) -> np.ndarray:
        """``I_g`` (3x3) about the CG, Fossen body frame."""
        arr = np.array(self.inertia, dtype=float)
        return np.diag(arr) if arr.ndim == 1 else arr

    def rigid_body_mass_matrix(self) -> np.ndarray:
        """``M_RB = [[m I, 0], [0, I_g]]`` about the CG (Fossen eq. 3.44)."""
        m_rb = np.zeros((6, 6))
        m_rb[:3, :3] = self.mass * np.eye(3)
        m_rb[3:, 3:] = self.inertia_tensor()
        return m_rb

    def added_mass_matrix(self) -> np.ndarray:
        """``M_A`` (6x6)."""
        return np.array(self.added_mass)

    def linear_damping_matrix(self) -> np.ndarray:
        """``D_L`` (6x6): the plant's linear damping."""
        return np.array(self.linear_damping)

    def design_damping_matrix(self) -> np.ndarray:
        """The design models' linear damping (6x6): ``design_damping``, else ``D_L``."""
        if self.design_damping is None:
            return self.linear_damping_matrix()
        return np.array(self.design_damping)

    def restoring_matrix(self) -> np.ndarray:
        """``G`` (6x6) of a floating hull about the CG, zeros for a submerged one (module:
        Surface vessels). With a ``restoring_point`` P it is the exact linearization about
        the CG of ``G_P eta_P``: ``H(r_P)^T G_P H(r_P)`` (``eta_P = H(r_P) eta`` to first
        order); the plant applies ``G_P`` at P with P's exact heave."""
        if self.restoring is None:
            return np.zeros((6, 6))
        if not any(self.restoring_point):
            return np.array(self.restoring)
        h = transport(self.restoring_point)
        return h.T @ np.array(self.restoring) @ h

    @property
    def is_surface_vessel(self) -> bool:
        """Whether the hull floats at the surface (has a waterplane restoring matrix)."""
        return self.restoring is not None

    @property
    def weight(self) -> float:
        """``W = m g`` (N)."""
        return self.mass * self.gravity


def rigid_body_about_cg(m_rb: object) -> tuple[float, np.ndarray, np.ndarray]:
    """``(m, r_g, I_g)`` of a rigid-body mass matrix given about a reference point O.

    Fossen (2021 eq. 3.44): ``M_RB^O = [[m I, -m S(r_g)], [m S(r_g), I_o]]`` with ``r_g`` the
    CG from O and ``I_o = I_g - m S(r_g)^2`` (parallel axes), so ``I_g = I_o + m S(r_g)^2``.
    Raises :class:`InputError` naming the entry when the matrix is not of that form (checked
    relative to the entry scale, :data:`REL_TOL` ... 1e-6 for published 4-digit data).
    """
    arr = np.asarray(m_rb, dtype=float)
    if arr.shape != (6, 6) or not np.all(np.isfinite(arr)):
        raise InputError(f"M_RB must be a finite 6x6 matrix, got {m_rb!r}", "rigid_body_mass")
    check_symmetric(arr, "M_RB (about the reference point)", "rigid_body_mass")
    mass = float(arr[0, 0])
    positive_number(mass, "M_RB[0, 0] (the mass)")
    tol = 1e-6  # published matrices carry 4-5 significant digits
    m11 = arr[:3, :3]
    bad = np.abs(m11 - mass * np.eye(3)) > tol * mass
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(
            f"M_RB[{i}, {j}] = {m11[i, j]:.6g}: the translational block must be m I with "
            f"m = M_RB[0, 0] = {mass:.6g}",
            "rigid_body_mass",
        )
    s_rg = -arr[:3, 3:] / mass  # S(r_g)
    r_g = np.array([s_rg[2, 1], s_rg[0, 2], s_rg[1, 0]])
    scale = mass * max(float(np.abs(r_g).max()), 1e-300)
    off = np.abs(arr[:3, 3:] + mass * skew(r_g))
    if off.max() > tol * scale:
        i, j = np.unravel_index(int(np.argmax(off)), off.shape)
        raise InputError(
            f"M_RB[{i}, {j + 3}] = {arr[i, j + 3]:.6g} does not fit -m S(r_g) with r_g = "
            f"{np.round(r_g, 6).tolist()} (the coupling block must be skew-symmetric)",
            "rigid_body_mass",
        )
    s = skew(r_g)
    i_g = arr[3:, 3:] + mass * s @ s
    return mass, r_g, i_g


def hull_about_reference_point(
    *,
    r_g: object,
    added_mass: object,
    linear_damping: object,
    rigid_body_mass: object | None = None,
    mass: float | None = None,
    inertia: object | None = None,
    restoring: object | None = None,
    center_of_buoyancy: object | None = None,
    buoyancy: float | None = None,
    design_damping: object | None = None,
    speed_damping: object | None = None,
    quadratic_damping: object = (0.0,) * 6,
    **hull_fields: object,
) -> Hull:
    """A :class:`Hull` (about the CG) from coefficients published about a reference point O.

    Parameters
    ----------
    r_g : (m) the CG from O, Fossen body frame.
    rigid_body_mass : ``M_RB`` (6x6) about O (then ``mass`` and ``inertia`` are left out; its
        ``r_g`` must agree with the one given); or ``mass`` (kg) and ``inertia`` about the
        **CG** (3 moments or a 3x3 tensor).
    added_mass, linear_damping, design_damping, speed_damping : 6x6 about O (``M_A nu_dot``,
        ``D nu``; ``speed_damping`` the part scaled by ``exp(-k U)``, Hull).
    restoring : ``G`` (6x6) about O of a floating hull; kept as given and applied at O with O's
        exact heave (``Hull.restoring_point = -r_g``), buoyancy = weight at the CG.
    center_of_buoyancy : (m) the CB from O (submerged hull); the plant applies ``B`` there
        and the weight at the CG exactly at every attitude (no first-order shift).
    buoyancy : (N) default the weight (neutral).
    quadratic_damping : ``d`` of ``diag(d)|nu|nu`` about the **CG** (a diagonal about O has
        no exact diagonal form about another point).
    hull_fields : the other :class:`Hull` fields (length, beam, draft, rho, coriolis, ...);
        ``flow_point`` defaults to O (``-r_g`` from the CG): the flow-dependent terms of a
        published model (lift and drag, ``exp(-k U)`` damping, a Munk mask) are written
        about O.

    The transforms are exact (Fossen 2021 eqs. 3.42-3.46): with ``nu_O = H(-r_g) nu_CG`` and
    ``tau_CG = H(-r_g)^T tau_O`` every matrix becomes ``H(-r_g)^T X_O H(-r_g)``
    (:func:`move_matrix`); ``I_g = I_o + m S(r_g)^2``.
    """
    r = np.array(finite_vector(r_g, "r_g", 3))
    if rigid_body_mass is not None:
        if mass is not None or inertia is not None:
            raise InputError("give M_RB about O, or the mass and the inertia about the CG")
        mass, r_from_m, inertia = rigid_body_about_cg(rigid_body_mass)
        if np.abs(r_from_m - r).max() > 1e-6 * max(1.0, float(np.abs(r).max())):
            raise InputError(
                f"r_g = {r.tolist()} but M_RB's coupling block gives r_g = "
                f"{np.round(r_from_m, 9).tolist()}",
                "r_g",
            )
    elif mass is None or inertia is None:
        raise InputError("give M_RB about O, or the mass and the inertia about the CG")
    weight = float(mass) * float(hull_fields.get("gravity", 9.81))  # type: ignore[arg-type]
    fields: dict[str, object] = dict(
        mass=mass,
        inertia=inertia,
        added_mass=move_matrix(_matrix6(added_mass, "added_mass"), r),
        linear_damping=move_matrix(_matrix6(linear_damping, "linear_damping"), r),
        quadratic_damping=quadratic_damping,
        buoyancy=weight if buoyancy is None else buoyancy,
    )
    if design_damping is not None:
        fields["design_damping"] = move_matrix(_matrix6(design_damping, "design_damping"), r)
    if speed_damping is not None:
        fields["speed_damping"] = move_matrix(_matrix6(speed_damping, "speed_damping"), r)
    fields["flow_point"] = hull_fields.pop("flow_point", tuple(float(c) + 0.0 for c in -r))
    if restoring is not None:
        if center_of_buoyancy is not None:
            raise InputError("a floating hull's buoyancy acts at the CG: give G, not a CB")
        fields["restoring"] = _matrix6(restoring, "restoring")
        fields["restoring_point"] = tuple(float(c) for c in -r)
        fields["center_of_buoyancy"] = (0.0, 0.0, 0.0)
    else:
        cb = np.zeros(3) if center_of_buoyancy is None else np.asarray(center_of_buoyancy)
        cb = np.array(finite_vector(cb, "center_of_buoyancy", 3)) - r
        fields["center_of_buoyancy"] = tuple(float(c) for c in cb)
    return Hull(**fields, **hull_fields)  # type: ignore[arg-type]


def from_reference_point(position: object, r_g: object) -> Vector3:
    """A position given from the reference point O (``position``) measured from the CG."""
    p = np.array(finite_vector(position, "position", 3)) - np.array(finite_vector(r_g, "r_g", 3))
    return tuple(float(c) + 0.0 for c in p)  # type: ignore[return-value]


#: Degrees of freedom a vehicle can hold, in the paper frame: positions and Euler angles.
DOF_NAMES: tuple[str, ...] = ("X", "Y", "Z", "phi", "theta", "psi")


@dataclass(frozen=True)
class VehicleSpec:
    """A complete vehicle description.

    Parameters
    ----------
    name : registered name (e.g. ``"odyssey4"``).
    hull : :class:`Hull` coefficients.
    azimuth_units : the rotating assemblies.
    fixed_thrusters : thrusters on the hull.
    control_fins : :class:`ControlFin` s (angle commands) on the hull.
    propellers : :class:`Propeller` s (shaft-speed commands) on the hull.
    ideal_wrench : the direct-LQR idealisation (``None``: the vehicle offers none).
    held_dofs : the DOFs its controllers hold (metrics score these), from :data:`DOF_NAMES`.
    description : one line for ``odyssey-sim vehicles``.
    default_scenario : the registered scenario its commands use when none is given.
    default_controller : the registered controller ``odyssey-sim run`` uses when none is
        given (one that holds station on it), with ``default_controller_options`` (name, value)
        pairs (e.g. ``("integral", True)`` where the default scenario has a steady current).
    parameters : the source parameter set the description was built from (e.g. a
        :class:`~odyssey_sim.vehicles.params.VehicleParams`), kept for perturbation studies.
    """

    name: str
    hull: Hull
    azimuth_units: tuple[AzimuthUnit, ...] = ()
    fixed_thrusters: tuple[Thruster, ...] = ()
    ideal_wrench: IdealWrench | None = None
    control_fins: tuple[ControlFin, ...] = ()
    propellers: tuple[Propeller, ...] = ()
    held_dofs: tuple[str, ...] = ("X", "Z", "theta")
    description: str = ""
    #: the scenario ``odyssey-sim run --vehicle NAME`` uses when none is given
    default_scenario: str = "default"
    #: the controller ``odyssey-sim run --vehicle NAME`` uses when none is given
    default_controller: str = "split-zoh"
    default_controller_options: tuple[tuple[str, object], ...] = ()
    parameters: object = field(default=None, compare=False)

    def __post_init__(self) -> None:
        _check_name(self.name, "vehicle name")
        if not isinstance(self.hull, Hull):
            raise InputError(f"vehicle {self.name!r}: hull must be a Hull")
        object.__setattr__(self, "azimuth_units", tuple(self.azimuth_units))
        object.__setattr__(self, "fixed_thrusters", tuple(self.fixed_thrusters))
        if not isinstance(self.default_controller, str) or not self.default_controller:
            raise InputError(f"vehicle {self.name!r}: default_controller must be a name")
        object.__setattr__(
            self,
            "default_controller_options",
            tuple((str(k), v) for k, v in dict(self.default_controller_options).items()),
        )
        object.__setattr__(self, "control_fins", tuple(self.control_fins))
        object.__setattr__(self, "propellers", tuple(self.propellers))
        if not all(isinstance(f, ControlFin) for f in self.control_fins):
            raise InputError(f"vehicle {self.name!r}: control_fins must be ControlFin entries")
        if not all(isinstance(p, Propeller) for p in self.propellers):
            raise InputError(f"vehicle {self.name!r}: propellers must be Propeller entries")
        names = [u.name for u in self.azimuth_units] + [t.name for t in self.all_thrusters]
        names += [a.name for a in self.controls]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"vehicle {self.name!r}: duplicate actuator names {dup}")
        unknown = [d for d in self.held_dofs if d not in DOF_NAMES]
        if unknown or not self.held_dofs:
            raise InputError(f"vehicle {self.name!r}: held_dofs must be among {DOF_NAMES}")
        unit_mass = sum(u.mass for u in self.azimuth_units)
        if unit_mass >= self.hull.mass:
            raise InputError(f"vehicle {self.name!r}: units weigh more than the vehicle")

    @property
    def all_thrusters(self) -> tuple[Thruster, ...]:
        """Every thruster: each unit's in unit order, then the fixed ones."""
        carried = tuple(t for u in self.azimuth_units for t in u.thrusters)
        return carried + self.fixed_thrusters

    @property
    def controls(self) -> tuple[ControlFin | Propeller, ...]:
        """The actuators commanded by angle or shaft speed: the control fins, then the
        propellers (``PlantCommand.controls`` keys)."""
        return self.control_fins + self.propellers

    def unit(self, name: str) -> AzimuthUnit:
        """The azimuth unit called ``name``."""
        for u in self.azimuth_units:
            if u.name == name:
                return u
        known = ", ".join(u.name for u in self.azimuth_units) or "none"
        raise InputError(f"vehicle {self.name!r} has no azimuth unit {name!r} (units: {known})")

    def summary(self) -> dict[str, object]:
        """The JSON description of ``odyssey-sim vehicles --json`` (names, limits, layout)."""
        return {
            "name": self.name,
            "description": self.description,
            "held_dofs": list(self.held_dofs),
            "default_scenario": self.default_scenario,
            "default_controller": self.default_controller,
            "default_controller_options": dict(self.default_controller_options),
            "azimuth_units": [
                {
                    "name": u.name,
                    "thrusters": [_thruster_summary(t) for t in u.thrusters],
                    "rate_limit_rad_s": u.rate_limit,
                    "angle_range_rad": None if u.angle_range is None else list(u.angle_range),
                    "axis_point_m": list(u.axis_point),
                    "axis": list(u.axis),
                }
                for u in self.azimuth_units
            ],
            "fixed_thrusters": [_thruster_summary(t) for t in self.fixed_thrusters],
            "control_fins": [
                {
                    "name": f.name,
                    "position_m": list(f.position),
                    "lift_axis": list(f.lift_axis),
                    "max_angle_rad": f.max_angle,
                    "time_constant_s": f.time_constant,
                }
                for f in self.control_fins
            ],
            "propellers": [
                {
                    "name": p.name,
                    "position_m": list(p.position),
                    "direction": list(p.direction),
                    "max_rpm": p.max_rpm,
                    "time_constant_s": p.time_constant,
                }
                for p in self.propellers
            ],
            "ideal_wrench": self.ideal_wrench is not None,
            "mass_kg": self.hull.mass,
        }


def _thruster_summary(t: Thruster) -> dict[str, object]:
    return {
        "name": t.name,
        "position_m": list(t.position),
        "direction": list(t.direction),
        "max_thrust_N": t.max_thrust,
        "max_thrust_astern_N": t.astern_limit,
        "time_constant_s": t.time_constant,
    }


def _check_name(name: object, what: str) -> None:
    if not isinstance(name, str) or not name or not all(c.isalnum() or c in "_-" for c in name):
        raise InputError(f"{what} must be a non-empty name of letters, digits, '_' or '-'")


def rotate_about(axis: Vector3, angle: float | np.ndarray, vector: Vector3) -> np.ndarray:
    """``vector`` rotated by ``angle`` (rad, right hand) about the unit ``axis`` (Rodrigues):
    shape (3,) for one angle, (N, 3) for an (N,) array of angles."""
    k = np.asarray(axis, dtype=float)
    v = np.asarray(vector, dtype=float)
    if np.ndim(angle) == 0:
        c, s = math.cos(angle), math.sin(angle)
    else:
        c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return v * c + np.cross(k, v) * s + k * (k @ v) * (1.0 - c)
