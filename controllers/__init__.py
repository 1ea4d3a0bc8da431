"""Hovering controllers for the Odyssey IV testbed (paper: Hover, "Linearized hovering control
with one or more azimuthing thrusters").

The common interface lives in :mod:`controllers.base`; :mod:`controllers.registry` maps names
(``direct-lqr``, ``nonlinear-thruster``, ``split-zoh``) to factories
(:func:`controllers.registry.make_controller`). The concrete modules are not imported here, so
``import controllers`` stays light.
"""

from controllers.base import Controller, Measurement, PlantCommand

__all__ = ["Controller", "Measurement", "PlantCommand"]
