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
=====================  ==========================================================
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import sys
import types
import typing
from dataclasses import dataclass
from typing import Any

import numpy as np

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller, ControllerConfig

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
}


@dataclass(frozen=True)
class OptionSpec:
    """One controller option as the command line sees it.

    ``name`` (Python), ``flag`` (``--name-with-dashes``), ``kind`` (``float``, ``int``,
    ``str``, ``bool``), ``default``, ``help``, ``choices`` (or ``None``), ``optional`` (the
    default is ``None``: "derived", e.g. a force limit from the vehicle).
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
    """Import the controller class ``package.module:ClassName`` and check what it is."""
    module_name, _, class_name = name.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise InputError(f"controller {name!r}: cannot import {module_name!r} ({exc})") from None
    cls = getattr(module, class_name, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise InputError(
            f"controller {name!r}: {class_name!r} in {module_name!r} is not a "
            "odyssey_sim.interfaces.Controller subclass"
        )
    if not (isinstance(cls.Config, type) and issubclass(cls.Config, ControllerConfig)):
        raise InputError(f"controller {name!r}: its Config is not a ControllerConfig")
    return cls


def _kind(annotation: Any) -> tuple[type, bool]:
    """``(scalar type, optional)`` of a config field's annotation."""
    hint = annotation
    optional = False
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        optional = len(args) < len(typing.get_args(hint))
        hint = args[0] if len(args) == 1 else object
    return (hint if hint in (float, int, str, bool) else object), optional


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
        kind, optional = _kind(hints[f.name])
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
                metadata={k: v for k, v in f.metadata.items() if k in ("low", "high", "low_open")},
            )
        )
    return out


def _check_finite(key: str, value: object) -> None:
    if value is None or isinstance(value, str):
        return
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(float(value)):
            raise InputError(f"{key} must be a finite number, got {value!r}", key)
        return
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return  # not numeric (e.g. a VehicleSpec): the controller validates it
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{key} must be finite, got NaN or inf entries", key)


def make_controller(name: str, **options: object) -> Controller:
    """Build controller ``name`` with keyword ``options`` (the fields of its ``Config``).

    Raises
    ------
    InputError
        Unknown name (the message lists the known ones), unknown option (``parameter`` names
        it), NaN/inf option, ``cycle <= 0``, ``n < 1``, ``Q`` not PSD, ``R`` not PD, ...
    """
    cls = controller_class(name)
    for key, value in options.items():
        _check_finite(key, value)
    return cls(cls.make_config(**options))
