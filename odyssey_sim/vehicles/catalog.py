"""Registered vehicles by name: ``odyssey-sim vehicles`` lists them, ``--vehicle NAME`` picks one.

A registered vehicle is a *builder* ``parameters -> VehicleSpec`` with its default parameter
set, so studies can rebuild it from perturbed parameters (:func:`rebuild`). A user's vehicle
needs no registration: pass its :class:`~odyssey_sim.vehicles.spec.VehicleSpec` to the Python
API, :func:`register` it to make it available by name, or name a function of its own module
as ``package.module:function`` (called with no arguments, it returns the VehicleSpec): every
command's ``--vehicle`` takes that form. Such a module is imported by
:func:`odyssey_sim.usercode.import_user_module`: a name that does not resolve is an
:class:`~odyssey_sim.errors.InputError`, an exception or ``sys.exit`` at its import, in the
function, or a result that is not a VehicleSpec a :class:`~odyssey_sim.errors.UserCodeError`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from odyssey_sim.errors import InputError
from odyssey_sim.vehicles.csad import DEFAULT_CSAD_PARAMS, csad
from odyssey_sim.vehicles.odyssey4 import odyssey4, odyssey4_twin
from odyssey_sim.vehicles.otter import DEFAULT_OTTER_PARAMS, otter
from odyssey_sim.vehicles.params import DEFAULT_PARAMS
from odyssey_sim.vehicles.remus100 import DEFAULT_REMUS100_PARAMS, remus100
from odyssey_sim.vehicles.semisub import DEFAULT_SEMISUB_PARAMS, semisub
from odyssey_sim.vehicles.spec import VehicleSpec
from odyssey_sim.vehicles.supply import DEFAULT_SUPPLY_PARAMS, supply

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
    # Fossen's models (Python Vehicle Simulator data): docs/vehicles.md
    "supply": Registration(supply, DEFAULT_SUPPLY_PARAMS),  # type: ignore[arg-type]
    "semisub": Registration(semisub, DEFAULT_SEMISUB_PARAMS),  # type: ignore[arg-type]
    "otter": Registration(otter, DEFAULT_OTTER_PARAMS),  # type: ignore[arg-type]
    "remus100": Registration(remus100, DEFAULT_REMUS100_PARAMS),  # type: ignore[arg-type]
}
_CACHE: dict[str, VehicleSpec] = {}
#: Vehicles built by a user's ``module:function``, by that reference and by the spec's name.
_USER: dict[str, VehicleSpec] = {}


def register(name: str, builder: Callable[[object], VehicleSpec], parameters: object) -> None:
    """Make ``builder(parameters)`` available as vehicle ``name`` (it must build that name)."""
    from odyssey_sim.usercode import call_user

    if not isinstance(name, str) or not name.strip() or ":" in name:
        raise InputError(f"name must be a non-empty vehicle name without ':', got {name!r}", "name")
    if not callable(builder):
        raise InputError(
            f"builder must be a callable parameters -> VehicleSpec, got {builder!r}", "builder"
        )
    if parameters is None:
        raise InputError("parameters must be the builder's parameter set, got None", "parameters")
    spec = call_user(f"vehicle builder for {name!r}", "builder(parameters)", builder, parameters)
    if not isinstance(spec, VehicleSpec) or spec.name != name:
        raise InputError(
            f"builder must return a VehicleSpec named {name!r}, got {_what(spec)}", "builder"
        )
    _REGISTRY[name] = Registration(builder, parameters)
    _CACHE[name] = spec


def _what(value: object) -> str:
    if isinstance(value, VehicleSpec):
        return f"a VehicleSpec named {value.name!r}"
    return f"{type(value).__name__} {value!r}"[:120]


def user_vehicle(reference: str) -> VehicleSpec:
    """The VehicleSpec returned by the user's function ``package.module:function`` (called once
    with no arguments; the result is kept, also under its own name)."""
    from odyssey_sim.usercode import call_user, import_user_module, split_reference

    if reference in _USER:
        return _USER[reference]
    form = f"a registered vehicle ({', '.join(_REGISTRY)}) or package.module:function"
    module_name, attribute = split_reference(reference, "vehicle", "vehicle", form)
    owner = f"vehicle {reference!r}"
    module = import_user_module(module_name, owner, "vehicle")
    fn = getattr(module, attribute, None)
    if not callable(fn) or isinstance(fn, type) and issubclass(fn, VehicleSpec):
        raise InputError(
            f"{owner}: {attribute!r} in {module_name!r} is not a function returning a "
            f"VehicleSpec (got {type(fn).__name__})",
            "vehicle",
        )
    spec = call_user(owner, f"{attribute}()", fn)
    if not isinstance(spec, VehicleSpec):
        from odyssey_sim.errors import UserCodeError

        raise UserCodeError(
            f"{owner}: {attribute}() returned {_what(spec)}, not an "
            "odyssey_sim.vehicles.spec.VehicleSpec",
            owner,
            f"{attribute}()",
        )
    _USER[reference] = spec
    if spec.name not in _REGISTRY:
        _USER.setdefault(spec.name, spec)
    return spec


def vehicle_names() -> list[str]:
    """Registered vehicle names, the default first."""
    return list(_REGISTRY)


def default_parameters(name: str) -> object:
    """The parameters registered vehicle ``name`` is built from by default."""
    get_vehicle(name)  # an unknown name fails with the usual error
    if name not in _REGISTRY:  # a user's module:function vehicle: built from no parameters
        raise InputError(
            f"vehicle {name!r} is not registered: it has no parameters (register() it)", "vehicle"
        )
    return _REGISTRY[name].default_parameters


def get_vehicle(vehicle: str | VehicleSpec = DEFAULT_VEHICLE) -> VehicleSpec:
    """The registered vehicle ``name`` (a :class:`VehicleSpec` is returned as it is)."""
    if isinstance(vehicle, VehicleSpec):
        return vehicle
    if isinstance(vehicle, str) and vehicle not in _REGISTRY:
        if vehicle in _USER:
            return _USER[vehicle]
        if ":" in vehicle:
            return user_vehicle(vehicle)
    if not isinstance(vehicle, str) or vehicle not in _REGISTRY:
        known = ", ".join(_REGISTRY)
        raise InputError(
            f"vehicle must be one of {known} or package.module:function; got {vehicle!r}",
            "vehicle",
        )
    if vehicle not in _CACHE:
        reg = _REGISTRY[vehicle]
        _CACHE[vehicle] = reg.builder(reg.default_parameters)
    return _CACHE[vehicle]


def rebuild(vehicle: VehicleSpec, parameters: object) -> VehicleSpec:
    """``vehicle`` rebuilt from other ``parameters`` (a perturbed plant of the same design)."""
    if not isinstance(vehicle, VehicleSpec):
        raise InputError(f"vehicle must be a VehicleSpec, got {_what(vehicle)}", "vehicle")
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
