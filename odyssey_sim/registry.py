"""Controllers by name, and their options as data.

The CLI and the studies look controllers up here; the simulator and the runner take any
:class:`odyssey_sim.interfaces.Controller`. A name is a registered controller
(:data:`CONTROLLERS`) or a user's class given as ``package.module:ClassName`` (a
:class:`~odyssey_sim.interfaces.Controller` subclass with its own ``Config``), so
``odyssey-sim run --controller mypkg.ctrl:MyController`` runs it.

A registered controller is two import paths, its class and its config class: the package itself
imports no controller (the controllers in :mod:`odyssey_sim.controllers` import the package,
never the other way), listing names and options imports only the light config module
(:mod:`odyssey_sim.controllers.configs`), and :func:`controller_class` imports the one asked
for, like a user's.

=====================  ==========================================================
``direct-lqr``         :class:`odyssey_sim.controllers.direct_lqr.DirectLQR` (ideal forces)
``nonlinear-thruster`` :class:`odyssey_sim.controllers.nonlinear_thruster.NonlinearThruster`
``split-zoh``          :class:`odyssey_sim.controllers.split_zoh.SplitZOH` (k azimuth units)
``dp-allocation``      :class:`odyssey_sim.controllers.dp_allocation.DPAllocation`
``transit-lqr``        :class:`odyssey_sim.controllers.transit_lqr.TransitLQR` (fins, REMUS 100)
=====================  ==========================================================
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import sys
import typing
from dataclasses import dataclass
from typing import Any

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import BOUND_KEYS, Controller, ControllerConfig, field_kind

_CONTROLLERS_PACKAGE = "odyssey_sim.controllers"
#: Registered controllers: name -> (``module:Class``, ``module:ConfigClass``).
CONTROLLERS: dict[str, tuple[str, str]] = {
    "direct-lqr": (
        f"{_CONTROLLERS_PACKAGE}.direct_lqr:DirectLQR",
        f"{_CONTROLLERS_PACKAGE}.configs:DirectLQRConfig",
    ),
    "nonlinear-thruster": (
        f"{_CONTROLLERS_PACKAGE}.nonlinear_thruster:NonlinearThruster",
        f"{_CONTROLLERS_PACKAGE}.configs:NonlinearThrusterConfig",
    ),
    "split-zoh": (
        f"{_CONTROLLERS_PACKAGE}.split_zoh:SplitZOH",
        f"{_CONTROLLERS_PACKAGE}.configs:SplitZOHConfig",
    ),
    "dp-allocation": (
        f"{_CONTROLLERS_PACKAGE}.dp_allocation:DPAllocation",
        f"{_CONTROLLERS_PACKAGE}.configs:DPAllocationConfig",
    ),
    "transit-lqr": (
        f"{_CONTROLLERS_PACKAGE}.transit_lqr:TransitLQR",
        f"{_CONTROLLERS_PACKAGE}.configs:TransitLQRConfig",
    ),
}


@dataclass(frozen=True)
class OptionSpec:
    """One controller option as the command line sees it.

    ``name`` (Python), ``flag`` (``--name-with-dashes``), ``kind`` (``float``, ``int``,
    ``str``, ``bool``), ``default``, ``help``, ``choices`` (or ``None``), ``optional`` (the
    default is ``None``: "derived", e.g. a force limit from the vehicle), ``metadata`` (the
    bounds of :data:`odyssey_sim.interfaces.BOUND_KEYS`).
    """

    name: str
    flag: str
    kind: type
    default: Any
    help: str
    choices: tuple[str, ...] | None
    optional: bool
    #: the remaining ``option(...)`` metadata: bounds ``low``, ``high``, ``low_open``
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)


def list_controllers() -> list[str]:
    """Registered controller names."""
    return list(CONTROLLERS)


def controller_class(name: str) -> type[Controller]:
    """The class of a registered name or of ``package.module:ClassName``."""
    if not isinstance(name, str):
        raise InputError(f"controller must be a name, got {name!r}", "controller")
    if name in CONTROLLERS:
        return _load(CONTROLLERS[name][0])
    if ":" not in name:
        known = ", ".join(CONTROLLERS)
        raise InputError(
            f"controller must be one of {known} or package.module:ClassName; got {name!r}",
            "controller",
        )
    # like uvicorn's --app-dir ".": a module in the working folder is found from a console
    # script too (whose sys.path starts at its bin folder, not at the working folder)
    if os.getcwd() not in sys.path:
        sys.path.append(os.getcwd())
    return _load(name)


def _load(name: str) -> type[Controller]:
    """Import the controller class ``package.module:ClassName`` and check what it is. A user's
    module (not :mod:`odyssey_sim.controllers`) is imported by
    :func:`odyssey_sim.usercode.import_user_module`: a name that does not resolve is an
    InputError, an exception or ``sys.exit`` at its import a UserCodeError (exit status 3)."""
    from odyssey_sim.usercode import import_user_module, split_reference

    form = "a registered name or package.module:ClassName"
    module_name, class_name = split_reference(name, "controller", "controller", form)
    if module_name == _CONTROLLERS_PACKAGE or module_name.startswith(_CONTROLLERS_PACKAGE + "."):
        module = importlib.import_module(module_name)  # ours: a failure is our bug
    else:
        module = import_user_module(module_name, f"controller {name!r}", "controller")
    cls = getattr(module, class_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise InputError(
            f"controller {name!r}: {class_name!r} in {module_name!r} is not a "
            "odyssey_sim.interfaces.Controller subclass",
            "controller",
        )
    if not (isinstance(cls.Config, type) and issubclass(cls.Config, ControllerConfig)):
        raise InputError(f"controller {name!r}: its Config is not a ControllerConfig", "controller")
    return cls


def controller_config(name: str) -> type[ControllerConfig]:
    """The config class of controller ``name`` (a registered one without importing it)."""
    if isinstance(name, str) and name in CONTROLLERS:
        module_name, _, class_name = CONTROLLERS[name][1].partition(":")
        return getattr(importlib.import_module(module_name), class_name)
    return controller_class(name).Config


def controller_options(name: str) -> list[OptionSpec]:
    """Every option of controller ``name`` that the command line can set."""
    config = controller_config(name)
    hints = typing.get_type_hints(config)
    out = []
    for f in dataclasses.fields(config):
        if not f.metadata.get("cli", False):
            continue
        kind, optional = field_kind(hints[f.name])
        if kind is object:
            continue
        out.append(
            OptionSpec(
                name=f.name,
                flag="--" + f.name.replace("_", "-"),
                kind=kind,
                default=f.default,
                help=f.metadata.get("help", ""),
                choices=f.metadata.get("choices"),
                optional=optional,
                metadata={k: v for k, v in f.metadata.items() if k in BOUND_KEYS},
            )
        )
    return out


def make_controller(name: str, **options: object) -> Controller:
    """Build controller ``name`` with keyword ``options`` (the fields of its ``Config``).

    When ``name`` is the ``vehicle``'s own default controller
    (:attr:`~odyssey_sim.vehicles.spec.VehicleSpec.default_controller`), the vehicle's
    ``default_controller_options`` come first and ``options`` override them: every command,
    study and the Python API then build the same controller for it (e.g. the surface vessels'
    ``dp-allocation`` with integral action against their current).

    Raises
    ------
    InputError
        Unknown name (the message lists the known ones), unknown option (``parameter`` names
        it), an option outside its ``option()`` metadata (NaN/inf, ``cycle <= 0``, ``n < 1``,
        a bool or int of the wrong type: checked by the config itself,
        :meth:`odyssey_sim.interfaces.ControllerConfig.__post_init__`), ``Q`` not PSD, ``R``
        not PD, a held-DOF set the design cannot hold (``dofs``), ...
    """
    cls = controller_class(name)
    vehicle = options.get("vehicle")
    if vehicle is not None:
        from odyssey_sim.vehicles.catalog import get_vehicle

        spec = get_vehicle(vehicle)  # resolved once (a module:function is called once)
        own = dict(spec.default_controller_options) if spec.default_controller == name else {}
        options = {**own, **options, "vehicle": spec}
    return cls(cls.make_config(**options))
