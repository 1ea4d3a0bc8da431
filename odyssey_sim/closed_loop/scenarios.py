"""Named closed-loop scenarios: initial offset, assembly angle, current and sensor noise.

A :class:`Scenario` says *where the vehicle starts and what disturbs it*; it holds no controller
and no plant parameters. States are in the paper order of :mod:`odyssey_sim.conventions`::

    x = [X, Z, theta, Xdot, Zdot, thetadot]      (m, m, rad, m/s, m/s, rad/s)

with ``Z`` down and ``theta`` positive nose-up; the hover set-point is the origin.

Registered scenarios (:data:`SCENARIOS`, look-up with :func:`get_scenario`)
--------------------------------------------------------------------------
``default``
    The kind of displacement the paper's Figs. 2 and 4 show ("a few tenths of a metre in surge
    and heave and a few degrees of pitch"): ``X0 = 0.3 m``, ``Z0 = 0.3 m`` (0.3 m deeper than the
    set-point), ``theta0 = 5 deg`` nose-up, zero velocities, assembly angle: the
    controller's steady phase (``alpha0 = 0``, thrust forward, for a controller without one)
    (thrust pointing forward), no current, no noise, 30 s.
``assembly-90``
    The ``default`` offset with ``alpha0 = pi/2`` (thrust pointing down): the paper's "the
    response also depends ... on the initial angle of the thruster" (§3, Fig. 2 discussion).
``current``
    The ``default`` offset in a steady inertial surge current of 0.10 m/s (water moving towards
    ``+X``).
``noisy``
    The ``default`` offset with measurement noise, standard deviations **[G]** (a guess at a
    DVL / depth-sensor / AHRS-grade suite, not a datasheet): 5 mm on ``X`` and ``Z``, 0.2 deg on
    ``theta``, 5 mm/s on ``Xdot`` and ``Zdot``, 0.5 deg/s on ``thetadot``.
``surge-only``
    ``X0 = 0.3 m`` only.
``pitch-only``
    ``theta0 = 5 deg`` nose-up only.
``station-keeping``
    A 6-DOF start for a vehicle held in every DOF (``odyssey4`` with its cross-body
    thrusters): pose ``eta0 = [0.3 m, 0.2 m, 0.3 m, 5 deg, 5 deg, 10 deg]`` (``X, Y, Z, phi,
    theta, psi``; roll included, which only the hydrostatics restore), at rest, in a 3-D
    current ``(0.05, 0.03, 0.01) m/s`` (``X, Y, Z``), no noise, 60 s. The paper-state
    ``initial_state`` is the same start's ``(X, Z, theta)`` part. Scenarios with an
    ``initial_pose`` start the plant with :meth:`Simulator.reset(pose=..., velocity=...)
    <odyssey_sim.plant.simulator.Simulator.reset>`.
``surface-dp``
    The horizontal start of a surface DP vessel (``csad``, held in ``X, Y, psi``): pose
    ``eta0 = [0.5 m, 0.3 m, 0, 0, 0, 10 deg]``, at rest, in a steady current ``(0.01, 0.005, 0)
    m/s`` **[G]** (about 0.09 and 0.05 m/s at full scale by Froude scaling, x sqrt(90): a weak
    tidal current), no noise, 120 s (about 19 min at full scale).
``surface-dp-noisy``
    ``surface-dp`` without current and with the ``noisy`` sensor noise (on the paper-state
    entries ``X``, ``Z``, ``theta`` of the measured pose, as every scenario's noise).
``ship-dp``
    The start of a full-scale DP vessel (Fossen's ``supply`` and ``semisub``, held in ``X, Y,
    psi``): pose ``eta0 = [5 m, 3 m, 0, 0, 0, 10 deg]``, at rest, in a steady current
    ``(0.2, 0.1, 0) m/s`` **[G]** (a moderate tidal current, the scale of Fossen's DP
    examples), no noise, 600 s (DP loops of a 6000 t ship have periods of a minute or more,
    and the integral action that removes the current's offset a time constant of 1.5-2 min:
    its settling must fit the run with the dwell, 10 % of it).
``otter-hold``
    The Otter USV's start (held in ``X`` and ``psi``: two fixed stern propellers give no
    sway force): pose ``eta0 = [1 m, 0.5 m, 0, 0, 0, 10 deg]``, at rest, in a steady current
    ``(0.1, 0, 0) m/s`` **[G]** along ``X`` (a current with a sway part would carry it away
    sideways, which nothing can resist), no noise, 60 s.
``transit``
    REMUS 100's cruise (it cannot hover): pose ``eta0 = [0, 0, 1 m, 0, 0, 10 deg]`` (1 m
    deeper than the depth set-point, 10 deg off the heading set-point) at the published cruise
    speed ``nu0 = [2.5, 0, 0, 0, 0, 0] m/s`` (remus100.py: 2.5 m/s at 1525 rpm), no current,
    no noise, 60 s. The held DOFs are depth ``Z`` and heading ``psi``; ``X`` runs on (150 m).
    The shaft speed and the fins start at zero and follow their commands through their lags.
``rotating-disturbance``
    At rest on the set-point, a world-frame force at the CG turning in the vehicle's plane of
    action, so the demanded thrust direction must turn with it: magnitude 10 % of the summed
    thrust limits of the vehicle's azimuth units (:data:`ROTATING_FRACTION`; 20 N on
    ``odyssey4`` and on ``odyssey4-twin``, 0.9 N on ``csad``), rate 0.75 rad/s
    (:data:`ROTATING_RATE`, a period of 8.4 s), phase 0 (the force starts along +X), no
    current, no noise, 30 s. The plane (``disturbance_plane=None``) is the vehicle's:
    ``X``-``Y`` when it holds ``Y`` and not ``Z`` (a surface vessel), else ``X``-``Z``
    (:meth:`Scenario.rotating_force`); the force turns from +X towards +Z (down) or +Y
    (starboard). Any field can be changed with :meth:`Scenario.replace`
    (``disturbance_N`` adds an absolute magnitude, ``disturbance_phase_rad`` shifts it).

Set-point changes in several directions (:func:`direction_offsets`, not registered): ``n``
scenarios ``offset-xz-045`` ... (or ``offset-xy-...``), each a start ``distance`` (0.3 m)
from the set-point in the plane at ``360 k / n`` degrees from +X (towards +Z, or +Y), at rest,
units on the controller's phase, no current or noise, 30 s (120 s in the ``XY`` plane, the
``surface-dp`` length).

Measurement noise
-----------------
:meth:`Scenario.noise_generator` returns a :class:`MeasurementNoise` built on
``numpy.random.default_rng(seed)`` (PCG64). Each :meth:`MeasurementNoise.sample` draws exactly
six standard normals ``z`` (one per paper state, in state order) and returns
``noise_std * z``, so:

* the same seed gives a bitwise-identical sequence; different seeds give different sequences;
* the ``k``-th sample of channel ``i`` is ``noise_std[i] * z[k, i]`` whatever the other
  channels' standard deviations are (changing one channel's std does not reshuffle the others);
* a channel with zero std returns exactly ``+0.0`` (the draw is still consumed, so the stream
  position depends only on the number of samples taken). :attr:`MeasurementNoise.enabled` is
  ``False`` when every std is zero, so a simulator may skip adding noise altogether — the
  result is identical either way, because the noise of a zero-std channel is exactly zero.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from odyssey_sim.closed_loop.faults import Fault, faults_option
from odyssey_sim.conventions import STATE_NAMES
from odyssey_sim.errors import InputError

__all__ = [
    "MeasurementNoise",
    "SCENARIOS",
    "Scenario",
    "direction_offsets",
    "get_scenario",
    "list_scenarios",
]


def _vector(value: object, length: int, field_name: str) -> tuple[float, ...]:
    """Validate a finite real vector of a given length; return it as a tuple of floats."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"scenario field {field_name!r} must be a real vector: {exc}") from None
    if arr.shape != (length,):
        raise InputError(
            f"scenario field {field_name!r} must have shape ({length},), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(f"scenario field {field_name!r} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def _real(value: object, field_name: str) -> float:
    """Validate a finite real scalar (``bool`` refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"scenario field {field_name!r} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise InputError(f"scenario field {field_name!r} must be finite, got {value!r}")
    return out


class MeasurementNoise:
    """Reproducible additive measurement noise on the paper state.

    Parameters
    ----------
    std : sequence of 6 float
        Standard deviation per paper state ``[X, Z, theta, Xdot, Zdot, thetadot]``
        (m, m, rad, m/s, m/s, rad/s), each ``>= 0``.
    seed : int
        Non-negative seed of ``numpy.random.default_rng`` (PCG64).

    Notes
    -----
    Each :meth:`sample` consumes six standard normals ``z_k`` and returns
    ``n_k = std * z_k`` (zero-std channels exactly ``+0.0``). :meth:`sample_many` ``(m)`` returns
    the same values as ``m`` successive :meth:`sample` calls.
    """

    def __init__(self, std: Sequence[float], seed: int) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"noise seed must be a non-negative integer, got {seed!r}")
        self._std = np.array(_vector(std, 6, "noise_std"))
        if np.any(self._std < 0):
            raise InputError(f"scenario field 'noise_std' must be >= 0, got {self._std.tolist()}")
        self._seed = int(seed)
        self._rng = np.random.default_rng(self._seed)
        self._active = self._std > 0

    @property
    def seed(self) -> int:
        """The seed this generator was built with."""
        return self._seed

    @property
    def std(self) -> np.ndarray:
        """Standard deviations (a copy), paper state order."""
        return self._std.copy()

    @property
    def enabled(self) -> bool:
        """``False`` when every standard deviation is zero (all samples are exactly zero)."""
        return bool(np.any(self._active))

    def sample(self) -> np.ndarray:
        """One noise vector (6,), in paper state order and units."""
        z = self._rng.standard_normal(6)
        return np.where(self._active, self._std * z, 0.0)

    def sample_many(self, count: int) -> np.ndarray:
        """``count`` noise vectors (count, 6): identical to ``count`` calls of :meth:`sample`."""
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
            raise InputError(f"noise sample count must be a non-negative integer, got {count!r}")
        z = self._rng.standard_normal((int(count), 6))
        return np.where(self._active, self._std * z, 0.0)

    def corrupt(self, state: np.ndarray) -> np.ndarray:
        """The measured state ``state + sample()`` (a new array; ``state`` untouched)."""
        return np.asarray(state, dtype=float) + self.sample()


@dataclass(frozen=True)
class Scenario:
    """Initial condition and disturbances of one closed-loop run.

    Parameters
    ----------
    name : str
        Registry key (non-empty).
    description : str
        One line for humans.
    initial_state : sequence of 6 float
        ``x(0) = [X, Z, theta, Xdot, Zdot, thetadot]`` (m, m, rad, m/s, m/s, rad/s), paper frame.
    initial_assembly_angle : float or None
        ``alpha(0)`` (rad) of every unit: thrust along ``(cos alpha, sin alpha)`` in body
        ``(x, z)``. ``None`` (the default): each unit starts on its controller's
        ``steady_unit_angles`` (the phase a cyclic design wants at ``t_0``; 0 for a unit or
        controller without one), see :meth:`unit_angles`.
    current : sequence of 2 or 3 float
        Steady inertial water current, paper-frame ``(X, Z)`` or ``(X, Y, Z)`` components (m/s;
        ``Z`` down).
    noise_std : sequence of 6 float
        Measurement-noise standard deviations per paper state (``>= 0``; zeros = no noise).
    duration_s : float
        Default run length (s, ``> 0``).
    initial_pose : sequence of 6 float or None
        A 6-DOF start ``eta0 = [X, Y, Z, phi, theta, psi]`` (m, rad); ``None``: the paper
        state ``initial_state`` (pure surge/heave/pitch) is the start.
    initial_velocity : sequence of 6 float or None
        With ``initial_pose``: the body velocity ``nu0 = [u, v, w, p, q, r]`` (``None``: rest).
    faults : sequence of :class:`~odyssey_sim.closed_loop.faults.Fault`
        Actuator faults of the run (a thruster dead, a unit stuck from a time); default none.
    disturbance_N, disturbance_fraction : float
        Magnitude of a rotating world-frame disturbance force at the CG: ``disturbance_N``
        newtons plus ``disturbance_fraction`` times the summed thrust limits of the vehicle's
        azimuth units (both ``>= 0``; both 0: no disturbance).
    disturbance_rate_rad_s, disturbance_phase_rad : float
        Its turning rate (rad/s) and its angle at ``t = 0`` (rad) from +X:
        ``f(t) = F (cos(w t + phi) e1 + sin(w t + phi) e2)``.
    disturbance_plane : str or None
        ``"XZ"`` or ``"XY"`` (paper axes ``e1 e2``); ``None``: the vehicle's plane of action
        (:meth:`rotating_force`).

    Every field is validated on construction (also by :func:`dataclasses.replace`); a bad value
    raises :class:`~odyssey_sim.errors.InputError` naming the field. Vectors are stored as
    tuples of floats, so a scenario is immutable and hashable.
    """

    name: str
    description: str
    initial_state: tuple[float, ...]
    initial_assembly_angle: float | None = None
    current: tuple[float, float] = (0.0, 0.0)
    noise_std: tuple[float, ...] = (0.0,) * 6
    duration_s: float = 30.0
    initial_pose: tuple[float, ...] | None = None
    initial_velocity: tuple[float, ...] | None = None
    disturbance_N: float = 0.0
    disturbance_fraction: float = 0.0
    disturbance_rate_rad_s: float = 0.0
    disturbance_phase_rad: float = 0.0
    disturbance_plane: str | None = None
    faults: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError(f"scenario field 'name' must be a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise InputError(
                f"scenario field 'description' must be a string, got {self.description!r}"
            )
        set_ = object.__setattr__
        set_(self, "initial_state", _vector(self.initial_state, 6, "initial_state"))
        if self.initial_assembly_angle is not None:
            set_(
                self,
                "initial_assembly_angle",
                _real(self.initial_assembly_angle, "initial_assembly_angle"),
            )
        n_current = len(self.current) if isinstance(self.current, (tuple, list)) else 2
        set_(self, "current", _vector(self.current, 3 if n_current == 3 else 2, "current"))
        if self.initial_pose is not None:
            set_(self, "initial_pose", _vector(self.initial_pose, 6, "initial_pose"))
        if self.initial_velocity is not None:
            if self.initial_pose is None:
                raise InputError("scenario field 'initial_velocity' needs an 'initial_pose'")
            set_(self, "initial_velocity", _vector(self.initial_velocity, 6, "initial_velocity"))
        noise = _vector(self.noise_std, 6, "noise_std")
        if any(s < 0 for s in noise):
            raise InputError(f"scenario field 'noise_std' must be >= 0, got {list(noise)}")
        set_(self, "noise_std", noise)
        duration = _real(self.duration_s, "duration_s")
        if duration <= 0:
            raise InputError(f"scenario field 'duration_s' must be > 0, got {self.duration_s!r}")
        set_(self, "duration_s", duration)
        set_(self, "faults", faults_option(self.faults, "faults"))
        for field_name in ("disturbance_N", "disturbance_fraction"):
            value = _real(getattr(self, field_name), field_name)
            if value < 0:
                raise InputError(f"scenario field {field_name!r} must be >= 0, got {value!r}")
            set_(self, field_name, value)
        for field_name in ("disturbance_rate_rad_s", "disturbance_phase_rad"):
            set_(self, field_name, _real(getattr(self, field_name), field_name))
        if self.disturbance_plane not in (None, *DISTURBANCE_PLANES):
            raise InputError(
                f"scenario field 'disturbance_plane' must be one of "
                f"{', '.join(DISTURBANCE_PLANES)} or None, got {self.disturbance_plane!r}"
            )

    @property
    def has_disturbance(self) -> bool:
        """Whether the scenario has a rotating disturbance force."""
        return self.disturbance_N > 0 or self.disturbance_fraction > 0

    def rotating_force(self, vehicle):  # type: ignore[no-untyped-def]
        """The :class:`~odyssey_sim.plant.hydrodynamics.RotatingForce` this scenario applies to
        ``vehicle`` (a :class:`~odyssey_sim.vehicles.spec.VehicleSpec`), ``None`` without one.

        The magnitude is ``disturbance_N + disturbance_fraction * sum`` of the vehicle's azimuth
        units' thrust limits (of all its thrusters when it has no azimuth unit); the plane is
        ``disturbance_plane``, else ``"XY"`` for a vehicle that holds ``Y`` and not ``Z`` and
        ``"XZ"`` otherwise.
        """
        if not self.has_disturbance:
            return None
        from odyssey_sim.plant.hydrodynamics import RotatingForce

        capacity = sum(t.max_thrust for u in vehicle.azimuth_units for t in u.thrusters) or sum(
            t.max_thrust for t in vehicle.all_thrusters
        )  # a vehicle without azimuth units: every thruster
        plane = self.disturbance_plane or vehicle_plane(vehicle)
        return RotatingForce(
            self.disturbance_N + self.disturbance_fraction * capacity,
            self.disturbance_rate_rad_s,
            self.disturbance_phase_rad,
            plane,
        )

    def unit_angles(self, steady: Mapping[str, float] | None = None) -> float | dict[str, float]:
        """Start angle of the units (rad): the forced ``initial_assembly_angle`` (one number
        for every unit), else the controller's ``steady`` angles by unit name (units left out
        start at 0) — what :meth:`odyssey_sim.plant.simulator.Simulator.reset` takes."""
        if self.initial_assembly_angle is not None:
            return self.initial_assembly_angle
        return dict(steady or {})

    @property
    def x0(self) -> np.ndarray:
        """``initial_state`` as a new float array (6,)."""
        return np.array(self.initial_state, dtype=float)

    @property
    def current_vector(self) -> np.ndarray:
        """``current`` as a new float array, paper ``(X, Z)`` (2,) or ``(X, Y, Z)`` (3,) (m/s)."""
        return np.array(self.current, dtype=float)

    @property
    def has_noise(self) -> bool:
        """Whether any measurement-noise standard deviation is positive."""
        return any(s > 0 for s in self.noise_std)

    def noise_generator(self, seed: int = 0) -> MeasurementNoise:
        """A fresh, reproducible :class:`MeasurementNoise` for this scenario's ``noise_std``."""
        return MeasurementNoise(self.noise_std, seed)

    def replace(self, **changes: object) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def describe(self) -> dict[str, object]:
        """JSON-serialisable description (for recordings and metrics files)."""
        return {
            "name": self.name,
            "description": self.description,
            "initial_state": dict(zip(STATE_NAMES, self.initial_state, strict=True)),
            "initial_assembly_angle": self.initial_assembly_angle,
            "current": dict(
                zip(
                    ("X", "Y", "Z") if len(self.current) == 3 else ("X", "Z"),
                    self.current,
                    strict=True,
                )
            ),
            "noise_std": dict(zip(STATE_NAMES, self.noise_std, strict=True)),
            "duration_s": self.duration_s,
            **(
                {}
                if not self.has_disturbance
                else {
                    "disturbance": {
                        "N": self.disturbance_N,
                        "fraction": self.disturbance_fraction,
                        "rate_rad_s": self.disturbance_rate_rad_s,
                        "phase_rad": self.disturbance_phase_rad,
                        "plane": self.disturbance_plane,
                    }
                }
            ),
            **(
                {}
                if self.initial_pose is None
                else {
                    "initial_pose": dict(zip(POSE_NAMES, self.initial_pose, strict=True)),
                    "initial_velocity": dict(
                        zip(VELOCITY_NAMES, self.initial_velocity or (0.0,) * 6, strict=True)
                    ),
                }
            ),
            **({"faults": [f.describe() for f in self.faults]} if self.faults else {}),
        }


# ---- the named scenarios -------------------------------------------------------------------
#: Planes a rotating disturbance or a set-point family may lie in (paper axes).
DISTURBANCE_PLANES: tuple[str, ...] = ("XZ", "XY")
#: ``rotating-disturbance``: magnitude, fraction of the azimuth units' summed thrust limits.
ROTATING_FRACTION = 0.1
#: ``rotating-disturbance``: turning rate (rad/s).
ROTATING_RATE = 0.75


def vehicle_plane(vehicle) -> str:  # type: ignore[no-untyped-def]
    """A vehicle's plane of action: ``"XY"`` when it holds ``Y`` and not ``Z``, else ``"XZ"``."""
    held = tuple(vehicle.held_dofs)
    return "XY" if "Y" in held and "Z" not in held else "XZ"


#: Default offset: X0 = 0.3 m, Z0 = 0.3 m, theta0 = 5 deg nose-up, at rest (Figs. 2 and 4 scale).
DEFAULT_OFFSET: tuple[float, ...] = (0.3, 0.3, math.radians(5.0), 0.0, 0.0, 0.0)
#: [G] DVL / depth / AHRS-grade noise: 5 mm, 5 mm, 0.2 deg, 5 mm/s, 5 mm/s, 0.5 deg/s.
SENSOR_NOISE_STD: tuple[float, ...] = (
    0.005,
    0.005,
    math.radians(0.2),
    0.005,
    0.005,
    math.radians(0.5),
)

#: 6-DOF station-keeping start: X, Y, Z (m), phi, theta, psi (rad); see the module docstring.
STATION_KEEPING_POSE: tuple[float, ...] = (
    0.3,
    0.2,
    0.3,
    math.radians(5.0),
    math.radians(5.0),
    math.radians(10.0),
)
#: Surface DP start (``surface-dp``): X, Y (m), psi (rad); Z, roll, pitch at equilibrium.
SURFACE_DP_POSE: tuple[float, ...] = (0.5, 0.3, 0.0, 0.0, 0.0, math.radians(10.0))
#: Full-scale DP start (``ship-dp``): X, Y (m), psi (rad); Z, roll, pitch at equilibrium.
SHIP_DP_POSE: tuple[float, ...] = (5.0, 3.0, 0.0, 0.0, 0.0, math.radians(10.0))
#: The Otter's start (``otter-hold``): X, Y (m), psi (rad); Z, roll, pitch at rest (the
#: payload then trims it: it settles in the first seconds).
OTTER_HOLD_POSE: tuple[float, ...] = (1.0, 0.5, 0.0, 0.0, 0.0, math.radians(10.0))
#: REMUS 100's transit start (``transit``): 1 m deep of the set-point, psi 10 deg, and its
#: cruise speed (m/s) [S] remus100.py lines 9-10.
TRANSIT_POSE: tuple[float, ...] = (0.0, 0.0, 1.0, 0.0, 0.0, math.radians(10.0))
TRANSIT_SPEED = 2.5
POSE_NAMES: tuple[str, ...] = ("X", "Y", "Z", "phi", "theta", "psi")
VELOCITY_NAMES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")

_SCENARIO_LIST = (
    Scenario(
        "default",
        "X0 = 0.3 m, Z0 = 0.3 m, theta0 = 5 deg nose-up, at rest, units on the controller's "
        "phase (Figs. 2/4 scale)",
        DEFAULT_OFFSET,
    ),
    Scenario(
        "assembly-90",
        "default offset, initial assembly angle pi/2 (thrust pointing down)",
        DEFAULT_OFFSET,
        initial_assembly_angle=math.pi / 2,
    ),
    Scenario(
        "current",
        "default offset in a steady 0.10 m/s surge current (+X)",
        DEFAULT_OFFSET,
        current=(0.10, 0.0),
    ),
    Scenario(
        "noisy",
        "default offset, [G] sensor noise 5 mm, 0.2 deg, 5 mm/s, 0.5 deg/s (1 sigma)",
        DEFAULT_OFFSET,
        noise_std=SENSOR_NOISE_STD,
    ),
    Scenario(
        "surge-only",
        "X0 = 0.3 m only, at rest",
        (0.3, 0.0, 0.0, 0.0, 0.0, 0.0),
    ),
    Scenario(
        "pitch-only",
        "theta0 = 5 deg nose-up only, at rest",
        (0.0, 0.0, math.radians(5.0), 0.0, 0.0, 0.0),
    ),
    Scenario(
        "station-keeping",
        "6-DOF offset 0.3/0.2/0.3 m, roll/pitch 5 deg, yaw 10 deg, at rest, 3-D current "
        "(0.05, 0.03, 0.01) m/s",
        (STATION_KEEPING_POSE[0], STATION_KEEPING_POSE[2], STATION_KEEPING_POSE[4], 0.0, 0.0, 0.0),
        current=(0.05, 0.03, 0.01),
        duration_s=60.0,
        initial_pose=STATION_KEEPING_POSE,
    ),
    # the surface DP vessel's horizontal start (module docstring)
    Scenario(
        "surface-dp",
        "surface DP: X0 = 0.5 m, Y0 = 0.3 m, psi0 = 10 deg, at rest, [G] current "
        "(0.01, 0.005) m/s, 120 s",
        (SURFACE_DP_POSE[0], 0.0, 0.0, 0.0, 0.0, 0.0),
        current=(0.01, 0.005, 0.0),
        duration_s=120.0,
        initial_pose=SURFACE_DP_POSE,
    ),
    Scenario(
        "surface-dp-noisy",
        "surface-dp start, no current, [G] sensor noise as 'noisy', 120 s",
        (SURFACE_DP_POSE[0], 0.0, 0.0, 0.0, 0.0, 0.0),
        current=(0.0, 0.0, 0.0),
        noise_std=SENSOR_NOISE_STD,
        duration_s=120.0,
        initial_pose=SURFACE_DP_POSE,
    ),
    Scenario(
        "rotating-disturbance",
        "at rest on the set-point, a force of 10 % of the azimuth units' thrust turning at "
        "0.75 rad/s in the vehicle's plane (X-Z, or X-Y for a surface vessel), 30 s",
        (0.0,) * 6,
        disturbance_fraction=ROTATING_FRACTION,
        disturbance_rate_rad_s=ROTATING_RATE,
    ),
    # full-scale DP vessels (supply, semisub): their default start
    Scenario(
        "ship-dp",
        "full-scale DP: X0 = 5 m, Y0 = 3 m, psi0 = 10 deg, at rest, [G] current (0.2, 0.1) "
        "m/s, 600 s",
        (SHIP_DP_POSE[0], 0.0, 0.0, 0.0, 0.0, 0.0),
        current=(0.2, 0.1, 0.0),
        duration_s=600.0,
        initial_pose=SHIP_DP_POSE,
    ),
    # the Otter USV (two fixed propellers: held in X and psi, free in sway)
    Scenario(
        "otter-hold",
        "Otter: X0 = 1 m, Y0 = 0.5 m (not held), psi0 = 10 deg, at rest, [G] current "
        "(0.1, 0) m/s along X, 60 s",
        (OTTER_HOLD_POSE[0], 0.0, 0.0, 0.0, 0.0, 0.0),
        current=(0.1, 0.0, 0.0),
        duration_s=60.0,
        initial_pose=OTTER_HOLD_POSE,
    ),
    # REMUS 100 (one propeller and fins: a transit vehicle, held in depth and heading)
    Scenario(
        "transit",
        "REMUS 100 cruising at 2.5 m/s: Z0 = 1 m below the depth set-point, psi0 = 10 deg, 60 s",
        (0.0, TRANSIT_POSE[2], 0.0, TRANSIT_SPEED, 0.0, 0.0),
        duration_s=60.0,
        initial_pose=TRANSIT_POSE,
        initial_velocity=(TRANSIT_SPEED, 0.0, 0.0, 0.0, 0.0, 0.0),
    ),
)

#: Registry of named scenarios, in definition order.
SCENARIOS: dict[str, Scenario] = {s.name: s for s in _SCENARIO_LIST}


def direction_offsets(plane: str = "XZ", n: int = 8, distance: float = 0.3) -> tuple[Scenario, ...]:
    """``n`` set-point changes of ``distance`` (m) in ``plane`` (module docstring), one every
    ``360 / n`` degrees from +X; unregistered scenarios named ``offset-<plane>-<degrees>``."""
    if plane not in DISTURBANCE_PLANES:
        raise InputError(f"plane must be one of {', '.join(DISTURBANCE_PLANES)}, got {plane!r}")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 360:
        raise InputError(f"n must be an integer in [1, 360], got {n!r}")
    d = _real(distance, "distance")
    if d <= 0:
        raise InputError(f"distance must be > 0, got {distance!r}")
    out = []
    for k in range(n):
        deg = 360.0 * k / n
        a, b = d * math.cos(math.radians(deg)), d * math.sin(math.radians(deg))
        name = f"offset-{plane.lower()}-{deg:03.0f}"
        what = f"set-point change {d:g} m at {deg:g} deg from +X towards +{plane[1]}, at rest"
        if plane == "XZ":
            out.append(Scenario(name, what, (a, b, 0.0, 0.0, 0.0, 0.0)))
        else:
            out.append(
                Scenario(
                    name,
                    what,
                    (a, 0.0, 0.0, 0.0, 0.0, 0.0),
                    current=(0.0, 0.0, 0.0),
                    duration_s=120.0,
                    initial_pose=(a, b, 0.0, 0.0, 0.0, 0.0),
                )
            )
    return tuple(out)


def list_scenarios() -> list[str]:
    """Names of the registered scenarios, in definition order."""
    return list(SCENARIOS)


def get_scenario(name: str) -> Scenario:
    """The registered scenario called ``name``.

    Raises
    ------
    InputError
        Unknown name; the message lists the known names.
    """
    try:
        return SCENARIOS[name]
    except (KeyError, TypeError):
        known = ", ".join(SCENARIOS)
        raise InputError(f"unknown scenario {name!r}; known scenarios: {known}") from None
