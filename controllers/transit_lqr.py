"""Depth and heading in transit with the control fins: a continuous LQR about the cruise trim.

For a vehicle that moves on its propeller and steers with fins (REMUS 100, which cannot hover):
the propellers run at ``rpm`` and the fins hold the depth ``Z`` and the heading ``psi`` at the
set-point (the origin of the inertial frame; ``X`` and ``Y`` run on).

Design model: :func:`odyssey_sim.plant.identification.linearize_transit`, the plant's own
derivative (MuJoCo's rigid body and our hydrodynamics, the same code every step runs) about
straight, level cruise at the shaft speed ``rpm``, states ``[u, v, w, p, q, r, phi, theta,
psi, Z]``, the fin angles as inputs (their 0.1 s lag left out of the design). The state is
augmented with the integrals of the depth and heading errors (the trim the fins must hold
against the propeller torque's roll and the thrust line's pitch moment is found by them), and
the continuous LQR ``delta = -K [x - x_0; int e]`` minimises ``int x'Qx + delta'R delta dt``
with Bryson weights (``Q_ii = 1 / x_max^2``, ``R = I / delta_max^2``, the fins' limits):
``Z`` 0.5 m, ``psi`` 5 deg, ``theta`` 10 deg, ``w`` 0.5 m/s, ``q`` and ``r`` 0.2 rad/s, the
integrals 5 m s and 0.5 rad s **[G]**; surge, sway and roll are left free (``u`` is the
propeller's, ``v`` and ``p`` are damped and restored by themselves). The command is clipped
to each fin's angle limit. Sampled at ``control_rate_hz``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from odyssey_sim.controllers.configs import TransitLQRConfig
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand, control_period
from odyssey_sim.linear.design import lqr

#: Indices of the augmented state the weights and the law use (TRANSIT_STATES + integrals).
_W, _Q, _R, _THETA, _PSI, _Z = 2, 4, 5, 7, 8, 9


class TransitLQR(Controller):
    """``delta = sat(-K [x - x_0; int e])`` on the fins, the propellers at ``rpm``."""

    name = "transit-lqr"
    Config = TransitLQRConfig
    continuous_time = True

    def __init__(self, config: TransitLQRConfig | None = None, **options: Any) -> None:
        super().__init__(config, **options)
        from odyssey_sim.plant.identification import linearize_transit

        v, c = self.vehicle, self.config
        if len(v.control_fins) < 2 or not v.propellers or v.azimuth_units or v.all_thrusters:
            raise InputError(
                f"controller 'transit-lqr' needs a vehicle with control fins and propellers only "
                f"(REMUS 100); vehicle {v.name!r} has "
                f"{len(v.control_fins)} fins and {len(v.propellers)} propellers",
                "controller",
            )
        rpm = c.rpm if c.rpm is not None else min(p.max_rpm for p in v.propellers)
        self.rpm = float(rpm)
        model, self.cruise_speed = linearize_transit(v, self.rpm, speed_guess=2.0)
        self.model = model
        n = model.A.shape[0]
        a = np.zeros((n + 2, n + 2))
        a[:n, :n] = model.A
        a[n, _Z] = 1.0  # d/dt int (Z - Z_ref) = Z
        a[n + 1, _PSI] = 1.0
        b = np.vstack((model.B, np.zeros((2, model.B.shape[1]))))
        q = np.zeros(n + 2)
        maxima = {
            _Z: c.depth_max,
            _PSI: math.radians(c.heading_max_deg),
            _THETA: math.radians(10.0),
            _W: 0.5,
            _Q: 0.2,
            _R: 0.2,
            n: c.depth_integral_max,
            n + 1: c.heading_integral_max,
        }
        for i, x_max in maxima.items():
            q[i] = 1.0 / x_max**2
        self.limits = np.array([f.max_angle for f in v.control_fins])
        r = np.diag(1.0 / self.limits**2)
        self.lqr = lqr(a, b, np.diag(q), r)
        self.K = np.asarray(self.lqr.K)
        self.x0 = np.zeros(n)
        self.x0[0] = self.cruise_speed
        self.update_period = control_period(c.control_rate_hz)
        self._integral = np.zeros(2)
        self._t_last: float | None = None

    def reset(self, measurement: Measurement) -> None:
        self._integral[:] = 0.0
        self._t_last = None

    def _state(self, m: Measurement) -> np.ndarray:
        """``[u, v, w, p, q, r, phi, theta, psi, Z]`` of the measurement (``psi`` wrapped to
        ``(-pi, pi]``: the error to the zero heading set-point)."""
        eta = np.asarray(m.pose, float)
        nu = _body(m)
        return np.concatenate((nu, [eta[3], eta[4], math.remainder(eta[5], 2 * math.pi), eta[2]]))

    def update(self, measurement: Measurement) -> PlantCommand:
        x = self._state(measurement)
        t = float(measurement.t)
        if self._t_last is not None:
            self._integral += (t - self._t_last) * x[[_Z, _PSI]]
        self._t_last = t
        z = np.concatenate((x - self.x0, self._integral))
        delta = np.clip(-self.K @ z, -self.limits, self.limits)
        controls = {f.name: float(d) for f, d in zip(self.vehicle.control_fins, delta, strict=True)}
        controls.update({p.name: self.rpm for p in self.vehicle.propellers})
        return PlantCommand(controls=controls)


def _body(m: Measurement) -> np.ndarray:
    """Body velocity ``nu`` from the pose and its rate: ``v = R^T eta_dot_1``, ``w =
    T(phi, theta)^-1 eta_dot_2`` (Fossen 2021 eqs. 2.18, 2.28)."""
    phi, theta, psi = m.pose[3:]
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    rot = np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )
    t_inv = np.array([[1.0, 0.0, -st], [0.0, cf, ct * sf], [0.0, -sf, ct * cf]])
    rate = np.asarray(m.pose_rate, float)
    return np.concatenate((rot.T @ rate[:3], t_inv @ rate[3:]))
