"""MuJoCo state -> paper coordinates, one set of formulas for a single state and for a whole run.

The hull's free joint gives ``qpos[0:7] = [x, y, z, w, qx, qy, qz]`` and ``qvel[0:6] = [v_world;
w_body]`` in MuJoCo frames (x forward, y port, z up). The paper (Fossen) frames differ by the
flip ``diag(1, -1, -1)`` (:mod:`odyssey_sim.conventions`), so with the hull rotation ``R`` (from
the quaternion, normalised) and ``R_n = FLIP R FLIP`` (entries with exactly one index in
{1, 2} change sign)::

    X = x,  Y = -y,  Z = -z
    phi = atan2(R_n[2,1], R_n[2,2]),  theta = -asin(R_n[2,0]),  psi = atan2(R_n[1,0], R_n[0,0])
    p = w_x,  q = -w_y,  r = -w_z                                   (Fossen body rates)
    phidot   = p + (q sin(phi) + r cos(phi)) tan(theta)              (Fossen 2021, eq. 2.29)
    thetadot = q cos(phi) - r sin(phi)
    psidot   = (q sin(phi) + r cos(phi)) / cos(theta)
    paper state = [X, Z, theta, Xdot, Zdot, thetadot]

:func:`paper_state` evaluates them on Python floats (a controller update must not pay NumPy's
per-call overhead); :func:`paper_states` on the columns of a logged run. Both call the same
:func:`_pose_terms` with scalar or array operations, so the formulas exist once.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from odyssey_sim.conventions import FLIP

_SCALAR = SimpleNamespace(
    asin=math.asin,
    atan2=math.atan2,
    cos=math.cos,
    sin=math.sin,
    tan=math.tan,
    clip=lambda v: min(1.0, max(-1.0, v)),
)
_ARRAY = SimpleNamespace(
    asin=np.arcsin,
    atan2=np.arctan2,
    cos=np.cos,
    sin=np.sin,
    tan=np.tan,
    clip=lambda v: np.clip(v, -1.0, 1.0),
)


def _pose_terms(qpos7, qvel6, ops):
    """``(X, Y, Z, phi, theta, psi, Xdot, Ydot, Zdot, thetadot)`` from the free-joint values.

    ``qpos7``/``qvel6`` are sequences of 7 and 6 scalars or of 7 and 6 equal-length arrays;
    ``ops`` supplies ``asin``, ``atan2``, ``cos``, ``sin`` and ``clip`` (to [-1, 1]).
    """
    px, py, pz, w, x, y, z = qpos7
    vx, vy, vz, _, wy, wz = qvel6
    n2 = w * w + x * x + y * y + z * z
    r00 = 1 - 2 * (y * y + z * z) / n2
    r10 = 2 * (x * y + w * z) / n2
    r20 = 2 * (x * z - w * y) / n2
    r21 = 2 * (y * z + w * x) / n2
    r22 = 1 - 2 * (x * x + y * y) / n2
    theta = -ops.asin(ops.clip(-r20))  # R_n[2,0] = -R[2,0]
    phi = ops.atan2(r21, r22)  # R_n[2,1] = R[2,1], R_n[2,2] = R[2,2]
    psi = ops.atan2(-r10, r00)  # R_n[1,0] = -R[1,0]
    q_f, r_f = -wy, -wz
    thetadot = q_f * ops.cos(phi) - r_f * ops.sin(phi)
    return px, -py, -pz, phi, theta, psi, vx, -vy, -vz, thetadot


def _euler_rates(phi, theta, p, q, r, ops):
    """``(phidot, psidot)`` (rad/s) from the Fossen body rates; ``thetadot`` is in
    :func:`_pose_terms` (singular at theta = +-pi/2, like the ZYX angles themselves)."""
    s = q * ops.sin(phi) + r * ops.cos(phi)
    return p + s * ops.tan(theta), s / ops.cos(theta)


def pose_and_rate(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """6-DOF pose ``[X, Y, Z, phi, theta, psi]`` and its rate (world-frame velocity and Euler
    angle rates) of the current state (scalar arithmetic)."""
    v = qvel[:6].tolist()
    X, Y, Z, phi, theta, psi, Xd, Yd, Zd, thetad = _pose_terms(qpos[:7].tolist(), v, _SCALAR)
    phid, psid = _euler_rates(phi, theta, v[3], -v[4], -v[5], _SCALAR)
    return np.array([X, Y, Z, phi, theta, psi]), np.array([Xd, Yd, Zd, phid, thetad, psid])


def paper_state(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """``[X, Z, theta, Xdot, Zdot, thetadot]`` of the current state (scalar arithmetic)."""
    X, _, Z, _, theta, _, Xd, _, Zd, thetad = _pose_terms(
        qpos[:7].tolist(), qvel[:6].tolist(), _SCALAR
    )
    return np.array([X, Z, theta, Xd, Zd, thetad])


def paper_states(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """(N, 6) paper states of logged rows ``qpos`` (N, nq) and ``qvel`` (N, nv)."""
    X, _, Z, _, theta, _, Xd, _, Zd, thetad = _pose_terms(qpos[:, :7].T, qvel[:, :6].T, _ARRAY)
    return np.column_stack((X, Z, theta, Xd, Zd, thetad))


def poses(qpos: np.ndarray) -> np.ndarray:
    """(N, 6) Fossen poses ``eta = [X, Y, Z, phi, theta, psi]`` (m, rad) of logged rows."""
    zeros = np.zeros((6, qpos.shape[0]))
    X, Y, Z, phi, theta, psi, *_ = _pose_terms(qpos[:, :7].T, zeros, _ARRAY)
    return np.column_stack((X, Y, Z, phi, theta, psi))


def hull_rotations(qpos: np.ndarray) -> np.ndarray:
    """(N, 3, 3) MuJoCo world-from-body rotations from the free-joint quaternions (wxyz)."""
    w, x, y, z = (qpos[:, 3 + k] for k in range(4))
    n2 = w * w + x * x + y * y + z * z
    rot = np.empty((qpos.shape[0], 3, 3))
    rot[:, 0, 0] = 1 - 2 * (y * y + z * z) / n2
    rot[:, 0, 1] = 2 * (x * y - w * z) / n2
    rot[:, 0, 2] = 2 * (x * z + w * y) / n2
    rot[:, 1, 0] = 2 * (x * y + w * z) / n2
    rot[:, 1, 1] = 1 - 2 * (x * x + z * z) / n2
    rot[:, 1, 2] = 2 * (y * z - w * x) / n2
    rot[:, 2, 0] = 2 * (x * z - w * y) / n2
    rot[:, 2, 1] = 2 * (y * z + w * x) / n2
    rot[:, 2, 2] = 1 - 2 * (x * x + y * y) / n2
    return rot


def body_velocities(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """(N, 6) Fossen body velocities ``nu = [u, v, w, p, q, r]``: ``FLIP R^T v`` and ``FLIP w``."""
    rot = hull_rotations(qpos)
    v_body = np.einsum("nji,nj->ni", rot, qvel[:, 0:3]) @ FLIP  # FLIP symmetric
    w_body = qvel[:, 3:6] @ FLIP
    return np.column_stack((v_body, w_body))
