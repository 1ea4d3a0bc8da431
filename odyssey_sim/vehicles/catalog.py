"""Registered vehicles by name: ``odyssey-sim vehicles`` lists them, ``--vehicle NAME`` picks one.

A registered vehicle is a *builder* ``parameters -> VehicleSpec`` with its default parameter
set, so studies can rebuild it from perturbed parameters (:func:`rebuild`). A user's vehicle
needs no registration: pass its :class:`~odyssey_sim.vehicles.spec.VehicleSpec` to the Python
API, or :func:`register` it to make it available by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from odyssey_sim.errors import InputError
from odyssey_sim.vehicles.csad import DEFAULT_CSAD_PARAMS, csad
from odyssey_sim.vehicles.odyssey4 import odyssey4, odyssey4_twin
from odyssey_sim.vehicles.params import DEFAULT_PARAMS
from odyssey_sim.vehicles.spec import VehicleSpec

DEFAULT_VEHICLE = "odyssey4"


@dataclass(frozen=True)
class Registration:
    """A builder and the parameters it is built from by default."""

    builder: Callable[[object], VehicleSpec]
    default_parameters: object


_REGISTRY: dict[str, Registration] = {
    "odyssey4": Registration(odyssey4, DEFAULT_PARAMS),  # type: ignore[arg-type]
    "odyssey4-twin": Registration(odyssey4_twin, DEFAULT_PARAMS),  # type: ignore[arg-type]
    "csad": Registration(csad, DEFAULT_CSAD_PARAMS),  # type: ignore[arg-type]
}
_CACHE: dict[str, VehicleSpec] = {}


def register(name: str, builder: Callable[[object], VehicleSpec], parameters: object) -> None:
    """Make ``builder(parameters)`` available as vehicle ``name`` (it must build that name)."""
    spec = builder(parameters)
    if not isinstance(spec, VehicleSpec) or spec.name != name:
        raise InputError(f"builder for {name!r} must return a VehicleSpec named {name!r}")
    _REGISTRY[name] = Registration(builder, parameters)
    _CACHE[name] = spec


def vehicle_names() -> list[str]:
    """Registered vehicle names, the default first."""
    return list(_REGISTRY)


def default_parameters(name: str) -> object:
    """The parameters registered vehicle ``name`` is built from by default."""
    get_vehicle(name)  # an unknown name fails with the usual error
    return _REGISTRY[name].default_parameters


def get_vehicle(vehicle: str | VehicleSpec = DEFAULT_VEHICLE) -> VehicleSpec:
    """The registered vehicle ``name`` (a :class:`VehicleSpec` is returned as it is)."""
    if isinstance(vehicle, VehicleSpec):
        return vehicle
    if not isinstance(vehicle, str) or vehicle not in _REGISTRY:
        known = ", ".join(_REGISTRY)
        raise InputError(f"vehicle must be one of {known}; got {vehicle!r}", "vehicle")
    if vehicle not in _CACHE:
        reg = _REGISTRY[vehicle]
        _CACHE[vehicle] = reg.builder(reg.default_parameters)
    return _CACHE[vehicle]


def rebuild(vehicle: VehicleSpec, parameters: object) -> VehicleSpec:
    """``vehicle`` rebuilt from other ``parameters`` (a perturbed plant of the same design)."""
    reg = _REGISTRY.get(vehicle.name)
    if reg is None:
        raise InputError(
            f"vehicle {vehicle.name!r} is not registered: cannot rebuild it from parameters"
        )
    if not isinstance(parameters, type(reg.default_parameters)):
        raise InputError(
            f"params of vehicle {vehicle.name!r} must be a "
            f"{type(reg.default_parameters).__name__}, got {type(parameters).__name__}",
            "params",
        )
    return reg.builder(parameters)
