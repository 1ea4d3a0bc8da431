"""Controllers by name. Only the CLI (and the cycle-time sweep helper) look controllers up here;
the simulator and the runner take any :class:`controllers.base.Controller`.

=====================  ==========================================================
``direct-lqr``         :class:`controllers.direct_lqr.DirectLQR` (ideal forces)
``nonlinear-thruster`` :class:`controllers.nonlinear_thruster.NonlinearThruster`
``split-zoh``          :class:`controllers.split_zoh.SplitZOH`
=====================  ==========================================================
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable

import numpy as np

from controllers.base import Controller
from controllers.direct_lqr import DirectLQR
from controllers.nonlinear_thruster import NonlinearThruster
from controllers.split_zoh import SplitZOH
from odyssey_sim.errors import InputError
from odyssey_sim.vehicles.params import VehicleParams

CONTROLLERS: dict[str, Callable[..., Controller]] = {
    DirectLQR.name: DirectLQR,
    NonlinearThruster.name: NonlinearThruster,
    SplitZOH.name: SplitZOH,
}


def list_controllers() -> list[str]:
    """Registered controller names."""
    return list(CONTROLLERS)


def controller_options(name: str) -> list[str]:
    """Keyword options accepted by controller ``name``."""
    factory = _factory(name)
    return [p for p in inspect.signature(factory).parameters]


def _factory(name: str) -> Callable[..., Controller]:
    try:
        return CONTROLLERS[name]
    except (KeyError, TypeError):
        known = ", ".join(CONTROLLERS)
        raise InputError(f"unknown controller {name!r}; known controllers: {known}") from None


def _check_finite(key: str, value: object) -> None:
    if value is None or isinstance(value, str):
        return
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not math.isfinite(float(value)):
            raise InputError(f"option {key!r} must be finite, got {value!r}")
        return
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return  # not numeric (e.g. VehicleParams): the controller validates it
    if not np.all(np.isfinite(arr)):
        raise InputError(f"option {key!r} contains NaN or inf entries")


def make_controller(name: str, **options: object) -> Controller:
    """Build controller ``name`` with keyword ``options`` (see each class for its options).

    Raises
    ------
    InputError
        Unknown name (the message lists the known ones), unknown option, NaN/inf option,
        ``cycle <= 0``, ``n < 1``, ``Q`` not PSD, ``R`` not PD, ``a <= 0``, ``b < 0``, ...
    """
    factory = _factory(name)
    accepted = controller_options(name)
    if "params" in options and not isinstance(options["params"], VehicleParams):
        raise InputError(f"params must be a VehicleParams, got {type(options['params']).__name__}")
    for key, value in options.items():
        if key not in accepted:
            raise InputError(
                f"controller {name!r} has no option {key!r}; options: {', '.join(accepted)}"
            )
        _check_finite(key, value)
    return factory(**options)
