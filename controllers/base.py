"""The one interface between controllers and the simulator.

A controller sees only :class:`Measurement` (measured plant state, optionally noisy) and
returns :class:`PlantCommand` (actuator commands). The simulator never imports a concrete
controller; the runner calls :meth:`Controller.update` at the controller's own update times.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Measurement:
    """What a controller may see at time ``t`` (paper frame, see ``odyssey_sim.conventions``).

    Attributes
    ----------
    t : float
        Simulation time (s).
    state : numpy.ndarray
        Paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` (m, m, rad, m/s, m/s, rad/s).
    assembly_angle : float
        Accumulated assembly angle ``alpha`` (rad, no wrap).
    assembly_rate : float
        Assembly rate relative to the hull (rad/s).
    """

    t: float
    state: np.ndarray
    assembly_angle: float
    assembly_rate: float


@dataclass(frozen=True)
class PlantCommand:
    """Actuator commands, held by the plant until the next command.

    Attributes
    ----------
    vectored_thrust : float
        Total thrust of the vectored pair along the assembly direction (N, signed; split equally
        between the two thrusters; the plant clips each at its limit).
    assembly_rate : float
        Assembly rate command, or rate feed-forward when ``assembly_angle`` is given (rad/s).
    assembly_angle : float or None
        Accumulated angle reference at the command time (rad). When given, the drive's own
        position loop tracks the ramp ``assembly_angle + assembly_rate * (t - t_cmd)``.
    ideal_force : tuple of float
        Ideal body-frame force ``(u_U, u_V)`` at the assembly axis (N) — the paper's
        direct-LQR idealisation, not a physical thruster.
    cross_thrust : tuple of float
        Bow and stern cross-body thrusters, positive to starboard (N).
    subinterval : int or None
        Split-ZOH sub-interval index in force (for recordings), ``None`` otherwise.
    """

    vectored_thrust: float = 0.0
    assembly_rate: float = 0.0
    assembly_angle: float | None = None
    ideal_force: tuple[float, float] = (0.0, 0.0)
    cross_thrust: tuple[float, float] = (0.0, 0.0)
    subinterval: int | None = None


class Controller(ABC):
    """Base class of every controller.

    ``update_period`` is the time between calls (s); ``None`` means "every physics step"
    (a continuous-time controller).

    ``steady_assembly_rate`` is the assembly rate relative to the hull (rad/s) of the
    controller's steady cycle (``2 pi / Δt`` for a constantly spinning split-ZOH, 0 otherwise).
    The runner starts the assembly at that rate — the steady cycle the paper's design assumes —
    unless asked to spin it up from rest, whose reaction torque on the hull
    (``I_axial * rate``, an angular impulse of ~1.9 N m s at 1 s cycles) pitches the vehicle.
    """

    name: str = "controller"
    update_period: float | None = None
    steady_assembly_rate: float = 0.0

    @abstractmethod
    def reset(self, measurement: Measurement) -> None:
        """Prepare for a run starting at ``measurement`` (clears all internal state)."""

    @abstractmethod
    def update(self, measurement: Measurement) -> PlantCommand:
        """Return the actuator commands to hold until the next update."""

    def describe(self) -> dict[str, object]:
        """Design parameters for recordings and metrics (JSON-serialisable)."""
        return {"name": self.name, "update_period": self.update_period}
