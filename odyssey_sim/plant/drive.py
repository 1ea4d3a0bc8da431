"""The azimuth drive of one unit: the rate command its velocity servo receives.

A unit is commanded either by a rate ``omega_cmd`` (rad/s), or by an angle ramp
``alpha_ref(t) = alpha_cmd + omega_cmd (t - t_cmd)`` that the drive's own position loop tracks::

    rate = omega_cmd                                          (rate command)
    rate = omega_cmd + k_p (alpha_ref(t) - alpha(t))          (angle reference)
    rate <- clip(rate, -rate_limit, rate_limit)               (slew limit)

MuJoCo's ``velocity`` actuator then applies ``k_v (rate - alpha_dot)``. The actual rate can
exceed the limit by the servo's finite stiffness while the hull reacts.
"""

from __future__ import annotations


class Drive:
    """Rate command of one azimuth unit's velocity servo (see the module docstring)."""

    __slots__ = ("kp", "limit", "angle_ref", "rate_ref", "t_cmd")

    def __init__(self, kp: float, rate_limit: float) -> None:
        self.kp = float(kp)
        self.limit = float(rate_limit)
        self.reset()

    def reset(self) -> None:
        """No command: zero rate."""
        self.angle_ref: float | None = None
        self.rate_ref = 0.0
        self.t_cmd = 0.0

    def command(self, rate: float, angle: float | None, t: float) -> None:
        """Hold a rate (``angle is None``) or an angle ramp from time ``t`` (s)."""
        self.angle_ref = angle
        self.rate_ref = rate
        self.t_cmd = t

    def reference(self, t: float) -> float:
        """The angle reference at ``t`` (rad), NaN when rate-commanded."""
        if self.angle_ref is None:
            return float("nan")
        return self.angle_ref + self.rate_ref * (t - self.t_cmd)

    def rate(self, t: float, angle: float) -> float:
        """The clipped rate command (rad/s) at time ``t`` with the unit at ``angle``."""
        if self.angle_ref is None:
            rate = self.rate_ref
        else:
            ref = self.angle_ref + self.rate_ref * (t - self.t_cmd)
            rate = self.rate_ref + self.kp * (ref - angle)
        limit = self.limit
        return limit if rate > limit else (-limit if rate < -limit else rate)
