"""Direct continuous LQR on ideal body forces: the paper's dashed reference of Fig. 2.

Design (paper §2): the 3-DOF vessel model about hover, ``xdot = A x + B u`` with
``x = [X, Z, theta, Xdot, Zdot, thetadot]`` (m, m, rad, m/s, m/s, rad/s) and
``u = [u_U, u_V]`` (N, body-frame force at the assembly axis) from
:func:`odyssey_sim.linear.model.hover_linear_model`, and the continuous LQR
``u = -K x`` minimising ``∫ xᵀQx + uᵀRu dt`` (:func:`odyssey_sim.linear.design.lqr`).

The force is applied through the plant's *ideal* actuator (``PlantCommand.ideal_wrench``), i.e.
with no azimuth dynamics — exactly what the paper calls "the LQR implemented perfectly". The
command is clipped in magnitude, ``u <- u * min(1, F_max / |u|)`` with
``F_max`` = the azimuth units' total thrust (200 N for Odyssey IV's vectored pair), so that the
reference never uses more force than the physical thrusters could give. The plant's 68 ms force lag
acts on it as on every actuator; the design neglects the lag, as the paper does.

Default weights (Bryson-style, ``Q_ii = 1 / x_i,max²``, ``R = I / u_max²``)
--------------------------------------------------------------------------
The paper gives only the closed-loop poles ("slow and fast closed-loop poles at about one and
3.6 rad/s"). A grid search over the four Bryson maxima (X, Z, theta, one common velocity
maximum; ``u_max = 200 N``), scored by ``ln²(|p|_min / 1) + ln²(|p|_max / 3.6)`` and
restricted to designs whose linear response from the default scenario (0.3 m, 0.3 m, 5°) peaks
at ``|u| <= 200 N`` (so the reference is not saturated — the paper's "implemented perfectly"),
gave ``X_max = 0.1 m``, ``Z_max = 10^-1.2 m = 0.063 m``, ``theta_max = 10^-1.75 rad = 1.0°``,
``v_max = 0.1`` (m/s and rad/s)::

    Q = diag(100, 251.2, 3162.3, 100, 100, 100),   R = diag(2.5e-5, 2.5e-5)

The resulting closed-loop poles (pinned by ``tests/test_controllers.py``) and what a closer
match to the paper's (1, 3.6) rad/s would cost in force are in ``docs/findings.md`` §3.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from odyssey_sim.controllers.configs import DEFAULT_Q, DEFAULT_R, DirectLQRConfig
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import (
    Controller,
    LinearFeedback,
    Measurement,
    PlantCommand,
    control_period,
)
from odyssey_sim.linear.design import LQRResult, lqr
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.validation import weight_matrix
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE
from odyssey_sim.vehicles.spec import VehicleSpec


def design_force_lqr(
    Q: ArrayLike = DEFAULT_Q,
    R: ArrayLike = DEFAULT_R,
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
) -> LQRResult:
    """Continuous LQR on the hover model: ``u = [u_U, u_V] = -K x`` (K is 2×6, N per state unit).

    Raises :class:`InputError` if ``Q`` is not PSD, ``R`` not PD, or either is non-finite.
    """
    model = hover_linear_model(vehicle)
    return lqr(model.A, model.B, weight_matrix(Q, 6, "Q"), weight_matrix(R, 2, "R"))


def total_azimuth_thrust(vehicle: VehicleSpec) -> float:
    """Sum of the thrust limits of every azimuth unit (N): the default force limit."""
    return float(sum(u.max_total_thrust for u in vehicle.azimuth_units))


class DirectLQR(Controller):
    """``u = sat(-K x)`` applied as the ideal body force at the assembly (see module docstring)."""

    name = "direct-lqr"
    Config = DirectLQRConfig
    uses_ideal_wrench = True

    def __init__(self, config: DirectLQRConfig | None = None, **options: Any) -> None:
        super().__init__(config, **options)
        c = self.config
        if self.vehicle.ideal_wrench is None:
            raise InputError(
                f"controller {self.name!r} needs an ideal body wrench; vehicle "
                f"{self.vehicle.name!r} has none",
                "vehicle",
            )
        self.design = design_force_lqr(c.Q, c.R, self.vehicle)
        self.K = self.design.K
        self.Q = weight_matrix(c.Q, 6, "Q")
        self.R = weight_matrix(c.R, 2, "R")
        self.force_limit = (
            total_azimuth_thrust(self.vehicle) if c.force_limit is None else c.force_limit
        )
        if not self.force_limit > 0.0:
            raise InputError(
                f"controller {self.name!r} needs a force limit: vehicle {self.vehicle.name!r} "
                "has no azimuth unit to take it from (give force_limit)",
                "force_limit",
            )
        self._feedback = LinearFeedback(
            K=tuple(tuple(float(k) for k in row) for row in self.K),
            limit=self.force_limit,
            axes=(0, 2),  # u_U -> body X force, u_V -> body Z force
        )
        self.update_period = control_period(c.control_rate_hz)
        self.continuous_time = True

    def reset(self, measurement: Measurement) -> None:
        """Stateless: nothing to clear."""

    def force_command(self, state: np.ndarray) -> np.ndarray:
        """The unclipped LQR force ``-K x`` (N), ``x`` in the paper state order."""
        return -(self.K @ np.asarray(state, dtype=float))

    def linear_feedback(self) -> LinearFeedback:
        """``u = sat(-K x)`` into the ideal wrench's X and Z (the whole update law)."""
        return self._feedback

    def update(self, measurement: Measurement) -> PlantCommand:
        # the same float operations as the compiled loop's fast path (LinearFeedback)
        return self._feedback.command(measurement.state)

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "Q_diag": np.diag(self.Q).tolist(),
            "R_diag": np.diag(self.R).tolist(),
            "force_limit_N": self.force_limit,
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in self.design.poles],
        }
