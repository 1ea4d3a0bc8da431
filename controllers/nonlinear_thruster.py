"""The paper's "nonlinear thruster control" (§2, eq. 2): the direct-LQR force command mapped
to one azimuthing thruster with a slew-rate limit.

Vessel control: ``u = [u_U, u_V] = -K x`` with the same ``K`` as
:class:`controllers.direct_lqr.DirectLQR`. Thruster mapping (eq. 2)::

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
  paper's Fig. 2 discussion; the plant's own drive limit (``params.max_slew_rate``, 4π rad/s)
  caps it further for ``Δt < 0.5 s``.
* Where ``|u| < min_force`` (N, default 1e-6) the direction is undefined: the rate command is 0
  (hold).

Updated every physics step (``update_period = None``), like a continuous controller. The
plant's 68 ms thrust lag and thrust limits apply; the design neglects them (as the paper).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from controllers.base import Controller, Measurement, PlantCommand
from controllers.direct_lqr import DEFAULT_Q, DEFAULT_R, design_force_lqr, positive_number
from odyssey_sim.conventions import wrap_angle
from odyssey_sim.errors import InputError
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

SIGNUM_SHAPES = ("clip", "tanh")
_TWO_PI = 2.0 * math.pi


class NonlinearThruster(Controller):
    """LQR force command through eq. 2 to a slew-rate-limited azimuthing thruster.

    Parameters
    ----------
    cycle : cycle time Δt (s, > 0); the slew limit is ``2π / Δt`` (rad/s). Default 1.0.
    width : smoothing width of the signum (rad, > 0). Default 0.05.
    signum : ``"clip"`` (default) or ``"tanh"``.
    Q, R : LQR weights (as :class:`controllers.direct_lqr.DirectLQR`).
    params : vehicle parameters of the design model.
    force_limit : thrust-level cap (N), default ``params.max_vectored_thrust``.
    min_force : below this force magnitude (N) the assembly holds still.
    """

    name = "nonlinear-thruster"
    update_period = None

    def __init__(
        self,
        *,
        cycle: float = 1.0,
        width: float = 0.05,
        signum: str = "clip",
        Q: ArrayLike = DEFAULT_Q,
        R: ArrayLike = DEFAULT_R,
        params: VehicleParams = DEFAULT_PARAMS,
        force_limit: float | None = None,
        min_force: float = 1e-6,
    ) -> None:
        self.cycle = positive_number(cycle, "cycle")
        self.width = positive_number(width, "width")
        if signum not in SIGNUM_SHAPES:
            raise InputError(f"signum must be one of {SIGNUM_SHAPES}, got {signum!r}")
        self.signum = signum
        self.params = params
        self.design = design_force_lqr(Q, R, params)
        self.K = self.design.K
        limit = params.max_vectored_thrust if force_limit is None else force_limit
        self.force_limit = positive_number(limit, "force_limit")
        self.min_force = positive_number(min_force, "min_force", allow_zero=True)
        self.max_rate = 2.0 * math.pi / self.cycle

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
        _, thrust, rate = self.mapping(measurement.state, measurement.assembly_angle)
        return PlantCommand(vectored_thrust=thrust, assembly_rate=rate)

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "update_period": self.update_period,
            "cycle_s": self.cycle,
            "max_rate_rad_s": self.max_rate,
            "signum": self.signum,
            "width_rad": self.width,
            "force_limit_N": self.force_limit,
        }
