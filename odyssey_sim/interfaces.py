"""The plant's input and output types, shared by the simulator and every controller.

A controller sees a :class:`Measurement` and returns a :class:`PlantCommand`. Both are keyed by
the actuator names of the vehicle description (:mod:`odyssey_sim.vehicles.spec`), so the same
types serve a vehicle with one azimuth unit or six. Frames and signs:
:mod:`odyssey_sim.conventions`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

_EMPTY: Mapping = MappingProxyType({})


@dataclass(frozen=True)
class Measurement:
    """What a controller may see at time ``t``.

    Attributes
    ----------
    t : simulation time (s).
    state : paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` (m, m, rad, m/s, m/s, rad/s),
        with the scenario's sensor noise when it has some.
    unit_angles : accumulated angle of each azimuth unit by name (rad, no wrap).
    unit_rates : each unit's rate relative to the hull (rad/s).
    pose : 6-DOF pose ``[X, Y, Z, phi, theta, psi]`` (m, rad), or ``None`` where the source
        gives only the paper state.
    pose_rate : its time derivative ``[Xdot, Ydot, Zdot, phidot, thetadot, psidot]``.
    """

    t: float
    state: np.ndarray
    unit_angles: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    unit_rates: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    pose: np.ndarray | None = None
    pose_rate: np.ndarray | None = None


@dataclass(frozen=True)
class UnitCommand:
    """Commands of one azimuth unit, held until the next command.

    Attributes
    ----------
    thrust : commanded thrust of each of the unit's thrusters (N, signed), in the unit's
        thruster order; the plant clips each at its limit.
    rate : rate command, or the rate feed-forward of the angle ramp (rad/s).
    angle : accumulated angle reference at the command time (rad), or ``None`` for a pure rate
        command. With an angle the drive's position loop tracks ``angle + rate (t - t_cmd)``.
    """

    thrust: tuple[float, ...] = ()
    rate: float = 0.0
    angle: float | None = None


@dataclass(frozen=True)
class PlantCommand:
    """Actuator commands, held by the plant until the next command.

    Attributes
    ----------
    units : :class:`UnitCommand` by azimuth-unit name (a unit left out: no thrust, zero rate).
    fixed : thrust of fixed thrusters by name (N, signed; left out: 0).
    ideal_wrench : the direct-LQR idealisation, body wrench ``[X, Y, Z, K, M, N]`` (N, N m) at
        the vehicle's ideal-wrench point, or ``None``. Only a controller whose
        ``uses_ideal_wrench`` is true may send it (the plant then has those actuators).
    subinterval : split-ZOH sub-interval index in force (for recordings), ``None`` otherwise.
    """

    units: Mapping[str, UnitCommand] = field(default_factory=lambda: _EMPTY)
    fixed: Mapping[str, float] = field(default_factory=lambda: _EMPTY)
    ideal_wrench: tuple[float, ...] | None = None
    subinterval: int | None = None
