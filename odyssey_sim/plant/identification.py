"""Finite-difference linearization of the MuJoCo plant *through our own step's dynamics*.

Kept apart from :mod:`odyssey_sim.linear.model` (the analytic model), so controllers never
pull in MuJoCo. The derivative is :meth:`odyssey_sim.plant.simulator.Simulator.derivative`: MuJoCo's
forward dynamics plus the hydrodynamic acceleration solve used by every step, so added mass,
damping, buoyancy and the assembly's inertia are all in it. Central differences::

    A[:, j] = (f(x0 + h e_j, u0) - f(x0 - h e_j, u0)) / (2 h)
    B[:, j] = (f(x0, u0 + h e_j) - f(x0, u0 - h e_j)) / (2 h)

The plant is smooth near hover except for the ``|nu| nu`` drag, whose derivative at 0 is 0 and
whose central difference is exactly 0 too, so central differences are exact up to
``O(h^2)`` terms of the smooth part. The assembly is locked to the hull (its servo is stiff:
10 ms velocity-loop time constant), as in the analytic model's composite inertia.
"""

from __future__ import annotations

import numpy as np

from odyssey_sim.linear.model import LinearModel
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE
from odyssey_sim.vehicles.spec import VehicleSpec


def linearize_mujoco(
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    *,
    state_step: float = 1e-5,
    input_step: float = 1e-2,
    simulator: Simulator | None = None,
) -> LinearModel:
    """Identify ``(A, B)`` about hover from the MuJoCo plant by central differences.

    The inputs are the ideal force ``(u_U, u_V)`` at the vehicle's ideal-wrench point (the
    analytic model's inputs), so the plant is built with the ideal-wrench actuators.
    """
    sim = simulator or Simulator(vehicle, ideal_wrench=True)
    x0 = np.zeros(6)
    u0 = np.zeros(2)
    a = np.zeros((6, 6))
    b = np.zeros((6, 2))
    for j in range(6):
        dx = np.zeros(6)
        dx[j] = state_step
        a[:, j] = (sim.derivative(x0 + dx, u0) - sim.derivative(x0 - dx, u0)) / (2 * state_step)
    for j in range(2):
        du = np.zeros(2)
        du[j] = input_step
        b[:, j] = (sim.derivative(x0, u0 + du) - sim.derivative(x0, u0 - du)) / (2 * input_step)
    sim.reset()
    return LinearModel(A=a, B=b)


def max_relative_difference(reference: np.ndarray, other: np.ndarray, floor: float = 1e-6) -> float:
    """Largest ``|other - reference| / |reference|`` over entries with ``|reference|`` above
    ``floor`` times the largest entry; entries below are compared against that floor."""
    scale = float(np.abs(reference).max())
    denom = np.maximum(np.abs(reference), floor * scale)
    return float(np.max(np.abs(other - reference) / denom))
