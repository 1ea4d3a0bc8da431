"""Frames, signs and state order, fixed once for the whole project.

Paper frame ("Fossen" convention, used by every parameter, linear model and controller)
------------------------------------------------------------------------------------
* Body frame ``b``: origin at the vehicle's centre of gravity (CG), ``x`` forward, ``y`` to
  starboard, ``z`` down. Body velocities ``nu = [u, v, w, p, q, r]`` (m/s, rad/s).
* Vehicle coefficients (:mod:`odyssey_sim.vehicles.spec`): positions from the CG; 6x6
  matrices in the order ``nu`` (surge, sway, heave, roll, pitch, yaw) with Fossen's signs
  (``M_A``, ``D`` the positive matrices of ``M_A nu_dot``, ``D nu``). Coefficients published
  about another reference point CO are moved to the CG exactly with ``H(r)`` (Fossen 2021
  eq. 3.42; :func:`~odyssey_sim.vehicles.spec.hull_about_reference_point`,
  ``docs/vehicles.md``).
* Inertial frame ``n``: ``X`` forward (the hover set-point's heading), ``Y`` to starboard,
  ``Z`` down (depth increases with ``Z``). The hover set-point is the origin.
* Pitch ``theta`` is positive **nose-up** (rotation about body ``+y``, starboard).
* Paper state (the order every 3-DOF model and controller uses)::

      x = [X, Z, theta, Xdot, Zdot, thetadot]      (m, m, rad, m/s, m/s, rad/s)

* Vessel-control inputs ``[u_U, u_V]`` (N): body-frame force components applied at the
  pitching assembly's axis, ``u_U`` along body ``+x`` (forward), ``u_V`` along body ``+z``
  (down). This is the paper's eq. 1 with ``U``, ``V`` the surge and heave body velocities.
* Assembly (azimuth) angle ``alpha`` = the paper's ``u_p`` (rad, accumulated, no wrap): the
  vectored thrust points along ``(cos alpha, sin alpha)`` in body ``(x, z)``, so ``alpha = 0``
  pushes forward and ``alpha = +pi/2`` pushes down. Thrust level ``u_t`` (N) is signed at the
  plant; the nonlinear-thruster controller keeps it >= 0 as the paper does.

MuJoCo frame (used only inside the MJCF, the hydrodynamics module and the simulator)
-----------------------------------------------------------------------------------
* World: ``x`` forward, ``y`` to port, ``z`` up (MuJoCo's usual gravity ``-z``).
* Hull body: ``x`` forward, ``y`` to port, ``z`` up, origin at the CG.
* The two frames differ by a rotation of pi about ``x``: ``diag(1, -1, -1)``. It is a proper
  rotation, so cross products (moments, Coriolis terms) map one-to-one.
* Hence ``X = x_mj``, ``Z = -z_mj``, ``theta = -(rotation about the MuJoCo +y axis)``; the
  assembly hinge turns about the MuJoCo ``+y`` (port) axis, and its joint angle *is* ``alpha``.

Tests in ``tests/test_conventions.py`` pin each sign with a one-line physical reason.
"""

from __future__ import annotations

import math

import numpy as np

STATE_NAMES: tuple[str, ...] = ("X", "Z", "theta", "Xdot", "Zdot", "thetadot")
STATE_UNITS: tuple[str, ...] = ("m", "m", "rad", "m/s", "m/s", "rad/s")
INPUT_NAMES: tuple[str, ...] = ("u_U", "u_V")
INPUT_UNITS: tuple[str, ...] = ("N", "N")

#: Fossen frame <-> MuJoCo frame (same matrix both ways): a rotation of pi about x.
FLIP = np.diag([1.0, -1.0, -1.0])
#: The same flip for a 6-vector [linear; angular].
FLIP6 = np.diag([1.0, -1.0, -1.0, 1.0, -1.0, -1.0])


def quat_to_rotation(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix (3x3) of a unit quaternion in MuJoCo's ``[w, x, y, z]`` order."""
    w, x, y, z = np.asarray(quat_wxyz, dtype=float) / np.linalg.norm(quat_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def pitch_from_rotation_mj(rot_mj: np.ndarray) -> float:
    """Paper pitch ``theta`` (nose-up, rad) from the hull's MuJoCo world rotation matrix.

    The Fossen rotation is ``R_n = FLIP @ R_mj @ FLIP``; with ZYX Euler angles
    ``theta = -asin(R_n[2, 0])`` (Fossen 2021, eq. 2.18).
    """
    r_n = FLIP @ rot_mj @ FLIP
    return float(-np.arcsin(np.clip(r_n[2, 0], -1.0, 1.0)))


def pitch_quat_mj(theta: float) -> np.ndarray:
    """MuJoCo ``[w, x, y, z]`` quaternion of a pure paper pitch ``theta`` (nose-up positive).

    Nose-up is a rotation of ``-theta`` about the MuJoCo ``+y`` (port) axis.
    """
    return np.array([np.cos(theta / 2), 0.0, -np.sin(theta / 2), 0.0])


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap to the half-open interval ``(-pi, pi]`` (paper §2: the shortest way round).

    ``pi - mod(pi - angle, 2 pi)``; a Python scalar takes a ``math``-only path (controllers call
    this every physics step), arrays are wrapped element-wise.
    """
    if isinstance(angle, (float, int)) and not isinstance(angle, bool):
        return math.pi - (math.pi - angle) % (2 * math.pi)
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped
