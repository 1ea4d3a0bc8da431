"""A vehicle as data: hull coefficients, geometry and actuator layout.

Everything downstream is generated from a :class:`VehicleSpec` — the MJCF model
(:mod:`odyssey_sim.plant.mjcf`), the hydrodynamics (:mod:`odyssey_sim.plant.hydrodynamics`), the
analytic linear model (:mod:`odyssey_sim.linear.model`), the recording's 3-D scene and the
metrics — so a new vehicle is a new description, not new simulator code.

Frames (:mod:`odyssey_sim.conventions`): every position and direction here is in the paper's
(Fossen) body frame, origin at the composite CG, ``x`` forward, ``y`` starboard, ``z`` down;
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
Matrix6 = tuple[tuple[float, ...], ...]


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


@dataclass(frozen=True)
class Thruster:
    """One propeller: thrust ``f`` (N, signed) along ``direction`` at ``position``.

    Parameters
    ----------
    name : actuator name (unique in the vehicle).
    position : (m) body frame from the CG (fixed thruster) or from the unit's axis point.
    direction : thrust direction (unit vector; normalised here), at unit angle 0 for a unit's.
    max_thrust : |command| limit (N, > 0); reversible propellers.
    time_constant : first-order force lag (s, >= 0; 0 = instantaneous).
    gain : delivered / commanded thrust in steady state (> 0).
    """

    name: str
    position: Vector3
    direction: Vector3
    max_thrust: float
    time_constant: float = 0.0
    gain: float = 1.0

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
        """Sum of the unit's thrust limits (N)."""
        return float(sum(t.max_thrust for t in self.thrusters))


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
class FinPair:
    """A horizontal fin pair at ``x`` (m) of planform ``area`` S (m^2, both fins).

    On the local cross-flow ``w_f = w_r - x q`` it makes the heave force ``-1/2 rho S (C_La
    |u_r| + C_D |w_f|) w_f``: lift (zero at hover, no axial flow) plus the plates' cross-flow
    drag ``drag_coefficient`` ``C_D`` (default 0: none), both acting at the fin station, so
    their pitch moment is ``-x`` times the force.
    """

    x: float
    area: float
    lift_slope: float
    aspect_ratio: float
    drag_coefficient: float = 0.0

    def __post_init__(self) -> None:
        real_number(self.x, "fin.x")
        positive_number(self.area, "fin.area", allow_zero=True)
        positive_number(self.lift_slope, "fin.lift_slope", allow_zero=True)
        positive_number(self.aspect_ratio, "fin.aspect_ratio")
        positive_number(self.drag_coefficient, "fin.drag_coefficient", allow_zero=True)


@dataclass(frozen=True)
class Hull:
    """Rigid-body and hydrodynamic coefficients of the hull (SI, Fossen body frame at the CG).

    ``inertia`` is the composite (hull + units) inertia ``diag(I_xx, I_yy, I_zz)`` about the CG;
    ``added_mass`` ``M_A`` and ``linear_damping`` ``D_L`` are 6x6; ``quadratic_damping`` the
    diagonal ``d`` of ``diag(d)|nu|nu``; ``buoyancy`` ``B`` (N) acts up at
    ``center_of_buoyancy``; ``length``/``diameter`` give the visual ellipsoid.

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
    inertia: Vector3
    added_mass: Matrix6
    linear_damping: Matrix6
    quadratic_damping: tuple[float, ...]
    buoyancy: float
    center_of_buoyancy: Vector3
    length: float
    diameter: float
    fins: tuple[FinPair, ...] = ()
    design_damping: Matrix6 | None = None
    rho: float = 1025.0
    gravity: float = 9.81
    restoring: Matrix6 | None = None
    beam: float | None = None
    draft: float | None = None

    def __post_init__(self) -> None:
        positive_number(self.mass, "hull.mass")
        inertia = finite_vector(self.inertia, "hull.inertia", 3)
        if min(inertia) <= 0:
            raise InputError(f"hull.inertia must be > 0, got {inertia}", "hull.inertia")
        object.__setattr__(self, "inertia", inertia)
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
        for attr in ("length", "diameter", "rho", "gravity"):
            positive_number(getattr(self, attr), f"hull.{attr}")
        object.__setattr__(self, "fins", tuple(self.fins))
        m_total = self.rigid_body_mass_matrix() + self.added_mass_matrix()
        if not np.allclose(m_total, m_total.T) or np.linalg.eigvalsh(m_total).min() <= 0:
            raise InputError("hull: M_RB + M_A is not symmetric positive definite")
        if self.design_damping is not None:
            object.__setattr__(
                self, "design_damping", _matrix6(self.design_damping, "hull.design_damping")
            )
        for attr, d_lin in (
            ("linear_damping", self.linear_damping_matrix()),
            ("design_damping", self.design_damping_matrix()),
        ):
            if np.linalg.eigvalsh(0.5 * (d_lin + d_lin.T)).min() < -1e-12:
                raise InputError(
                    f"hull.{attr} is not positive semidefinite (it would create energy)",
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
            if np.linalg.eigvalsh(0.5 * (g + g.T)).min() < -1e-9 * scale:
                raise InputError(
                    "hull.restoring is not positive semidefinite (the water would create energy)",
                    "hull.restoring",
                )
            if abs(self.buoyancy - self.weight) > 1e-12 * self.weight or any(
                c != 0.0 for c in self.center_of_buoyancy
            ):
                raise InputError(
                    "hull: with a restoring matrix the buoyancy must equal the weight and act "
                    "at the CG (the equilibrium part; G carries every change)",
                    "hull.buoyancy",
                )

    def rigid_body_mass_matrix(self) -> np.ndarray:
        """``M_RB = diag(m, m, m, I_xx, I_yy, I_zz)`` about the CG (Fossen eq. 3.44)."""
        return np.diag([self.mass] * 3 + list(self.inertia))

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
        """``G`` (6x6) of a floating hull, zeros for a submerged one (module: Surface vessels)."""
        return np.zeros((6, 6)) if self.restoring is None else np.array(self.restoring)

    @property
    def is_surface_vessel(self) -> bool:
        """Whether the hull floats at the surface (has a waterplane restoring matrix)."""
        return self.restoring is not None

    @property
    def weight(self) -> float:
        """``W = m g`` (N)."""
        return self.mass * self.gravity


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
    ideal_wrench : the direct-LQR idealisation (``None``: the vehicle offers none).
    held_dofs : the DOFs its controllers hold (metrics score these), from :data:`DOF_NAMES`.
    description : one line for ``odyssey-sim vehicles``.
    default_scenario : the registered scenario its commands use when none is given.
    parameters : the source parameter set the description was built from (e.g. a
        :class:`~odyssey_sim.vehicles.params.VehicleParams`), kept for perturbation studies.
    """

    name: str
    hull: Hull
    azimuth_units: tuple[AzimuthUnit, ...] = ()
    fixed_thrusters: tuple[Thruster, ...] = ()
    ideal_wrench: IdealWrench | None = None
    held_dofs: tuple[str, ...] = ("X", "Z", "theta")
    description: str = ""
    #: the scenario ``odyssey-sim run --vehicle NAME`` uses when none is given
    default_scenario: str = "default"
    parameters: object = field(default=None, compare=False)

    def __post_init__(self) -> None:
        _check_name(self.name, "vehicle name")
        if not isinstance(self.hull, Hull):
            raise InputError(f"vehicle {self.name!r}: hull must be a Hull")
        object.__setattr__(self, "azimuth_units", tuple(self.azimuth_units))
        object.__setattr__(self, "fixed_thrusters", tuple(self.fixed_thrusters))
        names = [u.name for u in self.azimuth_units] + [t.name for t in self.all_thrusters]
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
            "ideal_wrench": self.ideal_wrench is not None,
            "mass_kg": self.hull.mass,
        }


def _thruster_summary(t: Thruster) -> dict[str, object]:
    return {
        "name": t.name,
        "position_m": list(t.position),
        "direction": list(t.direction),
        "max_thrust_N": t.max_thrust,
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
