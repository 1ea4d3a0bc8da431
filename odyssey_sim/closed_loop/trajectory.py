"""A closed-loop run's time histories, in one container shared by metrics, recording, figures.

Every array has one row per logged sample (``N`` rows), times on a common simulation-time axis.
Frames and signs: :mod:`odyssey_sim.conventions`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from odyssey_sim.conventions import STATE_NAMES


@dataclass
class Trajectory:
    """Logged signals of one run.

    Attributes
    ----------
    t : (N,) simulation time (s).
    state : (N, 6) paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` (true, not measured).
    nu : (N, 6) body velocities ``[u, v, w, p, q, r]`` (Fossen body frame; m/s, rad/s).
    pos_mj : (N, 3) hull CG position in the MuJoCo world frame (m; z up), for 3-D views.
    quat_mj : (N, 4) hull attitude, MuJoCo ``[w, x, y, z]``.
    assembly_angle : (N,) accumulated assembly angle alpha (rad).
    assembly_angle_ref : (N,) the drive's angle reference (rad); NaN when rate-commanded.
    assembly_rate : (N,) assembly rate relative to the hull (rad/s).
    thrust_cmd : (N, 2) commanded thrust of each vectored thruster (N, signed).
    thrust_actual : (N, 2) delivered (lagged, clipped) thrust of each vectored thruster (N).
    ideal_force_cmd : (N, 2) commanded ideal body force ``(u_U, u_V)`` (N).
    ideal_force_actual : (N, 2) delivered ideal body force (N).
    applied_force : (N, 2) total actuator force actually applied in body ``(x, z)`` (N):
        vectored pair ``sum(thrust_actual) * (cos alpha, sin alpha)`` plus the ideal force.
    azimuth : (N,) the direction of the control force that the metrics score for "azimuth
        action" (rad, unwrapped): the assembly angle for physical thrusters; for the ideal
        actuator the unwrapped ``atan2(u_V, u_U)`` of the commanded force.
    subinterval : (N,) split-ZOH sub-interval index in force, -1 when not applicable.
    meta : free-form run description (controller, parameters, scenario, seed, ...).
    """

    t: np.ndarray
    state: np.ndarray
    nu: np.ndarray
    pos_mj: np.ndarray
    quat_mj: np.ndarray
    assembly_angle: np.ndarray
    assembly_angle_ref: np.ndarray
    assembly_rate: np.ndarray
    thrust_cmd: np.ndarray
    thrust_actual: np.ndarray
    ideal_force_cmd: np.ndarray
    ideal_force_actual: np.ndarray
    applied_force: np.ndarray
    azimuth: np.ndarray
    subinterval: np.ndarray
    meta: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def state_column(self, name: str) -> np.ndarray:
        """One paper-state column by name (``"X"``, ``"Z"``, ``"theta"``, ...)."""
        return self.state[:, STATE_NAMES.index(name)]
