"""Hydrodynamics of Odyssey IV: our "plugin" attached to the MuJoCo model every physics step.

Equations (Fossen 2021, eqs. 6.1, 10.3), body frame at the CG, relative velocity
``nu_r = nu - [R^T v_c; 0]`` for a steady, irrotational current ``v_c`` (world frame)::

    (M_RB + M_A) nu_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

* Added mass ``M_A`` (6x6, with the fin cross terms) acts as **inertia**: the generalized
  accelerations solve ``(M + J^T M_A J) qacc = f`` in the same step — no force is built from an
  earlier acceleration, so the scheme stays stable with a heave added mass of 0.9x the body mass
  (the failure of lagged schemes in gz-sim #1923 and UUV Simulator #181/#349).
* Munk/Coriolis terms of added mass (Kirchhoff's equations)::

      C_A(nu_r) nu_r = [ w x p ;  w x h + v_r x p ],   [p; h] = M_A nu_r

  plus ``M_A`` times the frame-rotation part of ``d/dt(nu_r)`` (``-w x v_r`` for the linear
  part), which MuJoCo's world-frame translational coordinates do not contain.
* Damping ``D(nu_r) nu_r = D_L nu_r + diag(d_q) |nu_r| nu_r`` (6-DOF, with the fin heave/pitch
  cross terms ``Z_q``, ``M_w`` in ``D_L``).
* Fin lift of the horizontal fin pair at ``x_f``: ``Z_f = -1/2 rho S C_La |u_r| w_f`` with the
  local heave velocity ``w_f = w_r - x_f q``; its moment is ``M_f = -x_f Z_f``. It vanishes at
  hover (no axial flow) and couples heave and pitch in a current.
* Buoyancy ``B`` acts upward at the centre of buoyancy (``BG`` above the CG): with gravity
  (applied by MuJoCo at the CG) it gives the restoring moment ``W BG sin(theta)``.

Why this route (and not MuJoCo built-ins)
-----------------------------------------
MuJoCo's ellipsoid fluid model applies only the velocity part of added mass, not
``-M_A nu_dot``; joint ``armature`` would add inertia along the free joint's *world* axes, exact
only at zero attitude; ``gravcomp`` cancels weight at the CoM with no restoring moment. None is
used: the MJCF sets ``density = viscosity = 0`` and no armature or gravcomp, so nothing is
counted twice.

The exact step (DESIGN.md): ``mj_step1`` -> ``mj_fwdActuation`` -> :meth:`Hydrodynamics.apply`
writes ``qfrc_applied`` -> ``mj_step2``. With ``f_mj = qfrc_actuator + qfrc_passive -
qfrc_bias`` (what MuJoCo already has) and ``g`` the hydrodynamic wrench without the inertial
``-M_A nu_dot`` term, the acceleration we want is ``qacc = (M + J^T M_A J)^-1 (f_mj + J^T g)``;
setting ``qfrc_applied = J^T g - J^T M_A J qacc`` makes MuJoCo's own ``M qacc = f_mj +
qfrc_applied`` produce exactly that ``qacc``.

Cost: in body coordinates ``xi = [R^T v, w, alpha_dot] = S qdot`` (``S`` orthogonal) the
composite mass matrix ``M_b`` is constant (the assembly is symmetric about its shaft), so
``(M_b + M_A)^-1`` is factored once; per step the work is a few 3-vector rotations and one
7x7 matrix-vector product.

All coefficients come from :class:`~odyssey_sim.vehicles.params.VehicleParams`; internally they are
mapped to the MuJoCo body frame (x forward, y port, z up) by the constant flip of
:mod:`odyssey_sim.conventions`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from odyssey_sim.conventions import FLIP, FLIP6
from odyssey_sim.vehicles.params import VehicleParams


@dataclass(frozen=True)
class HydroSwitches:
    """Switch individual hydrodynamic terms off (for tests and studies)."""

    added_mass: bool = True
    damping: bool = True
    fin_lift: bool = True
    buoyancy: bool = True


class Hydrodynamics:
    """Hydrodynamic forces on the hull body of a compiled Odyssey IV model.

    Parameters
    ----------
    model : compiled MuJoCo model with a free-joint body ``hull`` (first joint) and the
        assembly hinge.
    params : vehicle parameters (coefficients in the Fossen body frame).
    current : steady water current in the paper's inertial frame ``(X, Y, Z)`` (m/s, Z down).
    switches : which terms are on.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        params: VehicleParams,
        current: tuple[float, float, float] = (0.0, 0.0, 0.0),
        switches: HydroSwitches | None = None,
    ) -> None:
        switches = switches or HydroSwitches()
        self.params = params
        self.switches = switches
        self.hull_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "hull")
        if self.hull_id < 0 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError("model needs a body 'hull' on a free joint as its first joint")
        self.nv = model.nv
        current_arr = np.asarray(current, dtype=float)
        if current_arr.shape != (3,) or not np.all(np.isfinite(current_arr)):
            raise ValueError(f"current must be 3 finite numbers (m/s), got {current!r}")
        self.current_world_mj = FLIP @ current_arr

        m_a = (
            FLIP6 @ params.added_mass_matrix() @ FLIP6 if switches.added_mass else np.zeros((6, 6))
        )
        self.m_added = m_a
        self.d_linear = FLIP6 @ params.linear_damping_matrix() @ FLIP6
        self.d_quadratic = params.quadratic_damping()  # diagonal: unchanged by the flip
        self.fin_gain = 0.5 * params.rho * params.fin_area * params.fin_lift_slope
        self.fin_x = params.fin_x
        self.buoyancy_force = params.buoyancy
        self.cb_mj = FLIP @ params.center_of_buoyancy

        m_body = self._body_mass_matrix(model)
        self.m_body = m_body
        m_added_full = np.zeros((self.nv, self.nv))
        m_added_full[:6, :6] = m_a
        self.m_added_full = m_added_full
        self.m_total_inv = np.linalg.inv(m_body + m_added_full)
        self.m_locked_inv = np.linalg.inv((m_body + m_added_full)[:6, :6])
        #: External body wrench [force; moment] at the CG, MuJoCo body frame (N, N m): a
        #: disturbance that, unlike ``xfrc_applied``, the added-mass inertia acts on too.
        self.external_wrench = np.zeros(6)
        self._apply_fast = _compile_apply(self)

    @staticmethod
    def _body_mass_matrix(model: mujoco.MjModel) -> np.ndarray:
        """Composite mass matrix in body coordinates (hull upright => S = identity)."""
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        m = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m)
        return m

    # ------------------------------------------------------------------------------------
    def wrench(self, rot: np.ndarray, v_body: np.ndarray, w_body: np.ndarray) -> np.ndarray:
        """Hydrodynamic body wrench ``g`` (MuJoCo body frame, [force; moment] at the CG)
        excluding the inertial term ``-M_A S qacc``.

        Parameters
        ----------
        rot : world-from-body rotation (3x3).
        v_body, w_body : body-frame linear (m/s) and angular (rad/s) velocity of the hull.
        """
        sw = self.switches
        v_r = v_body - rot.T @ self.current_world_mj
        nu_r = np.concatenate((v_r, w_body))
        g = np.zeros(6)
        if sw.added_mass:
            mom = self.m_added @ nu_r
            p_lin, h_ang = mom[:3], mom[3:]
            # -C_A(nu_r) nu_r and -M_A [ -w x v_r ; 0 ] (rotation of the body frame)
            g[:3] -= np.cross(w_body, p_lin)
            g[3:] -= np.cross(w_body, h_ang) + np.cross(v_r, p_lin)
            g += self.m_added[:, :3] @ np.cross(w_body, v_r)
        if sw.damping:
            g -= self.d_linear @ nu_r + self.d_quadratic * np.abs(nu_r) * nu_r
        if sw.fin_lift and self.fin_gain > 0:
            # MuJoCo z up: local fin heave velocity w_f = v_z + (w x r_f)_z = v_z - x_f w_y
            w_f = v_r[2] - self.fin_x * w_body[1]
            f_z = -self.fin_gain * abs(v_r[0]) * w_f
            g[2] += f_z
            g[4] += -self.fin_x * f_z
        if sw.buoyancy:
            f_b = self.buoyancy_force * rot[2, :]  # R^T (0, 0, B)
            g[:3] += f_b
            g[3:] += np.cross(self.cb_mj, f_b)
        return g

    def solve(
        self, data: mujoco.MjData, lock_assembly: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Generalized acceleration with added mass as inertia, and the matching applied force.

        Reference implementation with NumPy (readable; :meth:`apply` is the fast scalar twin,
        tested against this). Needs ``qfrc_actuator``, ``qfrc_passive``, ``qfrc_bias`` and
        ``xmat`` up to date (after ``mj_step1`` + ``mj_fwdActuation``, or ``mj_forward``).
        Returns ``(qacc, qfrc_applied)``. With ``lock_assembly`` the hinge acceleration is held
        at zero (the servo as a rigid lock: the assembly's inertia then moves with the hull).
        """
        rot = data.xmat[self.hull_id].reshape(3, 3)
        qvel = data.qvel
        g = self.wrench(rot, rot.T @ qvel[:3], qvel[3:6]) + self.external_wrench
        f_mj = data.qfrc_actuator + data.qfrc_passive - data.qfrc_bias
        rhs = f_mj.copy()
        rhs[:3] = rot.T @ f_mj[:3]
        rhs[:6] += g
        if lock_assembly:
            acc_body = np.zeros(self.nv)
            acc_body[:6] = self.m_locked_inv @ rhs[:6]
        else:
            acc_body = self.m_total_inv @ rhs
        qfrc = -self.m_added_full @ acc_body
        qfrc[:6] += g
        qfrc[:3] = rot @ qfrc[:3]
        qacc = acc_body.copy()
        qacc[:3] = rot @ acc_body[:3]
        return qacc, qfrc

    def apply(self, data: mujoco.MjData) -> None:
        """Write this step's hydrodynamic generalized force into ``data.qfrc_applied``.

        Same mathematics as :meth:`solve`, run by straight-line scalar code generated once in
        :func:`_compile_apply` with this vehicle's coefficients inlined: for 3- and 6-vectors
        NumPy's per-call overhead (``np.cross`` alone costs ~10 us) would dominate the step.
        """
        self._apply_fast(data)


def _lin(matrix: np.ndarray, row: int, names: tuple[str, ...]) -> str:
    """Source of ``sum_j matrix[row, j] * names[j]`` over the non-zero entries."""
    scale = float(np.abs(matrix).max()) if matrix.size else 0.0
    terms = [
        f"({float(c)!r}) * {names[j]}"
        for j, c in enumerate(matrix[row])
        if abs(c) > 1e-14 * scale and scale > 0
    ]
    return " + ".join(terms) if terms else "0.0"


def _compile_apply(h: Hydrodynamics):
    """Generate the scalar fast path of :meth:`Hydrodynamics.apply` for ``h``'s coefficients."""
    sw = h.switches
    nu = ("ur", "vr", "wr", "wx", "wy", "wz")
    lines = [
        "def apply(data):",
        f"    r00, r01, r02, r10, r11, r12, r20, r21, r22 = data.xmat[{h.hull_id}].tolist()",
        "    qv = data.qvel.tolist()",
        "    vx, vy, vz, wx, wy, wz = qv[0], qv[1], qv[2], qv[3], qv[4], qv[5]",
        "    dx = vx - ({!r}); dy = vy - ({!r}); dz = vz - ({!r})".format(
            *(float(c) for c in h.current_world_mj)
        ),
        "    ur = r00 * dx + r10 * dy + r20 * dz",
        "    vr = r01 * dx + r11 * dy + r21 * dz",
        "    wr = r02 * dx + r12 * dy + r22 * dz",
        "    g0, g1, g2, g3, g4, g5 = ext.tolist()",
    ]
    ma = h.m_added
    if sw.added_mass:
        for i, name in enumerate(("px", "py", "pz", "hx", "hy", "hz")):
            lines.append(f"    {name} = {_lin(ma, i, nu)}")
        lines += [
            "    g0 -= wy * pz - wz * py",
            "    g1 -= wz * px - wx * pz",
            "    g2 -= wx * py - wy * px",
            "    g3 -= (wy * hz - wz * hy) + (vr * pz - wr * py)",
            "    g4 -= (wz * hx - wx * hz) + (wr * px - ur * pz)",
            "    g5 -= (wx * hy - wy * hx) + (ur * py - vr * px)",
            "    c0 = wy * wr - wz * vr; c1 = wz * ur - wx * wr; c2 = wx * vr - wy * ur",
        ]
        for i in range(6):
            lines.append(f"    g{i} += {_lin(ma[:, :3], i, ('c0', 'c1', 'c2'))}")
    if sw.damping:
        for i in range(6):
            dq = float(h.d_quadratic[i])
            lines.append(
                f"    g{i} -= {_lin(h.d_linear, i, nu)} + ({dq!r}) * abs({nu[i]}) * {nu[i]}"
            )
    if sw.fin_lift and h.fin_gain > 0:
        lines += [
            f"    fz = -({h.fin_gain!r}) * abs(ur) * (wr - ({h.fin_x!r}) * wy)",
            "    g2 += fz",
            f"    g4 -= ({h.fin_x!r}) * fz",
        ]
    if sw.buoyancy:
        b = float(h.buoyancy_force)
        bx, by, bz = (float(c) for c in h.cb_mj)
        lines += [
            f"    fbx = ({b!r}) * r20; fby = ({b!r}) * r21; fbz = ({b!r}) * r22",
            "    g0 += fbx; g1 += fby; g2 += fbz",
            f"    g3 += ({by!r}) * fbz - ({bz!r}) * fby",
            f"    g4 += ({bz!r}) * fbx - ({bx!r}) * fbz",
            f"    g5 += ({bx!r}) * fby - ({by!r}) * fbx",
        ]
    nv = h.nv
    lines += [
        "    act = data.qfrc_actuator.tolist()",
        "    pas = data.qfrc_passive.tolist()",
        "    bias = data.qfrc_bias.tolist()",
    ]
    for i in range(nv):
        lines.append(f"    f{i} = act[{i}] + pas[{i}] - bias[{i}]")
    lines += [
        "    b0 = r00 * f0 + r10 * f1 + r20 * f2 + g0",
        "    b1 = r01 * f0 + r11 * f1 + r21 * f2 + g1",
        "    b2 = r02 * f0 + r12 * f1 + r22 * f2 + g2",
        "    b3 = f3 + g3; b4 = f4 + g4; b5 = f5 + g5",
    ]
    for i in range(6, nv):
        lines.append(f"    b{i} = f{i}")
    rhs = tuple(f"b{i}" for i in range(nv))
    for i in range(nv):
        lines.append(f"    a{i} = {_lin(h.m_total_inv, i, rhs)}")
    acc = tuple(f"a{i}" for i in range(6))
    for i in range(6):
        lines.append(f"    q{i} = g{i} - ({_lin(ma, i, acc)})")
    rest = ", 0.0" * (nv - 6)
    lines += [
        "    data.qfrc_applied[:] = ("
        "r00 * q0 + r01 * q1 + r02 * q2, r10 * q0 + r11 * q1 + r12 * q2, "
        f"r20 * q0 + r21 * q1 + r22 * q2, q3, q4, q5{rest})",
    ]
    namespace: dict[str, object] = {"ext": h.external_wrench}
    exec("\n".join(lines), namespace)  # noqa: S102 - generated from our own coefficients
    return namespace["apply"]
