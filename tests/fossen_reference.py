"""Independent 6-DOF reference model of Odyssey IV in Fossen's vector form (tests only).

Written from :class:`~odyssey_sim.vehicles.params.VehicleParams` alone: no MuJoCo, and nothing from
``odyssey_sim.plant.hydrodynamics`` or ``odyssey_sim.plant.simulator``. Fossen (2021), body
frame ``b`` at the CG (x forward, y starboard, z down), NED inertial frame, unit quaternion ``q =
[eta, eps]`` (NED-from-body)::

    p_dot = R(q) nu_1,          q_dot = 1/2 [-eps^T; eta I + S(eps)] nu_2

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta)
        = tau_fin(nu_r) + tau

* ``nu_r = nu - [R^T v_c; 0]`` for a constant, irrotational current ``v_c`` (NED). Because
  ``d/dt(R^T v_c) = -S(nu_2) R^T v_c``, ``nu_r_dot = nu_dot + [nu_2 x R^T v_c; 0]``: the
  added-mass inertia acts on the *relative* acceleration (Fossen eq. 10.3); with no current
  this is ``M nu_dot`` with ``M = M_RB + M_A``.
* ``C_RB(nu) = [[0, -m S(nu_1)], [-m S(nu_1), -S(I_g nu_2)]]`` (about the CG, Fossen eq. 3.56
  with ``r_g = 0``).
* ``C_A(nu_r) = [[0, -S(A11 nu_1 + A12 nu_2)], [-S(A11 nu_1 + A12 nu_2),
  -S(A21 nu_1 + A22 nu_2)]]`` with ``M_A = [[A11, A12], [A21, A22]]`` (Fossen eq. 6.43).
* ``D(nu_r) = D_L + diag(d_q |nu_r|)``.
* ``g(eta) = -[f_g + f_b; r_b x f_b]``, ``f_g = R^T [0, 0, W]``, ``f_b = -R^T [0, 0, B]``,
  ``r_b = (0, 0, -BG)`` (Fossen eq. 4.6 with ``r_g = 0``).
* Fin lift and cross-flow drag at ``r_f = (x_f, 0, 0)``: with ``w_f = w_r - x_f q``,
  ``Z_f = -1/2 rho S (C_La |u_r| + C_D |w_f|) w_f``, ``M_f = -x_f Z_f`` (the drag part is
  damping: off with ``damping``).
* ``tau``: a body-frame force ``f_a`` at the assembly point ``r_a`` (the ideal actuator,
  moment ``r_a x f_a``) plus a body wrench at the CG.

* Waterplane restoring of a surface vessel (CSAD): ``g(eta) += G eta`` with ``eta = [n, e, d,
  phi, theta, psi]`` (ZYX Euler angles of the quaternion), buoyancy = weight at the CG
  (Fossen eq. 4.35, the linear DP model).

The numbers come from :class:`Numbers` (built from a ``VehicleParams`` or a ``CSADParams`` by
:func:`numbers_of`: the source parameter sets, not the ``Hull`` the plant is generated from).

The whole vehicle is one rigid body (the MuJoCo assembly, held by its velocity servo at zero
relative rate, moves with the hull). Options drop individual terms so that tests can show
they have teeth (``coriolis="none"`` drops ``C_A``; ``coriolis="naive"`` also drops the
frame-rotation part, i.e. it treats added mass as inertia on ``R^T d(R nu_1)/dt``, the error a
simulator in world-frame coordinates makes without the Munk terms).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from odyssey_sim.vehicles.csad import CSADParams
from odyssey_sim.vehicles.params import VehicleParams

RTOL = 1e-10
ATOL = 1e-12


def skew(a: np.ndarray) -> np.ndarray:
    """Fossen's ``S(a)``: ``S(a) b = a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def quat_rotation(q: np.ndarray) -> np.ndarray:
    """``R(q) = I + 2 eta S(eps) + 2 S(eps)^2`` (Fossen eq. 2.72), NED-from-body."""
    q = np.asarray(q, float) / np.linalg.norm(q)
    s = skew(q[1:])
    return np.eye(3) + 2.0 * q[0] * s + 2.0 * s @ s


def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """Unit quaternion of ZYX Euler angles (Fossen eq. 2.83 equivalent)."""
    cr, sr = np.cos(phi / 2), np.sin(phi / 2)
    cp, sp = np.cos(theta / 2), np.sin(theta / 2)
    cy, sy = np.cos(psi / 2), np.sin(psi / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_from_rotation(rot: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles ``(phi, theta, psi)`` of a NED-from-body rotation (Fossen eq. 2.18)."""
    theta = -np.arcsin(np.clip(rot[2, 0], -1.0, 1.0))
    return (
        float(np.arctan2(rot[2, 1], rot[2, 2])),
        float(theta),
        float(np.arctan2(rot[1, 0], rot[0, 0])),
    )


@dataclass(frozen=True)
class Numbers:
    """The generic numbers the reference needs (SI, Fossen body frame at the CG)."""

    mass: float
    inertia: tuple[float, float, float]
    m_a: np.ndarray
    d_l: np.ndarray
    d_q: np.ndarray
    gravity: float
    buoyancy: float
    r_b: np.ndarray
    r_a: np.ndarray
    fin_gain: float = 0.0
    fin_drag: float = 0.0
    fin_x: float = 0.0
    restoring: np.ndarray | None = None
    #: the fin pair's roll drag K = -k |p| p (N m s^2)
    fin_roll: float = 0.0


def numbers_of(params: VehicleParams | CSADParams) -> Numbers:
    """:class:`Numbers` from a source parameter set, written from its scalar fields."""
    if isinstance(params, CSADParams):
        c = params
        m_a = np.diag([c.a11, c.a22, c.a33, c.a44, c.a55, c.a66])
        for i, j, a, b in (
            (1, 3, c.a24, c.a42),
            (1, 5, c.a26, c.a62),
            (2, 4, c.a35, c.a53),
            (3, 5, c.a46, c.a64),
        ):
            m_a[i, j] = m_a[j, i] = (a + b) / 2
        g = np.zeros((6, 6))
        g[2, 2], g[3, 3], g[4, 4] = c.g33, c.g44, c.g55
        g[2, 4] = g[4, 2] = c.g35
        # damping: 1/2 rho C_D A; laminar Stokes-layer shear rho sqrt(omega nu / 2) on the
        # wetted box L (B + 2T) (yaw: times L^2 / 12); vertical 2 zeta sqrt(G M)
        d_q = np.array(
            [
                0.5 * c.rho * c.cd_surge * c.beam * c.draft,
                0.5 * c.rho * c.cd_sway * c.length * c.draft,
                0.0,
                0.0,
                0.0,
                0.5 * c.rho * c.cd_sway * c.draft * c.length**4 / 32,
            ]
        )
        mt = np.array([c.mass] * 3 + [c.ixx, c.iyy, c.izz]) + np.diag(m_a)
        skin = c.rho * np.sqrt(c.skin_friction_frequency * c.kinematic_viscosity / 2)
        skin *= c.length * (c.beam + 2 * c.draft)
        d_l = np.diag(
            [
                skin,
                skin,
                2 * c.zeta_heave * np.sqrt(c.g33 * mt[2]),
                2 * c.zeta_roll * np.sqrt(c.g44 * mt[3]),
                2 * c.zeta_pitch * np.sqrt(c.g55 * mt[4]),
                skin * c.length**2 / 12,
            ]
        )
        return Numbers(
            mass=c.mass,
            inertia=(c.ixx, c.iyy, c.izz),
            m_a=m_a,
            d_l=d_l,
            d_q=d_q,
            gravity=c.gravity,
            buoyancy=c.mass * c.gravity,
            r_b=np.zeros(3),
            r_a=np.zeros(3),
            restoring=g,
        )
    p = params
    m_a = -np.diag([p.x_udot, p.y_vdot, p.z_wdot, p.k_pdot, p.m_qdot, p.n_rdot])
    m_a[2, 4] = -p.z_qdot
    m_a[4, 2] = -p.m_wdot
    d_l = -np.diag([p.x_u, p.y_v, p.z_w, p.k_p, p.m_q, p.n_r])
    d_l[2, 4] = -p.z_q
    d_l[4, 2] = -p.m_w
    return Numbers(
        mass=p.mass,
        inertia=(p.ixx, p.iyy, p.izz),
        m_a=m_a,
        d_l=d_l,
        d_q=-np.array([p.x_uu, p.y_vv, p.z_ww, p.k_pp, p.m_qq, p.n_rr]),
        gravity=p.gravity,
        buoyancy=p.mass * p.gravity + p.net_buoyancy,
        r_b=np.array([0.0, 0.0, -p.bg]),
        r_a=np.array([p.assembly_x, 0.0, p.assembly_z]),
        fin_gain=0.5 * p.rho * p.fin_area * p.fin_lift_slope,
        fin_drag=0.5 * p.rho * p.fin_area * p.fin_drag_coefficient,
        fin_x=p.fin_x,
        fin_roll=_fin_roll_strips(p),
    )


def _fin_roll_strips(p: VehicleParams, strips: int = 4000) -> float:
    """The two fin plates' roll drag coefficient by a strip sum (not the closed form): a strip
    at span station r of chord c meets the cross-flow p r, drag 1/2 rho C_D c (p r)|p r| dr,
    moment r times that, so k = 2 * sum 1/2 rho C_D c r^3 dr from root to tip."""
    edges = np.linspace(p.fin_root, p.fin_root + p.fin_span, strips + 1)
    mid = 0.5 * (edges[1:] + edges[:-1])
    per_fin = np.sum(0.5 * p.rho * p.fin_drag_coefficient * p.fin_chord * mid**3 * np.diff(edges))
    return float(2.0 * per_fin)


@dataclass
class FossenReference:
    """Reference 6-DOF ODE of the vehicle.

    Parameters
    ----------
    params : the vehicle.
    current : constant current in NED (m/s).
    added_mass, damping, buoyancy, gravity, fin_lift : switch terms on/off.
    coriolis : ``"full"`` (correct), ``"none"`` (no ``C_A``) or ``"naive"`` (see module doc).
    """

    params: VehicleParams | CSADParams
    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    added_mass: bool = True
    damping: bool = True
    buoyancy: bool = True
    gravity: bool = True
    fin_lift: bool = True
    coriolis: str = "full"
    # derived
    m_rb: np.ndarray = field(init=False, repr=False)
    m_a: np.ndarray = field(init=False, repr=False)
    m_inv: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.n = numbers_of(self.params)
        if self.coriolis not in ("full", "none", "naive"):
            raise ValueError(f"coriolis must be full, none or naive, got {self.coriolis!r}")
        # Built from the source parameters' scalar fields (numbers_of), Fossen signs.
        self.m_rb = np.diag([n.mass] * 3 + list(n.inertia))
        self.m_a = n.m_a.copy() if self.added_mass else np.zeros((6, 6))
        self.m_inv = np.linalg.inv(self.m_rb + self.m_a)
        self.d_l = n.d_l
        self.d_q = n.d_q
        self.i_g = np.diag(n.inertia)
        self.v_c = np.asarray(self.current, float)
        self.weight = n.mass * n.gravity if self.gravity else 0.0
        self.buoy = n.buoyancy if self.buoyancy else 0.0
        self.restoring = n.restoring if (self.buoyancy and n.restoring is not None) else None
        self.r_b = n.r_b
        self.r_a = n.r_a
        self.fin_gain = n.fin_gain if self.fin_lift else 0.0
        self.fin_drag = n.fin_drag if self.damping else 0.0

    # ---- matrices ----------------------------------------------------------------------
    def c_rb(self, nu: np.ndarray) -> np.ndarray:
        m = self.n.mass
        c = np.zeros((6, 6))
        c[:3, 3:] = -m * skew(nu[:3])
        c[3:, :3] = -m * skew(nu[:3])
        c[3:, 3:] = -skew(self.i_g @ nu[3:])
        return c

    def c_a(self, nu_r: np.ndarray) -> np.ndarray:
        a11, a12 = self.m_a[:3, :3], self.m_a[:3, 3:]
        a21, a22 = self.m_a[3:, :3], self.m_a[3:, 3:]
        s1 = skew(a11 @ nu_r[:3] + a12 @ nu_r[3:])
        s2 = skew(a21 @ nu_r[:3] + a22 @ nu_r[3:])
        c = np.zeros((6, 6))
        c[:3, 3:] = -s1
        c[3:, :3] = -s1
        c[3:, 3:] = -s2
        return c

    def d(self, nu_r: np.ndarray) -> np.ndarray:
        return self.d_l + np.diag(self.d_q * np.abs(nu_r))

    def g(self, rot: np.ndarray) -> np.ndarray:
        e_z = rot.T @ np.array([0.0, 0.0, 1.0])
        f_g = self.weight * e_z
        f_b = -self.buoy * e_z
        return -np.concatenate((f_g + f_b, np.cross(self.r_b, f_b)))

    def tau(self, force_at_assembly, wrench_cg) -> np.ndarray:
        f = np.asarray(force_at_assembly, float)
        tau = np.concatenate((f, np.cross(self.r_a, f)))
        return tau + np.asarray(wrench_cg, float)

    # ---- dynamics ----------------------------------------------------------------------
    def nu_dot(
        self,
        quat: np.ndarray,
        nu: np.ndarray,
        force_at_assembly=(0.0, 0.0, 0.0),
        wrench_cg=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        depth: float = 0.0,
    ) -> np.ndarray:
        """Body acceleration ``nu_dot`` (Fossen frame) at attitude ``quat`` and velocity ``nu``
        (``depth``: the NED ``d`` from the floating equilibrium, for a surface vessel)."""
        rot = quat_rotation(quat)
        nu = np.asarray(nu, float)
        v_cb = rot.T @ self.v_c
        nu_r = nu.copy()
        nu_r[:3] -= v_cb
        rhs = self.tau(force_at_assembly, wrench_cg) - self.c_rb(nu) @ nu - self.g(rot)
        if self.restoring is not None:
            phi, theta, _ = euler_from_rotation(rot)
            rhs -= self.restoring[:, 2:5] @ np.array([depth, phi, theta])
        if self.damping:
            rhs -= self.d(nu_r) @ nu_r
        if self.fin_gain or self.fin_drag:
            w_f = nu_r[2] - self.n.fin_x * nu_r[4]
            z_f = -(self.fin_gain * abs(nu_r[0]) + self.fin_drag * abs(w_f)) * w_f
            rhs[2] += z_f
            rhs[4] += -self.n.fin_x * z_f
        if self.damping and self.n.fin_roll:
            rhs[3] -= self.n.fin_roll * abs(nu_r[3]) * nu_r[3]
        if self.coriolis != "none" and self.coriolis != "naive":
            rhs -= self.c_a(nu_r) @ nu_r
        omega = nu[3:]
        if self.coriolis == "naive":
            # added mass acting on R^T d/dt(R nu_1) = nu_1_dot + w x nu_1, no Munk/Coriolis
            rhs -= self.m_a[:, :3] @ np.cross(omega, nu[:3])
        else:
            # M_A nu_r_dot = M_A nu_dot + M_A [w x R^T v_c; 0] (current seen from the body)
            rhs -= self.m_a[:, :3] @ np.cross(omega, v_cb)
        return self.m_inv @ rhs

    def rhs(self, t, y, force_at_assembly, wrench_cg) -> np.ndarray:
        """State ``y = [n, e, d, eta, eps1, eps2, eps3, u, v, w, p, q, r]`` (13,)."""
        quat = y[3:7]
        nu = y[7:13]
        rot = quat_rotation(quat)
        eta, eps = quat[0], quat[1:]
        w = nu[3:]
        qdot = 0.5 * np.concatenate(([-eps @ w], eta * w + np.cross(eps, w)))
        # keep |q| = 1 against integration drift (standard constraint stabilisation)
        qdot += 10.0 * (1.0 - quat @ quat) * quat
        return np.concatenate(
            (rot @ nu[:3], qdot, self.nu_dot(quat, nu, force_at_assembly, wrench_cg, y[2]))
        )

    def simulate(
        self,
        y0: np.ndarray,
        segments: list[tuple[float, tuple, tuple]],
        t_eval_step: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Integrate over piecewise-constant inputs.

        ``segments`` is a list of ``(duration, force_at_assembly, wrench_cg)``; each segment is
        integrated separately (no discontinuity inside a DOP853 step). Returns ``(t, Y)``
        sampled every ``t_eval_step`` from 0 (inclusive) to the end (inclusive).
        """
        y = np.asarray(y0, float)
        ts, ys = [0.0], [y.copy()]
        t0 = 0.0
        for duration, f_a, w_cg in segments:
            n = int(round(duration / t_eval_step))
            t_eval = t0 + t_eval_step * np.arange(1, n + 1)
            sol = solve_ivp(
                self.rhs,
                (t0, t0 + n * t_eval_step),
                y,
                method="DOP853",
                rtol=RTOL,
                atol=ATOL,
                t_eval=t_eval,
                args=(f_a, w_cg),
            )
            if not sol.success:
                raise RuntimeError(sol.message)
            ts.extend(sol.t)
            ys.extend(sol.y.T)
            y = sol.y[:, -1]
            t0 = t0 + n * t_eval_step
        return np.array(ts), np.array(ys)

    # ---- invariants ------------------------------------------------------------------------
    def kinetic_energy(self, nu: np.ndarray) -> float:
        """``1/2 nu^T (M_RB + M_A) nu``."""
        nu = np.asarray(nu, float)
        return 0.5 * float(nu @ (self.m_rb + self.m_a) @ nu)

    def impulse(self, pos: np.ndarray, quat: np.ndarray, nu: np.ndarray) -> np.ndarray:
        """World (NED) linear and angular impulse (about the NED origin) of body + fluid."""
        rot = quat_rotation(quat)
        mom = (self.m_rb + self.m_a) @ np.asarray(nu, float)
        p_w = rot @ mom[:3]
        return np.concatenate((p_w, rot @ mom[3:] + np.cross(pos, p_w)))


def paper_signals(y: np.ndarray) -> np.ndarray:
    """``[X, Z, theta, Xdot, Zdot, thetadot]`` rows from reference states ``y`` (N, 13)."""
    out = np.empty((len(y), 6))
    for i, row in enumerate(np.atleast_2d(y)):
        rot = quat_rotation(row[3:7])
        phi, theta, _ = euler_from_rotation(rot)
        vel = rot @ row[7:10]
        q, r = row[11], row[12]
        out[i] = [row[0], row[2], theta, vel[0], vel[2], q * np.cos(phi) - r * np.sin(phi)]
    return out


# ---- frame conversion of MuJoCo arrays (pure NumPy; the tests pass data.qpos / data.qvel) ----
_FLIP = np.diag([1.0, -1.0, -1.0])


def state_from_mujoco(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Reference state ``y`` (13,) from MuJoCo free-joint ``qpos[:7]``, ``qvel[:6]``.

    MuJoCo: world x fwd, y port, z up; quaternion wxyz world-from-hull; ``qvel[:3]`` world
    linear velocity, ``qvel[3:6]`` hull-frame angular velocity. The NED/Fossen frames are the
    MuJoCo ones turned by pi about x, so the quaternion's y, z components change sign.
    """
    qpos = np.asarray(qpos, float)
    qvel = np.asarray(qvel, float)
    quat_mj = qpos[3:7] / np.linalg.norm(qpos[3:7])
    quat = quat_mj * np.array([1.0, 1.0, -1.0, -1.0])
    rot = quat_rotation(quat)
    pos = _FLIP @ qpos[:3]
    nu1 = rot.T @ (_FLIP @ qvel[:3])
    nu2 = _FLIP @ qvel[3:6]
    return np.concatenate((pos, quat, nu1, nu2))


def mujoco_from_state(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`state_from_mujoco`: ``(qpos[:7], qvel[:6])``."""
    y = np.asarray(y, float)
    quat = y[3:7] / np.linalg.norm(y[3:7])
    rot = quat_rotation(quat)
    qpos = np.concatenate((_FLIP @ y[:3], quat * np.array([1.0, 1.0, -1.0, -1.0])))
    qvel = np.concatenate((_FLIP @ (rot @ y[7:10]), _FLIP @ y[10:13]))
    return qpos, qvel


def nu_dot_from_mujoco(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """Fossen ``nu_dot`` from MuJoCo ``qacc[:6]`` (world linear, hull-frame angular).

    ``nu_1 = R^T v`` so ``nu_1_dot = R^T v_dot - w x nu_1`` (in the Fossen frame).
    """
    y = state_from_mujoco(qpos, qvel)
    rot = quat_rotation(y[3:7])
    nu1, w = y[7:10], y[10:13]
    lin = rot.T @ (_FLIP @ np.asarray(qacc[:3], float)) - np.cross(w, nu1)
    return np.concatenate((lin, _FLIP @ np.asarray(qacc[3:6], float)))


# ---- Fossen's published linear low-speed DP models (supply vessel, semi-submersible) -------
# Written from the source parameter sets' raw [S] fields (the bis matrices of supply.py, the
# matrices about CO of semisub.py), in the source's own form and reference point: nothing from
# odyssey_sim.vehicles.spec (no H(r) transform, no Hull), nothing from the plant.


def rzyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """Fossen's ``R_zyx`` (2021 eq. 2.18), NED-from-body."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def tzyx(phi: float, theta: float) -> np.ndarray:
    """Fossen's ``T_zyx`` (2021 eq. 2.28): Euler-angle rates from body rates."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, tt = np.cos(theta), np.tan(theta)
    return np.array([[1.0, sf * tt, cf * tt], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])


def supply_dp_reference(params, forces, t_end, current=(0.0, 0.0), t_eval=None):
    """Fossen's supply vessel, ``M nu_dot + D nu_r = tau``, ``eta_dot = R(psi) nu`` (3-DOF).

    ``forces``: thrust (N) of the six thrusters (tunnel 1-4 along +y at ``tunnel_x``, main
    5-6 along +x at ``main_y``), held from t = 0; ``current``: (X, Y) NED (m/s). Returns
    ``solve_ivp``'s solution of ``[x, y, psi, u, v, r]``.
    """
    p = params
    t_inv = np.diag([1.0, 1.0, p.length])
    m3 = p.mass * t_inv @ np.array(p.m_bis) @ t_inv
    d3 = p.mass * np.sqrt(p.gravity / p.length) * t_inv @ np.array(p.d_bis) @ t_inv
    config = np.array(
        [
            [0, 0, 0, 0, 1, 1],
            [1, 1, 1, 1, 0, 0],
            [*p.tunnel_x, -p.main_y[0], -p.main_y[1]],
        ],
        float,
    )
    tau = config @ np.asarray(forces, float)
    m_inv = np.linalg.inv(m3)
    v_c = np.asarray(current, float)

    def rhs(_t, s):
        psi = s[2]
        c, si = np.cos(psi), np.sin(psi)
        rot = np.array([[c, -si, 0.0], [si, c, 0.0], [0.0, 0.0, 1.0]])
        nu_c = np.array([c * v_c[0] + si * v_c[1], -si * v_c[0] + c * v_c[1], 0.0])
        return np.concatenate((rot @ s[3:], m_inv @ (tau - d3 @ (s[3:] - nu_c))))

    return solve_ivp(
        rhs, (0.0, t_end), np.zeros(6), rtol=RTOL, atol=ATOL, t_eval=t_eval, method="DOP853"
    )


def semisub_dp_reference(params, forces, t_end, t_eval=None):
    """Fossen's semi-submersible at CO: ``M nu_dot + D nu + G eta = tau`` (6-DOF, matrices
    about CO), ``eta_dot = J(eta) nu`` (ZYX Euler angles); ``tau = [X, Y, 0, 0, 0, N]`` of the
    source's configuration matrix (tunnel thrusters along +y at ``tunnel_x``, mains along +x
    at ``y = +-L/2``). Returns ``solve_ivp``'s solution of ``[eta_CO, nu_CO]`` (12,)."""
    p = params
    m = p.scale_mass * (np.array(p.m_rb, float) + np.array(p.m_a, float))
    d = p.scale_damping * np.array(p.d, float)
    g = p.scale_mass * np.diag(p.g_diag)
    half = p.length / 2
    config = np.array([[0, 0, 0, 0, 1, 1], [1, 1, 1, 1, 0, 0], [*p.tunnel_x, -half, half]], float)
    t3 = config @ np.asarray(forces, float)
    tau = np.array([t3[0], t3[1], 0.0, 0.0, 0.0, t3[2]])
    m_inv = np.linalg.inv(m)

    def rhs(_t, s):
        eta, nu = s[:6], s[6:]
        phi, theta, psi = eta[3:]
        eta_dot = np.concatenate((rzyx(phi, theta, psi) @ nu[:3], tzyx(phi, theta) @ nu[3:]))
        return np.concatenate((eta_dot, m_inv @ (tau - d @ nu - g @ eta)))

    return solve_ivp(
        rhs, (0.0, t_end), np.zeros(12), rtol=RTOL, atol=ATOL, t_eval=t_eval, method="DOP853"
    )


def point_pose_from_mujoco(qpos: np.ndarray, r_point: np.ndarray) -> np.ndarray:
    """``eta`` of the body point at ``r_point`` (Fossen body frame, from the CG) from MuJoCo
    ``qpos``: its NED position from its rest position (CG at the origin, upright), and the ZYX
    Euler angles ``[x, y, z, phi, theta, psi]``."""
    y = state_from_mujoco(qpos, np.zeros(6))
    rot = quat_rotation(y[3:7])
    r = np.asarray(r_point, float)
    return np.concatenate((y[:3] + rot @ r - r, euler_from_rotation(rot)))


def otter_reference(params, thrust, t_end, current=(0.0, 0.0), t_eval=None):
    """Fossen's Otter USV at CO (``vehicles/otter.py``, ``Otter.dynamics``), 6-DOF::

        M nu_dot + C(nu) nu + D nu + d_N |r| r e_6 + G eta = tau + tau_cf(nu) + g_0(eta)

    ``M = M_RB + M_A`` about CO, ``C = H(r_g)^T [[m S(w), 0], [0, -S(I_g w)]] H(r_g) +
    C_A(nu)`` (Fossen's ``m2c`` of the symmetric ``M_A``), ``tau_cf`` the strip sum of
    ``crossFlowDrag`` written out here (Hoerner's coefficient by ``np.interp``), ``g_0 = [R^T
    f_p; r_p x R^T f_p]`` the payload's weight, ``tau = [T_1 + T_2, 0, 0, 0, 0, -l_1 T_1 -
    l_2 T_2]`` for the held thrusts ``thrust = (T_1, T_2)`` (N, port, starboard);
    ``eta_dot = J(eta) nu``. In a constant current ``current`` (NED X, Y, m/s) the source's
    form: every term of ``nu_r = nu - [R^T v_c; 0]`` (``C_RB`` depends on ``w`` only) and
    ``nu_dot = nu_r_dot + [-w x R^T v_c; 0]`` (the source's ``Dnu_c``, here with the full
    rotation). Returns ``solve_ivp``'s solution of ``[eta_CO, nu_CO]`` (12,)."""
    p = params
    r_g = p.r_g()
    m_a = p.added_mass()
    m = p.rigid_body_mass() + m_a
    m_inv = np.linalg.inv(m)
    d = p.damping()
    d_n = p.yaw_quadratic_factor * d[5, 5]
    g = p.restoring()
    i_g = p.inertia_cg()
    h = np.eye(6)
    h[:3, 3:] = skew(r_g).T
    l1, l2 = -p.pontoon_y, p.pontoon_y
    t1, t2 = thrust
    tau = np.array([t1 + t2, 0.0, 0.0, 0.0, 0.0, -l1 * t1 - l2 * t2])
    draft = p.mass / p.rho / (2 * p.pontoon_cb * p.pontoon_beam * p.length)
    b_2t = [
        0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
        0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031,
    ]  # fmt: skip
    c_d = [
        1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
        0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593,
    ]  # fmt: skip
    cd_2d = np.interp(p.pontoon_beam / (2 * draft), b_2t, c_d)
    dx = p.length / 20
    strips_x = [-p.length / 2 + i * dx for i in range(21)]
    f_p = np.array([0.0, 0.0, p.payload_mass * p.gravity])
    r_p = np.array(p.payload_position)
    a = 0.5 * (m_a + m_a.T)
    v_c = np.array([current[0], current[1], 0.0])

    def cross_flow(nu):
        y_h = n_h = 0.0
        for x in strips_x:
            u_cf = abs(nu[1] + x * nu[5]) * (nu[1] + x * nu[5])
            y_h -= 0.5 * 1026.0 * draft * cd_2d * u_cf * dx
            n_h -= 0.5 * 1026.0 * draft * cd_2d * x * u_cf * dx
        return np.array([0.0, y_h, 0.0, 0.0, 0.0, n_h])

    def rhs(_t, s):
        eta, nu_abs = s[:6], s[6:]
        phi, theta, psi = eta[3:]
        rot = rzyx(phi, theta, psi)
        v_cb = rot.T @ v_c
        nu = nu_abs - np.concatenate((v_cb, np.zeros(3)))  # relative
        c_cg = np.zeros((6, 6))
        c_cg[:3, :3] = p.mass * skew(nu[3:])
        c_cg[3:, 3:] = -skew(i_g @ nu[3:])
        p1 = a[:3, :3] @ nu[:3] + a[:3, 3:] @ nu[3:]
        p2 = a[3:, :3] @ nu[:3] + a[3:, 3:] @ nu[3:]
        c_a = np.zeros((6, 6))
        c_a[:3, 3:] = -skew(p1)
        c_a[3:, :3] = -skew(p1)
        c_a[3:, 3:] = -skew(p2)
        f_b = rot.T @ f_p
        g_0 = np.concatenate((f_b, np.cross(r_p, f_b)))
        damp = d @ nu
        damp[5] += d_n * abs(nu[5]) * nu[5]
        force = tau - (h.T @ c_cg @ h + c_a) @ nu - damp + cross_flow(nu) - g @ eta + g_0
        eta_dot = np.concatenate((rot @ nu_abs[:3], tzyx(phi, theta) @ nu_abs[3:]))
        dnu_c = np.concatenate((-np.cross(nu_abs[3:], v_cb), np.zeros(3)))
        return np.concatenate((eta_dot, m_inv @ force + dnu_c))

    return solve_ivp(
        rhs, (0.0, t_end), np.zeros(12), rtol=RTOL, atol=ATOL, t_eval=t_eval, method="DOP853"
    )


def _m2c(m: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Fossen's ``m2c``: ``[[0, -S(p)], [-S(p), -S(h)]]`` with ``[p; h] = sym(M) nu``."""
    ms = 0.5 * (m + m.T)
    p, h = ms[:3] @ nu, ms[3:] @ nu
    c = np.zeros((6, 6))
    c[:3, 3:] = -skew(p)
    c[3:, :3] = -skew(p)
    c[3:, 3:] = -skew(h)
    return c


def remus100_reference(params, commands, t_end, t_eval=None):
    """Fossen's REMUS 100 at CO (``vehicles/remus100.py``, ``remus100.dynamics``) in still
    water, 6-DOF, written from the source parameter set's raw [S] fields::

        M nu_dot = tau + tau_liftdrag + tau_crossflow - (C_RB + C_A~ + D(U)) nu - g(eta)

    ``M = H(r_g)^T M_RB,CG H(r_g) + M_A`` (a spheroid, Lamb's k-factors), ``C_RB =
    m2c(M_RB, nu)``, ``C_A~`` Fossen's ``m2c(M_A, nu)`` with its eight entries zeroed, ``D(U)``
    diagonal with the surge and sway entries times ``exp(-3 U)``, ``g = gvect(W, B, ...)``,
    the lift and drag of a wing of span ``diam`` and area ``S`` with the angle of attack, the
    21-strip cross-flow drag, the fins' lift and drag and the propeller's thrust and torque
    (``K_prop / 10``) from the lagged actuator states ``[delta_r, delta_s, n]``
    (``x_dot = (sat(x_c) - x) / T``). ``commands(t)`` gives ``(delta_r, delta_s, n)`` (rad,
    rad, rpm), piecewise constant; the integration restarts at every ``breaks`` time of
    ``commands.breaks``. Returns ``(t, y)`` with ``y`` rows ``[eta_CO, nu_CO, delta_r,
    delta_s, n]`` at ``t_eval``.
    """
    p = params
    rho, grav = p.rho, p.gravity
    a, b = p.length / 2, p.diameter / 2
    m = 4 / 3 * np.pi * rho * a * b**2
    ix, iy = 2 / 5 * m * b**2, 1 / 5 * m * (a**2 + b**2)
    r_g = np.array(p.cg, float)
    h = np.eye(6)
    h[:3, 3:] = skew(r_g).T
    m_rb = h.T @ np.diag([m, m, m, ix, iy, iy]) @ h
    e = np.sqrt(1 - (b / a) ** 2)
    lg = np.log((1 + e) / (1 - e))
    alpha_0 = 2 * (1 - e**2) / e**3 * (0.5 * lg - e)
    beta_0 = 1 / e**2 - (1 - e**2) / (2 * e**3) * lg
    k1, k2 = alpha_0 / (2 - alpha_0), beta_0 / (2 - beta_0)
    kp = e**4 * (beta_0 - alpha_0) / ((2 - e**2) * (2 * e**2 - (2 - e**2) * (beta_0 - alpha_0)))
    m_a = np.diag([m * k1, m * k2, m * k2, p.roll_added_inertia * ix, kp * iy, kp * iy])
    mm = m_rb + m_a
    m_inv = np.linalg.inv(mm)
    w = m * grav
    bg = r_g[2] - p.cb[2]
    d_diag = np.array(
        [
            mm[0, 0] / p.surge_time_constant,
            mm[1, 1] / p.sway_time_constant,
            mm[2, 2] / p.sway_time_constant,
            mm[3, 3] * 2 * p.zeta_roll * np.sqrt(w * bg / mm[3, 3]),
            mm[4, 4] * 2 * p.zeta_pitch * np.sqrt(w * bg / mm[4, 4]),
            mm[5, 5] / p.yaw_time_constant,
        ]
    )
    s_area = p.area_fraction * p.length * p.diameter
    cd_0 = p.hull_drag_coefficient * np.pi * b**2 / s_area
    aspect = p.diameter**2 / s_area
    cl_alpha = np.pi * aspect / (1 + np.sqrt(1 + (aspect / 2) ** 2))
    b_2t = [
        0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
        0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031,
    ]  # fmt: skip
    c_d = [
        1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
        0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593,
    ]  # fmt: skip
    cd_2d = np.interp(0.5, b_2t, c_d)  # B / 2T with B = T = diam
    dx = p.length / 20
    strips_x = [-p.length / 2 + i * dx for i in range(21)]
    fin_area = 2 * p.fin_area
    x_fin = -a
    d_prop = p.propeller_diameter
    j_max = p.advance_ratio_max
    limits = np.array([p.max_rudder, p.max_stern_plane, p.max_rpm])
    lags = np.array([p.fin_time_constant, p.fin_time_constant, p.propeller_time_constant])
    zeroed = [(4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5)]

    def forces(nu, u_act):
        u_r, v_r, w_r = nu[:3]
        speed = np.sqrt(u_r**2 + v_r**2 + w_r**2)
        alpha = np.arctan2(w_r, u_r)
        cl = cl_alpha * alpha
        cd = cd_0 + cl**2 / (np.pi * p.oswald * aspect)
        f_drag = 0.5 * rho * speed**2 * s_area * cd
        f_lift = 0.5 * rho * speed**2 * s_area * cl
        tau_ld = np.array(
            [
                np.cos(alpha) * -f_drag - np.sin(alpha) * -f_lift,
                0.0,
                np.sin(alpha) * -f_drag + np.cos(alpha) * -f_lift,
                0.0,
                0.0,
                0.0,
            ]
        )
        y_h = n_h = 0.0
        for x in strips_x:
            u_cf = abs(v_r + x * nu[5]) * (v_r + x * nu[5])
            y_h -= 0.5 * rho * p.diameter * cd_2d * u_cf * dx
            n_h -= 0.5 * rho * p.diameter * cd_2d * x * u_cf * dx
        tau_cf = np.array([0.0, y_h, 0.0, 0.0, 0.0, n_h])
        delta_r, delta_s, n_rpm = u_act
        n_rps = n_rpm / 60
        v_a = 0.944 * speed
        if n_rps > 0:
            x_prop = (
                rho
                * d_prop**4
                * (
                    p.kt_0 * abs(n_rps) * n_rps
                    + (p.kt_max - p.kt_0) / j_max * (v_a / d_prop) * abs(n_rps)
                )
            )
            k_prop = (
                rho
                * d_prop**5
                * (
                    p.kq_0 * abs(n_rps) * n_rps
                    + (p.kq_max - p.kq_0) / j_max * (v_a / d_prop) * abs(n_rps)
                )
            )
        else:
            x_prop = rho * d_prop**4 * p.kt_0 * abs(n_rps) * n_rps
            k_prop = rho * d_prop**5 * p.kq_0 * abs(n_rps) * n_rps
        u_rh2 = u_r**2 + v_r**2
        u_rv2 = u_r**2 + w_r**2
        x_r = -0.5 * rho * u_rh2 * fin_area * p.rudder_lift_slope * delta_r**2
        x_s = -0.5 * rho * u_rv2 * fin_area * p.stern_plane_lift_slope * delta_s**2
        y_r = -0.5 * rho * u_rh2 * fin_area * p.rudder_lift_slope * delta_r
        z_s = -0.5 * rho * u_rv2 * fin_area * p.stern_plane_lift_slope * delta_s
        tau = np.array(
            [
                (1 - p.thrust_deduction) * x_prop + x_r + x_s,
                y_r,
                z_s,
                k_prop / 10,
                -x_fin * z_s,
                x_fin * y_r,
            ]
        )
        c_a = _m2c(m_a, nu)
        for i, j in zeroed:
            c_a[i, j] = 0.0
        d = np.diag(d_diag)
        d[0, 0] *= np.exp(-3 * speed)
        d[1, 1] *= np.exp(-3 * speed)
        return tau + tau_ld + tau_cf - (_m2c(m_rb, nu) + c_a + d) @ nu

    def rhs(t, s, cmd):
        eta, nu, u_act = s[:6], s[6:12], s[12:]
        phi, theta, psi = eta[3:]
        sth, cth, sph = np.sin(theta), np.cos(theta), np.sin(phi)
        g = np.array([0.0, 0.0, 0.0, bg * w * cth * sph, bg * w * sth, 0.0])  # gvect, W = B
        nu_dot = m_inv @ (forces(nu, u_act) - g)
        eta_dot = np.concatenate((rzyx(phi, theta, psi) @ nu[:3], tzyx(phi, theta) @ nu[3:]))
        return np.concatenate((eta_dot, nu_dot, (np.clip(cmd, -limits, limits) - u_act) / lags))

    t_eval = np.asarray(t_eval if t_eval is not None else [t_end], float)
    edges = [0.0, *[tb for tb in commands.breaks if 0.0 < tb < t_end], t_end]
    y0 = np.zeros(15)
    out_t, out_y = [], []
    for t0, t1 in zip(edges[:-1], edges[1:], strict=True):
        cmd = np.array(commands(0.5 * (t0 + t1)), float)
        inside = t_eval[(t_eval > t0) & (t_eval <= t1)] if t0 > 0 else t_eval[t_eval <= t1]
        sol = solve_ivp(
            rhs,
            (t0, t1),
            y0,
            args=(cmd,),
            rtol=RTOL,
            atol=ATOL,
            method="DOP853",
            t_eval=np.unique(np.append(inside, t1)),
            dense_output=False,
        )
        keep = np.isin(sol.t, inside)
        out_t.append(sol.t[keep])
        out_y.append(sol.y[:, keep])
        y0 = sol.y[:, -1]
    return np.concatenate(out_t), np.concatenate(out_y, axis=1)
