"""The controller registry, as the controllers' package shows it (:mod:`odyssey_sim.registry`
owns it: the package looks controllers up by import path and never imports one statically)."""

from odyssey_sim.registry import (
    CONTROLLERS,
    controller_class,
    controller_config,
    controller_options,
    list_controllers,
    make_controller,
)

__all__ = [
    "CONTROLLERS",
    "controller_class",
    "controller_config",
    "controller_options",
    "list_controllers",
    "make_controller",
]
