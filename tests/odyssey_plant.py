"""Test helpers: Odyssey IV's plant spoken in the paper's terms.

The plant's commands are keyed by actuator name (:class:`odyssey_sim.interfaces.PlantCommand`);
the physics tests of the paper's vehicle are clearer in its own terms — a vectored thrust
``u_t`` along the assembly, an assembly rate or angle, the ideal force ``(u_U, u_V)`` — so
these helpers translate, for the ``odyssey4`` description only.
"""

from __future__ import annotations

import numpy as np

from odyssey_sim.interfaces import PlantCommand, UnitCommand
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.odyssey4 import odyssey4
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

UNIT = "assembly"
VECTORED = ("thruster_port", "thruster_starboard")


def odyssey_command(
    vectored_thrust: float = 0.0,
    assembly_rate: float = 0.0,
    assembly_angle: float | None = None,
    ideal_force: tuple[float, float] | None = None,
    cross_thrust: tuple[float, float] = (0.0, 0.0),
) -> PlantCommand:
    """The command of the paper's vehicle: ``u_t`` shared by the pair, the assembly's rate (or
    angle ramp), the cross-body thrusters, the ideal force ``(u_U, u_V)``."""
    half = 0.5 * vectored_thrust
    wrench = None if ideal_force is None else (ideal_force[0], 0.0, ideal_force[1], 0, 0, 0)
    return PlantCommand(
        units={UNIT: UnitCommand(thrust=(half, half), rate=assembly_rate, angle=assembly_angle)},
        fixed={"cross_bow": cross_thrust[0], "cross_stern": cross_thrust[1]},
        ideal_wrench=wrench,
    )


def odyssey_simulator(params: VehicleParams = DEFAULT_PARAMS, **kwargs) -> Simulator:
    """A plant of ``odyssey4(params)`` with the ideal-force actuators (zero unless commanded)."""
    kwargs.setdefault("ideal_wrench", True)
    return Simulator(odyssey4(params), **kwargs)


def vectored_thrust(sim: Simulator) -> np.ndarray:
    """Delivered thrust of (port, starboard) vectored thrusters (N)."""
    forces = sim.thruster_forces()
    return np.array([forces[name] for name in VECTORED])


def ideal_force(sim: Simulator) -> np.ndarray:
    """Delivered ideal body force ``(u_U, u_V)`` (N)."""
    f = sim.data.actuator_force
    return np.array([f[sim.model.actuator("ideal_X").id], f[sim.model.actuator("ideal_Z").id]])
