"""The hovering controllers of the testbed (paper: Hover, "Linearized hovering control with one
or more azimuthing thrusters"), installed as :mod:`odyssey_sim.controllers`.

The repository keeps them in its top-level ``controllers/`` folder; ``pyproject.toml`` maps that
folder into the package (``package-dir``), so the one importable name is
``odyssey_sim.controllers``: importing the folder as a top-level ``controllers`` is refused, so
that no module exists under two names. The interface lives in :mod:`odyssey_sim.interfaces`
and the names in :mod:`odyssey_sim.registry` (its ``CONTROLLERS``, the one list of them); the
concrete modules are not imported here, so importing the package stays light.
"""

if __name__ != "odyssey_sim.controllers":
    raise ImportError(
        f"the controllers folder is the package odyssey_sim.controllers; import it under that "
        f"name, not as {__name__!r}"
    )

from odyssey_sim.interfaces import (  # noqa: E402  (after the name check)
    Controller,
    ControllerConfig,
    Measurement,
    PlantCommand,
    UnitCommand,
    option,
)
from odyssey_sim.registry import list_controllers, make_controller  # noqa: E402

__all__ = [
    "Controller",
    "ControllerConfig",
    "Measurement",
    "PlantCommand",
    "UnitCommand",
    "list_controllers",
    "make_controller",
    "option",
]
