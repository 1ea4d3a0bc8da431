"""The paper's "nonlinear thruster control" (§2, eq. 2): the direct-LQR force command mapped
to one azimuthing thruster with a slew-rate limit.

Vessel control: ``u = [u_U, u_V] = -K x`` with the same ``K`` as
:class:`odyssey_sim.controllers.direct_lqr.DirectLQR`. Thruster mapping (eq. 2)::

    u_p,ref = atan2(u_V, u_U)                          (azimuth reference, rad)
    u_t     = min(sqrt(u_U² + u_V²), F_max)  >= 0      (thrust level, N)
    u_p_dot = ubar_p * sgn_w(wrap(u_p,ref - u_p))      (assembly rate command, rad/s)

* Argument order: the paper prints ``atan2(u_U, u_V)``, but with eq. 1's ``cos(u_p) u_t`` in
  the surge (``U``) equation the force direction is ``(cos u_p, sin u_p) ∝ (u_U, u_V)``, i.e.
  ``u_p = atan2(u_V, u_U)`` in NumPy's ``atan2(y, x)`` order. That is the consistent reading and
  the one used here (``alpha = 0`` pushes forward, ``pi/2`` pushes down:
  :mod:`odyssey_sim.conventions`).
* Thrust level: the magnitude, never negative (the paper's choice), applied along the *current*
  assembly direction ``(cos u_p, sin u_p)`` whatever it is — while the assembly is still
  slewing, part of the thrust goes the wrong way. That is the effect Fig. 2 shows.
* ``wrap`` maps to ``(-pi, pi]`` (:func:`odyssey_sim.conventions.wrap_angle`), so the assembly
  always turns the shortest way.
* Smoothed signum, width ``w`` (rad, default 0.05): ``"clip"``: ``clip(e / w, -1, 1)``
  (a proportional band of ±w around the reference), or ``"tanh"``: ``tanh(e / w)``.
* Cycle time ``Δt`` (s) sets the maximum slew rate ``ubar_p = 2π / Δt`` (rad/s), as in the
  paper's Fig. 2 discussion; the plant's own drive limit (the unit's ``rate_limit``, 4π rad/s)
  caps it further for ``Δt < 0.5 s``.
* Where ``|u| < min_force`` (N, default 1e-6) the direction is undefined: the rate command is 0
  (hold).

Updated at its control rate (``control_rate_hz``, default 500 Hz), like a continuous controller. The
plant's 68 ms thrust lag and thrust limits apply; the design neglects them (as the paper).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from odyssey_sim.controllers.configs import NonlinearThrusterConfig
from odyssey_sim.controllers.direct_lqr import design_force_lqr
from odyssey_sim.conventions import wrap_angle
from odyssey_sim.interfaces import (
    Controller,
    Measurement,
    PlantCommand,
    UnitCommand,
    control_period,
    equal_split,
    single_unit,
)

_TWO_PI = 2.0 * math.pi


class NonlinearThruster(Controller):
    """LQR force command through eq. 2 to a slew-rate-limited azimuthing thruster.

    Parameters
    ----------
    cycle : cycle time Δt (s, > 0); the slew limit is ``2π / Δt`` (rad/s). Default 1.0.
    width : smoothing width of the signum (rad, > 0). Default 0.05.
    signum : ``"clip"`` (default) or ``"tanh"``.
    Q, R : LQR weights (as :class:`odyssey_sim.controllers.direct_lqr.DirectLQR`).
    vehicle : the vehicle (one azimuth unit) of the design model.
    force_limit : thrust-level cap (N), default the unit's total thrust.
    min_force : below this force magnitude (N) the assembly holds still.
    """

    name = "nonlinear-thruster"
    Config = NonlinearThrusterConfig

    def __init__(self, config: NonlinearThrusterConfig | None = None, **options: Any) -> None:
        super().__init__(config, **options)
        c = self.config
        self.unit = single_unit(self.vehicle, self.name)
        self.cycle = c.cycle
        self.cycle_s = self.cycle
        self.width = c.width
        self.signum = c.signum
        self.design = design_force_lqr(c.Q, c.R, self.vehicle)
        self.K = self.design.K
        self.force_limit = self.unit.max_total_thrust if c.force_limit is None else c.force_limit
        self.min_force = c.min_force
        self.max_rate = 2.0 * math.pi / self.cycle
        self.update_period = control_period(c.control_rate_hz)
        self.continuous_time = True

    def reset(self, measurement: Measurement) -> None:
        """Stateless: nothing to clear."""

    def smoothed_sign(self, error: float) -> float:
        """``sgn_w(e)``: ``clip(e/w, -1, 1)`` or ``tanh(e/w)`` (dimensionless)."""
        s = error / self.width
        if self.signum == "tanh":
            return math.tanh(s)
        return 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)

    def mapping(self, state: np.ndarray, assembly_angle: float) -> tuple[float, float, float]:
        """Eq. 2: ``(u_p,ref (rad, in (-pi, pi]), u_t (N, >= 0), u_p_dot (rad/s))``."""
        u = -(self.K @ np.asarray(state, dtype=float))
        mag = math.hypot(u[0], u[1])
        ref = math.atan2(u[1], u[0])
        if mag < self.min_force:
            return ref, 0.0, 0.0
        err = wrap_angle(ref - assembly_angle)
        return ref, min(mag, self.force_limit), self.max_rate * self.smoothed_sign(err)

    def update(self, measurement: Measurement) -> PlantCommand:
        unit = self.unit
        _, thrust, rate = self.mapping(measurement.state, measurement.unit_angles[unit.name])
        return PlantCommand(
            units={unit.name: UnitCommand(thrust=equal_split(unit, thrust), rate=rate)}
        )

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "max_rate_rad_s": self.max_rate,
            "width_rad": self.width,
            "force_limit_N": self.force_limit,
        }
