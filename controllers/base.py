"""The controller interface, as the controllers' package shows it.

The types themselves live in :mod:`odyssey_sim.interfaces`, beside the plant's I/O, so that the
package never imports a controller; this module names them for code that thinks of them as the
controllers' base (``from odyssey_sim.controllers.base import Controller``).
"""

from odyssey_sim.interfaces import (
    Controller,
    ControllerConfig,
    LinearFeedback,
    Measurement,
    PlantCommand,
    UnitCommand,
    option,
)

__all__ = [
    "Controller",
    "ControllerConfig",
    "LinearFeedback",
    "Measurement",
    "PlantCommand",
    "UnitCommand",
    "option",
]
