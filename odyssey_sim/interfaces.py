"""The plant's input and output types and the controller interface, shared by the simulator,
the runner and every controller.

A controller sees a :class:`Measurement` and returns a :class:`PlantCommand`. Both are keyed by
the actuator names of the vehicle description (:mod:`odyssey_sim.vehicles.spec`), so the same
types serve a vehicle with one azimuth unit or six. Frames and signs:
:mod:`odyssey_sim.conventions`.

A controller is a :class:`Controller` subclass with a frozen :class:`ControllerConfig`
dataclass (``Config``). The config is the single place an option is written: its fields (with
``metadata["help"]``) give the registry's option names, the command line's flags and defaults,
:meth:`Controller.describe` and the recording's properties, and a Monte Carlo study redesigns a
controller on a perturbed plant with :meth:`Controller.redesigned`
(``dataclasses.replace(config, vehicle=...)``). The runner calls :meth:`Controller.update`
every ``update_period`` seconds. These types live here, beside the plant's I/O, so that the
package imports no controller: the controllers (:mod:`odyssey_sim.controllers`) import the
package, never the other way.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from odyssey_sim import validation
from odyssey_sim.errors import InputError
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.vehicles.spec import AzimuthUnit, VehicleSpec

__all__ = [
    "Controller",
    "ControllerConfig",
    "LinearFeedback",
    "Measurement",
    "PlantCommand",
    "UnitCommand",
    "option",
]

_EMPTY: Mapping = MappingProxyType({})


@dataclass(frozen=True)
class Measurement:
    """What a controller may see at time ``t``.

    Attributes
    ----------
    t : simulation time (s).
    state : paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` (m, m, rad, m/s, m/s, rad/s),
        with the scenario's sensor noise when it has some.
    unit_angles : accumulated angle of each azimuth unit by name (rad, no wrap).
    unit_rates : each unit's rate relative to the hull (rad/s).
    pose : 6-DOF pose ``[X, Y, Z, phi, theta, psi]`` (m, rad), or ``None`` where the source
        gives only the paper state.
    pose_rate : its time derivative ``[Xdot, Ydot, Zdot, phidot, thetadot, psidot]``.
    """

    t: float
    state: np.ndarray
    unit_angles: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    unit_rates: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    pose: np.ndarray | None = None
    pose_rate: np.ndarray | None = None


@dataclass(frozen=True)
class UnitCommand:
    """Commands of one azimuth unit, held until the next command.

    Attributes
    ----------
    thrust : commanded thrust of each of the unit's thrusters (N, signed), in the unit's
        thruster order; the plant clips each at its limit.
    rate : rate command, or the rate feed-forward of the angle ramp (rad/s).
    angle : accumulated angle reference at the command time (rad), or ``None`` for a pure rate
        command. With an angle the drive's position loop tracks ``angle + rate (t - t_cmd)``.
    """

    thrust: tuple[float, ...] = ()
    rate: float = 0.0
    angle: float | None = None


@dataclass(frozen=True)
class PlantCommand:
    """Actuator commands, held by the plant until the next command.

    Attributes
    ----------
    units : :class:`UnitCommand` by azimuth-unit name (a unit left out: no thrust, zero rate).
    fixed : thrust of fixed thrusters by name (N, signed; left out: 0).
    controls : the commanded angle of each control fin (rad) and shaft speed of each
        propeller (rpm) by name (``VehicleSpec.controls``; left out: 0).
    ideal_wrench : the direct-LQR idealisation, body wrench ``[X, Y, Z, K, M, N]`` (N, N m) at
        the vehicle's ideal-wrench point, or ``None``. Only a controller whose
        ``uses_ideal_wrench`` is true may send it (the plant then has those actuators).
    subinterval : split-ZOH sub-interval index in force (for recordings), ``None`` otherwise.
    """

    units: Mapping[str, UnitCommand] = field(default_factory=lambda: _EMPTY)
    fixed: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    controls: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    ideal_wrench: tuple[float, ...] | None = None
    subinterval: int | None = None


#: Default rate of the continuous-time controllers (Hz): the 2 ms physics step of the paper
#: reproduction, now a property of the controller and not of the plant.
DEFAULT_CONTROL_RATE_HZ = 500.0


#: The ``option()`` metadata keys a config field is validated from (see :func:`option`).
BOUND_KEYS: tuple[str, ...] = ("low", "high", "low_open", "high_open")


def option(default: Any, help: str, *, cli: bool = True, **metadata: Any) -> Any:
    """A config field with its help text and the rule its value must meet.

    ``cli=False`` keeps it off the command line (matrices such as ``Q``). ``choices=(...)``
    lists accepted strings; ``low``, ``high`` (bounds, ``None`` = unbounded), ``low_open``,
    ``high_open`` (exclude them) bound a number. :class:`ControllerConfig` checks every field
    against these once, when the config is built (:func:`check_field`); the command line
    derives its flags from the same metadata, so no bound is written twice.
    """
    if isinstance(default, (list, dict, np.ndarray)):
        raise TypeError("use a tuple for sequence defaults (configs are frozen)")
    unknown = sorted(set(metadata) - {"choices", *BOUND_KEYS})
    if unknown:
        raise TypeError(f"option(): unknown metadata {unknown}")
    return field(default=default, metadata={"help": help, "cli": cli, **metadata})


def field_kind(annotation: Any) -> tuple[type, bool]:
    """``(scalar type, optional)`` of a config field's annotation: ``float``, ``int``,
    ``str``, ``bool`` or ``object`` (anything else, e.g. a tuple), and whether ``None`` is
    accepted (``X | None``)."""
    hint = annotation
    optional = False
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        optional = len(args) < len(typing.get_args(hint))
        hint = args[0] if len(args) == 1 else object
    return (hint if hint in (float, int, str, bool) else object), optional


def check_field(f: dataclasses.Field, kind: type, optional: bool, value: Any) -> Any:
    """``value`` checked against field ``f``'s type ``kind`` and ``option()`` metadata, in
    :mod:`odyssey_sim.validation`'s wording (InputError naming the field); a float field's
    value is returned as a ``float``.

    Bools must be ``True``/``False``, ints real integers (not ``4.0``, not ``True``), floats
    finite real numbers within the bounds, strings one of ``choices`` when given; a field of
    any other type (a tuple such as ``Q``) must hold finite numbers where it holds numbers
    (its shape is the controller's to check: it depends on the held DOFs).
    """
    name = f.name
    meta = f.metadata
    if value is None and (optional or f.default is None):
        return None
    if kind is bool:
        return validation.boolean(value, name)
    if kind is int:
        return validation.integer(value, name, low=meta.get("low"), high=meta.get("high"))
    if kind is float:
        bounds = {k: meta[k] for k in BOUND_KEYS if k in meta}
        return validation.real_number(value, name, **bounds)
    if kind is str:
        if meta.get("choices") is not None:
            return validation.choice(value, name, tuple(meta["choices"]))
        return value  # free text (e.g. ``dofs``): its own parser words its errors
    _check_finite_entries(name, value)
    return value


def _check_finite_entries(name: str, value: Any) -> None:
    """InputError when a numeric (array-like) ``value`` has NaN or inf entries."""
    if isinstance(value, (str, VehicleSpec)):
        return
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return  # not numbers (e.g. forbidden sectors' unit names): the controller checks it
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got NaN or inf entries", name)


@functools.cache
def _field_kinds(cls: type) -> tuple[tuple[dataclasses.Field, type, bool], ...]:
    """Every field of config class ``cls`` with its :func:`field_kind` (resolved once)."""
    hints = typing.get_type_hints(cls)
    return tuple((f, *field_kind(hints[f.name])) for f in dataclasses.fields(cls))


@dataclass(frozen=True)
class ControllerConfig:
    """Options every controller has: the vehicle it is designed for."""

    vehicle: VehicleSpec | str = option(
        DEFAULT_VEHICLE, "vehicle the design model is built from", cli=False
    )

    def __post_init__(self) -> None:
        """Check every field once, from its type and ``option()`` metadata (:func:`check_field`);
        the vehicle must be a :class:`VehicleSpec` or a registered name."""
        for f, kind, optional in _field_kinds(type(self)):
            if f.name == "vehicle":
                get_vehicle(self.vehicle)
                continue
            value = getattr(self, f.name)
            checked = check_field(f, kind, optional, value)
            if checked is not value:
                object.__setattr__(self, f.name, checked)

    def spec(self) -> VehicleSpec:
        """The vehicle description (a registered name resolved)."""
        return get_vehicle(self.vehicle)

    def describe(self) -> dict[str, Any]:
        """JSON-ready values of every option (the vehicle by name)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "vehicle":
                value = get_vehicle(value).name
            elif isinstance(value, np.ndarray):
                value = value.tolist()
            elif isinstance(value, tuple):
                value = [list(v) if isinstance(v, tuple) else v for v in value]
            out[f.name] = value
        return out


class Controller(ABC):
    """Base class of every controller.

    Class attributes: ``name`` (registry name), ``Config`` (its config dataclass),
    ``uses_ideal_wrench`` (it commands the ideal body wrench, so the plant needs those
    actuators). Instance attributes set by the subclass: ``update_period`` (s between
    :meth:`update` calls), ``continuous_time`` (see below), ``cycle_s`` (its cycle time Δt,
    ``None`` for a continuous controller) and ``steady_unit_rates`` (each unit's rate relative
    to the hull in the controller's steady cycle, rad/s: the runner starts the units there
    unless asked to spin up from rest, whose reaction torque pitches the vehicle).
    """

    name: ClassVar[str] = "controller"
    Config: ClassVar[type[ControllerConfig]] = ControllerConfig
    uses_ideal_wrench: ClassVar[bool] = False

    update_period: float = 1.0 / DEFAULT_CONTROL_RATE_HZ
    cycle_s: float | None = None
    #: The update law is a continuous-time one sampled every ``update_period``: on a physics
    #: step coarser than that period the runner samples it every step instead (a discrete-time
    #: design, whose period is part of the design, is refused there).
    continuous_time: bool = False

    def __init__(self, config: ControllerConfig | None = None, **options: Any) -> None:
        if config is not None and options:
            raise InputError("give either a config or keyword options, not both")
        if config is None:
            config = self.make_config(**options)
        elif not isinstance(config, self.Config):
            raise InputError(
                f"controller {self.name!r} needs a {self.Config.__name__}, got {config!r}"
            )
        self.config = config
        self.vehicle = config.spec()
        self.steady_unit_rates: Mapping[str, float] = {}
        #: Each unit's angle at the run's first sample instant in the controller's steady
        #: cycle (rad): the runner starts the units there unless the scenario
        #: forces an angle. Empty: no preference (the units start at 0).
        self.steady_unit_angles: Mapping[str, float] = {}
        #: The DOFs this design holds (the runner scores these): the vehicle's by default; a
        #: design that holds others (e.g. all six of odyssey4) sets its own.
        self.held_dofs: tuple[str, ...] = tuple(self.vehicle.held_dofs)

    @classmethod
    def make_config(cls, **options: Any) -> ControllerConfig:
        """``Config(**options)``, an unknown option named with the accepted ones."""
        known = [f.name for f in dataclasses.fields(cls.Config)]
        for key in options:
            if key not in known:
                raise InputError(
                    f"{key} is not an option of controller {cls.name!r}; its options: "
                    f"{', '.join(known)}",
                    key,
                )
        return cls.Config(**options)

    def redesigned(self, vehicle: VehicleSpec) -> Controller:
        """The same design recomputed for another (e.g. perturbed) ``vehicle``."""
        return type(self)(dataclasses.replace(self.config, vehicle=vehicle))

    @abstractmethod
    def reset(self, measurement: Measurement) -> None:
        """Prepare for a run starting at ``measurement`` (clears all internal state)."""

    @abstractmethod
    def update(self, measurement: Measurement) -> PlantCommand:
        """Return the actuator commands to hold until the next update."""

    def linear_feedback(self) -> LinearFeedback | None:
        """The update law as a :class:`LinearFeedback` if it is exactly one (the runner may then
        evaluate it inside the compiled step loop, with no Python call per step), else
        ``None`` (the default: the runner calls :meth:`update`)."""
        return None

    def describe(self) -> dict[str, object]:
        """Design parameters for recordings and metrics (JSON-serialisable)."""
        return {
            "name": self.name,
            "update_period": self.update_period,
            "cycle_s": self.cycle_s,
            **self.config.describe(),
        }


def single_unit(vehicle: VehicleSpec, controller: str) -> AzimuthUnit:
    """The vehicle's one azimuth unit, for the one-unit designs of the paper."""
    if len(vehicle.azimuth_units) != 1:
        raise InputError(
            f"vehicle {vehicle.name!r} has {len(vehicle.azimuth_units)} azimuth units; "
            f"controller {controller!r} is the paper's one-unit design",
            "vehicle",
        )
    return vehicle.azimuth_units[0]


def equal_split(unit: AzimuthUnit, total: float) -> tuple[float, ...]:
    """A unit's total thrust ``total`` (N) shared equally by its (parallel) thrusters."""
    share = total / len(unit.thrusters)
    return (share,) * len(unit.thrusters)


def control_period(rate_hz: float) -> float:
    """``1 / rate`` (s) of a control rate in Hz.

    The registered configs bound their rate in its ``option()`` metadata; this checks only the
    function's own domain (a finite rate > 0), for a user's config that declares no bounds.
    """
    return 1.0 / validation.real_number(rate_hz, "control_rate_hz", low=0.0, low_open=True)


# ---- linear-feedback fast path ----------------------------------------------------
@dataclass(frozen=True)
class LinearFeedback:
    """A memoryless update law ``u = sat(-K x)`` on the paper state, sent as ideal wrench.

    ``x = [X, Z, theta, Xdot, Zdot, thetadot]`` (m, rad, m/s, rad/s) from the measurement;
    ``K`` (r x 6); ``sat`` scales ``u`` down to 2-norm ``limit`` (N) when it is larger
    (``math.inf``: no limit); ``u[i]`` is component ``axes[i]`` (0..5 = X, Y, Z, K, M, N) of
    :attr:`PlantCommand.ideal_wrench`, the other components zero. :meth:`evaluate` uses plain
    float arithmetic in a fixed order (row sums left to right) so that the compiled loop
    (:class:`odyssey_sim.plant.compiled_step.FeedbackRun`) reproduces it bit for bit.
    """

    K: tuple[tuple[float, ...], ...]
    limit: float
    axes: tuple[int, ...]

    def evaluate(self, state: Any) -> list[float]:
        """``sat(-K x)`` (N) of one paper state ``x``."""
        x = [float(v) for v in state]
        u = []
        for row in self.K:
            s = 0.0
            for k, v in zip(row, x, strict=True):
                s += k * v
            u.append(-s)
        sq = 0.0
        for v in u:
            sq += v * v
        mag = math.sqrt(sq)
        if mag > self.limit:
            u = [v * (self.limit / mag) for v in u]
        return u

    def command(self, state: Any) -> PlantCommand:
        """The :class:`PlantCommand` of :meth:`evaluate`."""
        wrench = [0.0] * 6
        for axis, v in zip(self.axes, self.evaluate(state), strict=True):
            wrench[axis] = v
        return PlantCommand(ideal_wrench=tuple(wrench))
