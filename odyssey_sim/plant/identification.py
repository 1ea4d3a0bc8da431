"""Finite-difference linearization of the MuJoCo plant *through our own step's dynamics*.

Kept apart from :mod:`odyssey_sim.linear.model` (the analytic model), so controllers never
pull in MuJoCo. The derivative is :meth:`odyssey_sim.plant.simulator.Simulator.derivative`: MuJoCo's
forward dynamics plus the hydrodynamic acceleration solve used by every step, so added mass,
damping, buoyancy and the assembly's inertia are all in it. Central differences::

    D_h[:, j] = (f(x0 + h e_j, u0) - f(x0 - h e_j, u0)) / (2 h)

The plant is smooth near hover except for the ``|nu| nu`` drag. Its derivative at 0 is 0,
but its central difference is **not**: ``(d h|h| - d(-h)|-h|) / (2h) = d h``, a bias exactly
linear in ``h`` (with ``h = 1e-5`` and the Odyssey drag it is the whole 5e-4 relative A
difference the plain difference shows). So ``A`` is the Richardson combination

    A = 2 D_{h/2} - D_h

which cancels the ``d h`` term exactly (``2 d h/2 - d h = 0``) and leaves the smooth part's
``O(h^2)`` error (``-c h^2 / 2``). ``B`` is a plain central difference (the thrust enters
linearly). The assembly is locked to the hull (its servo is stiff: 10 ms velocity-loop time
constant), as in the analytic model's composite inertia.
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
    state_step: float = 1e-4,
    input_step: float = 1e-2,
    simulator: Simulator | None = None,
) -> LinearModel:
    """Identify ``(A, B)`` about hover from the MuJoCo plant by central differences
    (``A`` with the Richardson step of the module docstring; ``state_step`` is its ``h``).

    The inputs are the ideal force ``(u_U, u_V)`` at the vehicle's ideal-wrench point (the
    analytic model's inputs), so the plant is built with the ideal-wrench actuators.
    """
    sim = simulator or Simulator(vehicle, ideal_wrench=True)
    x0 = np.zeros(6)
    u0 = np.zeros(2)
    a = np.zeros((6, 6))
    b = np.zeros((6, 2))

    def central(j: int, h: float) -> np.ndarray:
        dx = np.zeros(6)
        dx[j] = h
        return (sim.derivative(x0 + dx, u0) - sim.derivative(x0 - dx, u0)) / (2 * h)

    for j in range(6):
        # Richardson: cancels the |nu| nu drag's bias d h exactly (module docstring)
        a[:, j] = 2.0 * central(j, state_step / 2.0) - central(j, state_step)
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
