"""Hydrodynamics of a vehicle hull: our "plugin" applied to the MuJoCo model every physics step.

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
* Damping ``D(nu_r) nu_r = D_L nu_r + diag(d_q) |nu_r| nu_r`` (6-DOF): ``D_L`` is the hull's
  physical linear part (skin friction), *not* the design models' describing-function
  equivalent (``Hull.design_damping``), which stands for the quadratic term already here.
* Fins: the horizontal fin pair at ``x_f`` sees the local heave velocity ``w_f = w_r - x_f q``
  and makes ``Z_f = -1/2 rho S (C_La |u_r| + C_D |w_f|) w_f``, its moment ``M_f = -x_f Z_f``.
  The lift vanishes at hover (no axial flow) and couples heave and pitch in a current; the
  plates' cross-flow drag couples them at hover. Rolling, the plates meet the cross-flow
  ``p y`` at their span station ``y``: the roll drag ``K_f = -k_f,p |p| p`` (``FinPair.
  roll_drag``, the strip integral over the span). The two are superposed: exact for heave and
  pitch alone and for roll alone; the strip integral's cross terms (``w_f`` and ``p`` together)
  are left out.
* Strip-theory cross-flow drag (``Hull.cross_flow``, Fossen's ``crossFlowDrag``): strip ``i``
  at ``(x_i, 0, z)`` sees ``v_i = v_r + x_i r - z p`` and makes ``Y_i = -k_i |v_i| v_i``;
  the sum acts in sway, roll (``-z Y``) and yaw (``sum x_i Y_i``)
  (:meth:`Hydrodynamics._add_cross_flow`).
* Flow-dependent terms at the hull's flow point P (``Hull.flow_point``, the point a published
  model writes them about), whose relative velocity is ``v_P = v_r + w x r_P`` and speed
  ``U = |v_P|`` (:meth:`Hydrodynamics._flow_velocity`):

  - speed-dependent linear damping ``-exp(-k U) D_U nu_r`` (``Hull.speed_damping``);
  - hull lift and drag with the angle of attack ``alpha = atan2(w_P, u_P)``
    (``Hull.lift_drag``, :meth:`Hydrodynamics._add_lift_drag`);
  - masked Munk terms: with ``Hull.munk_mask`` the ``C_A`` block above is replaced by
    ``-(mask o C_A(nu_P)) nu_P`` formed about P (Fossen's ``m2c`` of ``M_A`` moved to P) and
    moved to the CG (:meth:`Hydrodynamics._add_masked_munk`);
  - control fins (``VehicleSpec.control_fins``): lift ``1/2 rho S C_Ld U_f^2 delta`` along the
    lift axis and drag ``1/2 rho S C_D U_f^2 delta^2`` against ``x`` at the fin,
    ``U_f^2 = u_P^2 + (v_P . n)^2``, ``delta`` the fin actuator's activation;
  - propellers (``VehicleSpec.propellers``): thrust and shaft torque from the shaft speed
    (the actuator's activation, rpm) and the advance speed ``(1 - w) U``
    (:meth:`Hydrodynamics._add_controls`).
* Buoyancy ``B`` acts upward at the centre of buoyancy (``BG`` above the CG): with gravity
  (applied by MuJoCo at the CG) it gives the restoring moment ``W BG sin(theta)``.
* Waterplane restoring of a surface vessel (a hull with a restoring matrix ``G``, Fossen
  2021 eq. 4.35): its buoyancy equals its weight and acts at the CG, cancelling MuJoCo's
  gravity exactly at the floating equilibrium, and every change is the linear
  ``g_G = -G eta`` (paper frame, body axes) with ``eta = [X, Y, Z, phi, theta, psi]`` from
  that equilibrium. Only ``Z = -z_mj`` (world), ``phi = atan2(R_21, R_22)`` and
  ``theta = asin(R_20)`` (``R`` the MuJoCo world-from-body rotation; the formulas of
  :mod:`odyssey_sim.plant.state`) enter; ``-FLIP6 G eta`` is the MuJoCo body wrench.
  It is the linear model MCSimPython and Fossen's DP models use: exact for the small heave,
  roll and pitch of station keeping, not for capsizing.
* Restoring about a reference point P (``Hull.restoring_point``, a linear model published
  about a point CO other than the CG): ``-G_P eta_P`` with P's exact heave and the roll and
  pitch angles, its moment moved to the CG (:meth:`Hydrodynamics._add_point_restoring`).
* World-fixed point loads (``Hull.loads``, e.g. a payload's weight): ``R^T f`` at the body
  point ``r``, its moment ``r x R^T f`` (:meth:`Hydrodynamics._add_point_loads`).
* Fossen's linear low-speed (DP) model (``Hull.coriolis`` False): no ``C_A`` terms, and the
  rigid-body ``C_RB(nu) nu`` MuJoCo computes added back, so the plant integrates
  ``M nu_dot + D nu_r + G eta = tau`` exactly (:meth:`Hydrodynamics._add_low_speed_terms`).
* A rotating disturbance (:class:`RotatingForce`, the ``rotating-disturbance`` scenario): a
  force of magnitude ``F`` at the CG, fixed in the *world* frame, turning at ``omega`` in a
  plane spanned by two paper-frame axes ``(e1, e2)``::

      f_world(t) = F (cos(omega t + phi) e1 + sin(omega t + phi) e2),   body: R^T f_world

  (:meth:`Hydrodynamics._add_rotating_force`; the compiled twin is ``rotating_force`` in
  :mod:`odyssey_sim.plant.step_kernel`). Like the external wrench it goes through the
  added-mass solve.

Why this route (and not MuJoCo built-ins)
-----------------------------------------
MuJoCo's ellipsoid fluid model applies only the velocity part of added mass, not
``-M_A nu_dot``; joint ``armature`` would add inertia along the free joint's *world* axes, exact
only at zero attitude; ``gravcomp`` cancels weight at the CoM with no restoring moment. None is
used: the MJCF sets ``density = viscosity = 0`` and no armature or gravcomp, so nothing is
counted twice.

The exact step (docs/design.md §3): ``mj_step1`` -> ``mj_fwdActuation`` ->
:meth:`Hydrodynamics.apply` writes ``qfrc_applied`` -> ``mj_step2``. With ``f_mj = qfrc_actuator
+ qfrc_passive - qfrc_bias`` (what MuJoCo already has) and ``g`` the hydrodynamic wrench without
the inertial ``-M_A nu_dot`` term, the acceleration we want is ``qacc = (M + J^T M_A J)^-1 (f_mj
+ J^T g)``; setting ``qfrc_applied = J^T g - J^T M_A J qacc`` makes MuJoCo's own ``M qacc = f_mj
+ qfrc_applied`` produce exactly that ``qacc``.

Cost: in body coordinates ``xi = [R^T v, w, alpha_dot] = S qdot`` (``S`` orthogonal) the
composite mass matrix ``M_b`` is constant (the assembly is symmetric about its shaft), so
``(M_b + M_A)^-1`` is factored once; per step the work is a few 3-vector rotations and one
7x7 matrix-vector product.

All coefficients come from the vehicle's :class:`~odyssey_sim.vehicles.spec.Hull`; internally
they are mapped to the MuJoCo body frame (x forward, y port, z up) by the constant flip of
:mod:`odyssey_sim.conventions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from odyssey_sim.conventions import FLIP, FLIP6
from odyssey_sim.vehicles.spec import ControlFin, Hull, Propeller, move_matrix


@dataclass(frozen=True)
class HydroSwitches:
    """Switch individual hydrodynamic terms off (for tests and studies)."""

    added_mass: bool = True
    damping: bool = True
    fin_lift: bool = True
    buoyancy: bool = True  # hydrostatics: buoyancy and, for a surface vessel, G


#: Paper-frame unit vectors of the axes a rotating disturbance may turn between.
_PAPER_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class RotatingForce:
    """A world-frame force at the CG of constant magnitude turning at a constant rate.

    ``f(t) = magnitude (cos(rate t + phase) e1 + sin(rate t + phase) e2)``, ``e1, e2`` the
    paper-frame (X forward, Y starboard, Z down) unit axes named by ``plane`` (``"XZ"``: from
    +X towards +Z, i.e. down; ``"XY"``: from +X towards +Y, i.e. starboard), ``t`` the
    simulation time (s). ``magnitude`` (N) >= 0, ``rate`` (rad/s) and ``phase`` (rad) finite.
    """

    magnitude: float
    rate: float
    phase: float = 0.0
    plane: str = "XZ"

    def __post_init__(self) -> None:
        values = (self.magnitude, self.rate, self.phase)
        if not all(math.isfinite(float(v)) for v in values) or self.magnitude < 0:
            raise ValueError(f"rotating force needs magnitude >= 0, finite rate and phase: {self}")
        if (
            len(self.plane) != 2
            or self.plane[0] == self.plane[1]
            or not set(self.plane) <= set(_PAPER_AXES)
        ):
            raise ValueError(f"rotating force plane must be two of X, Y, Z, got {self.plane!r}")

    def axes_mj(self) -> tuple[np.ndarray, np.ndarray]:
        """``(e1, e2)`` in the MuJoCo world frame."""
        return tuple(FLIP @ np.array(_PAPER_AXES[a]) for a in self.plane)  # type: ignore[return-value]

    def world_force_mj(self, t: float) -> np.ndarray:
        """``f(t)`` in the MuJoCo world frame (N): the operations of the step, in their order."""
        e1, e2 = self.axes_mj()
        angle = self.rate * t + self.phase
        a_c = self.magnitude * math.cos(angle)
        a_s = self.magnitude * math.sin(angle)
        return a_c * e1 + a_s * e2


class Hydrodynamics:
    """Hydrodynamic forces on the hull body of a compiled vehicle model.

    Parameters
    ----------
    model : compiled MuJoCo model with a free-joint body ``hull`` (first joint) and the
        azimuth-unit hinges (generated by :mod:`odyssey_sim.plant.mjcf`).
    hull : the vehicle's hull coefficients (Fossen body frame).
    current : steady water current in the paper's inertial frame ``(X, Y, Z)`` (m/s, Z down).
    switches : which terms are on.
    disturbance : an optional :class:`RotatingForce` (None: none).
    control_fins, propellers : the vehicle's actuators whose force the flow makes (their
        actuators' activations are the fin angles and shaft speeds).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        hull: Hull,
        current: tuple[float, float, float] = (0.0, 0.0, 0.0),
        switches: HydroSwitches | None = None,
        disturbance: RotatingForce | None = None,
        *,
        control_fins: tuple[ControlFin, ...] = (),
        propellers: tuple[Propeller, ...] = (),
    ) -> None:
        switches = switches or HydroSwitches()
        if disturbance is not None and not isinstance(disturbance, RotatingForce):
            raise ValueError(f"disturbance must be a RotatingForce, got {disturbance!r}")
        #: The rotating disturbance, None when there is none (or its magnitude is 0).
        self.disturbance = disturbance if disturbance and disturbance.magnitude > 0 else None
        self.hull = hull
        self.switches = switches
        self.hull_id = model.body("hull").id
        if model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or model.jnt_bodyid[0] != self.hull_id:
            raise ValueError("model needs a body 'hull' on a free joint as its first joint")
        self.nv = model.nv
        current_arr = np.asarray(current, dtype=float)
        if current_arr.shape != (3,) or not np.all(np.isfinite(current_arr)):
            raise ValueError(f"current must be 3 finite numbers (m/s), got {current!r}")
        self.current_world_mj = FLIP @ current_arr

        m_a = FLIP6 @ hull.added_mass_matrix() @ FLIP6 if switches.added_mass else np.zeros((6, 6))
        self.m_added = m_a
        self.d_linear = FLIP6 @ hull.linear_damping_matrix() @ FLIP6
        self.d_quadratic = np.array(hull.quadratic_damping)  # diagonal: unchanged by the flip
        #: ``(1/2 rho S C_La, 1/2 rho S C_D, x_f)`` of each fin pair, the lift gain 0 with
        #: ``fin_lift`` off and the drag gain 0 with ``damping`` off.
        self.fins = tuple(
            (
                0.5 * hull.rho * f.area * f.lift_slope * switches.fin_lift,
                0.5 * hull.rho * f.area * f.drag_coefficient * switches.damping,
                f.x,
            )
            for f in hull.fins
            if f.area > 0 and (switches.fin_lift or switches.damping)
        )
        #: ``sum k_f,p`` of the fin pairs' roll drag ``K = -k |p| p`` (0 with ``damping`` off)
        self.fin_roll_drag = sum(f.roll_drag for f in hull.fins) * switches.damping
        #: ``(x_i, k_i)`` of the cross-flow strips (MuJoCo frame; none with ``damping`` off)
        #: and the strip line's height ``h`` (MuJoCo z up: minus the description's ``z``)
        strips = hull.cross_flow
        self.cross_flow: tuple[tuple[float, float], ...] = (
            tuple(zip(strips.stations, strips.coefficients, strict=True))
            if strips is not None and switches.damping
            else ()
        )
        self.cross_flow_height = 0.0 if strips is None else -strips.z
        self.buoyancy_force = hull.buoyancy
        self.cb_mj = FLIP @ np.array(hull.center_of_buoyancy)
        #: Columns (Z, phi, theta) of ``FLIP6 G``: MuJoCo body wrench per unit of each; None
        #: for a submerged hull.
        self.restoring_mj = (
            (FLIP6 @ hull.restoring_matrix())[:, 2:5] if hull.is_surface_vessel else None
        )
        self._init_model_form(hull)
        self._init_flow_terms(model, hull, control_fins, propellers)

        m_body = self._body_mass_matrix(model)
        self.m_body = m_body
        m_added_full = np.zeros((self.nv, self.nv))
        m_added_full[:6, :6] = m_a
        self.m_added_full = m_added_full
        #: ``(M_b + M_A)^-1``, its round-off entries (<= 1e-14 of the largest, standing for
        #: exact zeros) set to zero
        self.m_total_inv = _without_roundoff(np.linalg.inv(m_body + m_added_full))
        self.m_locked_inv = np.linalg.inv((m_body + m_added_full)[:6, :6])
        #: External body wrench [force; moment] at the CG, MuJoCo body frame (N, N m): a
        #: disturbance that, unlike ``xfrc_applied``, the added-mass inertia acts on too.
        self.external_wrench = np.zeros(6)

    @staticmethod
    def _body_mass_matrix(model: mujoco.MjModel) -> np.ndarray:
        """Composite mass matrix in body coordinates (hull upright => S = identity)."""
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        m = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, m)
        return m

    # ------------------------------------------------------------------------------------
    def wrench(
        self,
        rot: np.ndarray,
        v_body: np.ndarray,
        w_body: np.ndarray,
        pos: np.ndarray | None = None,
        act: np.ndarray | None = None,
    ) -> np.ndarray:
        """Hydrodynamic body wrench ``g`` (MuJoCo body frame, [force; moment] at the CG)
        excluding the inertial term ``-M_A S qacc``.

        Parameters
        ----------
        rot : world-from-body rotation (3x3).
        v_body, w_body : body-frame linear (m/s) and angular (rad/s) velocity of the hull.
        pos : world position of the CG (MuJoCo frame, m); only the waterplane restoring of a
            surface vessel uses it (default: at the equilibrium height).
        act : the model's actuator activations (``data.act``: the control fins' angles and
            the propellers' shaft speeds); default all zero.
        """
        v_r = np.asarray(v_body, dtype=float) - _rot_t(rot, self.current_world_mj)
        w = np.asarray(w_body, dtype=float)
        return self._wrench(rot, v_r, w, pos, np.zeros(6), act)

    def _wrench(
        self,
        rot: np.ndarray,
        v_r: np.ndarray,
        w_body: np.ndarray,
        pos: np.ndarray | None,
        g: np.ndarray,
        act: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`wrench` added to ``g`` (in place), from the relative velocity ``v_r``.

        Every sum runs in a fixed order (:func:`_matvec`, the cross products written out by
        ``np.cross``) so that the compiled loop (:mod:`odyssey_sim.plant.step_kernel`,
        ``hydro_wrench``) reproduces it bit for bit.
        """
        sw = self.switches
        nu_r = np.concatenate((v_r, w_body))
        ma = self.m_added
        flow = self._flow_velocity(v_r, w_body) if self.flow_terms else None
        if sw.added_mass and self.coriolis:
            if self.munk is None:
                mom = _matvec(ma, nu_r)
                p_lin, h_ang = mom[:3], mom[3:]
                # -C_A(nu_r) nu_r and -M_A [ -w x v_r ; 0 ] (rotation of the body frame)
                g[:3] -= np.cross(w_body, p_lin)
                g[3:] -= np.cross(w_body, h_ang) + np.cross(v_r, p_lin)
            else:
                self._add_masked_munk(flow, w_body, g)
            c = np.cross(w_body, v_r)
            g += ma[:, 0] * c[0] + ma[:, 1] * c[1] + ma[:, 2] * c[2]
        if sw.damping:
            g -= _matvec(self.d_linear, nu_r) + self.d_quadratic * np.abs(nu_r) * nu_r
            if self.speed_damping is not None:
                scale = math.exp(-self.speed_damping_decay * flow[3])
                d_u = self.speed_damping
                for i in range(6):
                    s = 0.0
                    for j in range(6):
                        s += d_u[i, j] * nu_r[j]
                    g[i] -= scale * s
        for lift_gain, drag_gain, fin_x in self.fins:
            # MuJoCo z up: local fin heave velocity w_f = v_z + (w x r_f)_z = v_z - x_f w_y
            w_f = v_r[2] - fin_x * w_body[1]
            f_z = -(lift_gain * abs(v_r[0]) + drag_gain * abs(w_f)) * w_f
            g[2] += f_z
            g[4] -= fin_x * f_z
        # the fins' roll drag (roll rate and moment: the same axis in both frames)
        g[3] -= self.fin_roll_drag * abs(w_body[0]) * w_body[0]
        if self.cross_flow:
            self._add_cross_flow(v_r, w_body, g)
        if self.lift_drag is not None:
            self._add_lift_drag(flow, g)
        if self.control_fins or self.propellers:
            self._add_controls(flow, act, g)
        if sw.buoyancy:
            f_b = self.buoyancy_force * rot[2, :]  # R^T (0, 0, B)
            g[:3] += f_b
            g[3:] += np.cross(self.cb_mj, f_b)
        if sw.buoyancy and self.restoring_mj is not None:
            heave = 0.0 if pos is None else -float(pos[2])
            phi = math.atan2(rot[2, 1], rot[2, 2])
            theta = math.asin(min(1.0, max(-1.0, rot[2, 0])))
            r = self.restoring_mj
            g -= r[:, 0] * heave + r[:, 1] * phi + r[:, 2] * theta
        if sw.buoyancy and self.point_restoring is not None:
            self._add_point_restoring(rot, pos, g)
        if not self.coriolis:
            self._add_low_speed_terms(rot, v_r, w_body, g)
        if self.loads:
            self._add_point_loads(rot, g)
        return g

    def _add_cross_flow(self, v_r: np.ndarray, w_body: np.ndarray, g: np.ndarray) -> None:
        """The strip-theory cross-flow drag (``Hull.cross_flow``), added to ``g``. MuJoCo body
        frame: strip ``i`` at ``r_i = (x_i, 0, h)`` meets ``v_i = v_y + w_z x_i - w_x h`` and
        makes ``F_y = -k_i |v_i| v_i``; the sums' moments are ``K = -h Y``, ``N = sum x_i F_y``
        (strips summed in order, as the compiled ``cross_flow_drag``)."""
        h = self.cross_flow_height
        base = v_r[1] - w_body[0] * h
        wz = w_body[2]
        y_sum = 0.0
        n_sum = 0.0
        for x, k in self.cross_flow:
            v_i = base + wz * x
            f = -k * abs(v_i) * v_i
            y_sum += f
            n_sum += x * f
        g[1] += y_sum
        g[3] -= h * y_sum
        g[5] += n_sum

    # ---- flow-dependent terms at the flow point P -----------------------------------------------
    def _init_flow_terms(
        self,
        model: mujoco.MjModel,
        hull: Hull,
        control_fins: tuple[ControlFin, ...],
        propellers: tuple[Propeller, ...],
    ) -> None:
        """Coefficients of the flow-dependent terms (MuJoCo body frame)."""
        sw = self.switches
        #: P, the point whose relative velocity the flow-dependent terms read (MuJoCo frame)
        self.flow_point_mj = FLIP @ np.array(hull.flow_point)
        #: ``D_U`` of ``exp(-k U) D_U nu_r`` and ``k`` (None with the damping off or no D_U)
        self.speed_damping = (
            FLIP6 @ np.array(hull.speed_damping) @ FLIP6
            if hull.speed_damping is not None and sw.damping
            else None
        )
        self.speed_damping_decay = float(hull.speed_damping_decay)
        ld = hull.lift_drag
        #: ``(1/2 rho S, C_L_alpha, C_D0, k_induced)`` of the hull's lift and drag, or None
        self.lift_drag = (
            (0.5 * hull.rho * ld.area, ld.lift_slope, ld.drag_coefficient, ld.induced_drag)
            if ld is not None and sw.damping
            else None
        )
        #: ``(M_A about P, mask)`` of the masked Munk terms (MuJoCo frame), or None
        self.munk = None
        if hull.munk_mask is not None and sw.added_mass and hull.coriolis:
            m_a_p = move_matrix(hull.added_mass_matrix(), hull.flow_point)
            self.munk = (FLIP6 @ m_a_p @ FLIP6, np.array(hull.munk_mask))
        adr = model.actuator_actadr
        #: per control fin: ``(act address, r (3), n (3), 1/2 rho S C_Ld, 1/2 rho S C_D)``
        self.control_fins = tuple(
            (
                int(adr[model.actuator(f.name).id]),
                FLIP @ np.array(f.position),
                FLIP @ np.array(f.lift_axis),
                0.5 * hull.rho * f.area * f.lift_slope * sw.fin_lift,
                0.5 * hull.rho * f.area * f.drag_coefficient * sw.damping,
            )
            for f in control_fins
        )
        #: per propeller: ``(act address, r (3), d (3), (D, K_T0, dK_T/dJ, K_Q0, dK_Q/dJ,
        #: 1 - w, 1 - t, rho D^4, rho D^5, torque factor))``
        self.propellers = tuple(
            (
                int(adr[model.actuator(p.name).id]),
                FLIP @ np.array(p.position),
                FLIP @ np.array(p.direction),
                (
                    p.diameter,
                    p.thrust_coefficient,
                    p.thrust_slope,
                    p.torque_coefficient,
                    p.torque_slope,
                    1.0 - p.wake_fraction,
                    1.0 - p.thrust_deduction,
                    hull.rho * p.diameter**4,
                    hull.rho * p.diameter**5,
                    p.torque_factor,
                ),
            )
            for p in propellers
        )
        #: whether any term reads the flow point's velocity
        self.flow_terms = bool(
            self.speed_damping is not None
            or self.lift_drag is not None
            or self.munk is not None
            or self.control_fins
            or self.propellers
        )

    def _flow_velocity(self, v_r: np.ndarray, w: np.ndarray) -> tuple[float, float, float, float]:
        """``(u_P, v_P, w_P, U)``: the relative velocity ``v_r + w x r_P`` of the flow point
        (MuJoCo body frame) and its magnitude."""
        r = self.flow_point_mj
        ux = v_r[0] + (w[1] * r[2] - w[2] * r[1])
        uy = v_r[1] + (w[2] * r[0] - w[0] * r[2])
        uz = v_r[2] + (w[0] * r[1] - w[1] * r[0])
        return ux, uy, uz, math.sqrt(ux * ux + uy * uy + uz * uz)

    def _add_masked_munk(self, flow: tuple, w: np.ndarray, g: np.ndarray) -> None:
        """``-(mask o C_A(nu_P)) nu_P`` about P moved to the CG, added to ``g``: Fossen's
        ``C_A = [[0, -S(p)], [-S(p), -S(h)]]`` with ``[p; h] = M_A^P nu_P`` (``m2c``),
        ``-S(p) = [[0, p_z, -p_y], [-p_z, 0, p_x], [p_y, -p_x, 0]]``; each row's non-zero
        entries written out (column order), each weighted by its mask entry."""
        m_a, k = self.munk  # type: ignore[misc]
        n0, n1, n2, n3, n4, n5 = flow[0], flow[1], flow[2], w[0], w[1], w[2]
        mom = [0.0] * 6
        for i in range(6):
            s = 0.0
            s += m_a[i, 0] * n0
            s += m_a[i, 1] * n1
            s += m_a[i, 2] * n2
            s += m_a[i, 3] * n3
            s += m_a[i, 4] * n4
            s += m_a[i, 5] * n5
            mom[i] = s
        p0, p1, p2, h0, h1, h2 = mom
        f0 = k[0, 4] * p2 * n4 + k[0, 5] * -p1 * n5
        f1 = k[1, 3] * -p2 * n3 + k[1, 5] * p0 * n5
        f2 = k[2, 3] * p1 * n3 + k[2, 4] * -p0 * n4
        f3 = k[3, 1] * p2 * n1 + k[3, 2] * -p1 * n2 + k[3, 4] * h2 * n4 + k[3, 5] * -h1 * n5
        f4 = k[4, 0] * -p2 * n0 + k[4, 2] * p0 * n2 + k[4, 3] * -h2 * n3 + k[4, 5] * h0 * n5
        f5 = k[5, 0] * p1 * n0 + k[5, 1] * -p0 * n1 + k[5, 3] * h1 * n3 + k[5, 4] * -h0 * n4
        r = self.flow_point_mj
        g[0] -= f0
        g[1] -= f1
        g[2] -= f2
        g[3] -= f3 + (r[1] * f2 - r[2] * f1)
        g[4] -= f4 + (r[2] * f0 - r[0] * f2)
        g[5] -= f5 + (r[0] * f1 - r[1] * f0)

    def _add_lift_drag(self, flow: tuple, g: np.ndarray) -> None:
        """The hull's lift and drag with the angle of attack at P, added to ``g``. Fossen
        frame: ``alpha = atan2(w, u)``, ``X = -cos(alpha) D + sin(alpha) L``, ``Z = -sin(alpha)
        D - cos(alpha) L``; MuJoCo frame ``z`` up: ``w = -u_z`` and ``F_z = -Z``."""
        half_rho_s, cl_alpha, cd0, k_ind = self.lift_drag  # type: ignore[misc]
        ux, uz, speed = flow[0], flow[2], flow[3]
        alpha = math.atan2(-uz, ux)
        cl = cl_alpha * alpha
        cd = cd0 + k_ind * cl * cl
        q = half_rho_s * speed * speed
        f_lift = q * cl
        f_drag = q * cd
        ca = math.cos(alpha)
        sa = math.sin(alpha)
        fx = ca * -f_drag - sa * -f_lift
        fz = -(sa * -f_drag + ca * -f_lift)
        r = self.flow_point_mj
        g[0] += fx
        g[2] += fz
        g[3] += r[1] * fz
        g[4] += r[2] * fx - r[0] * fz
        g[5] -= r[1] * fx

    def _add_controls(self, flow: tuple, act: np.ndarray | None, g: np.ndarray) -> None:
        """The control fins' lift and drag and the propellers' thrust and torque, from their
        activations ``act`` (zero when None), added to ``g`` (MuJoCo body frame)."""
        ux, uy, uz, speed = flow
        for adr, r, n, lift_gain, drag_gain in self.control_fins:
            delta = 0.0 if act is None else float(act[adr])
            vn = ux * n[0] + uy * n[1] + uz * n[2]
            u2 = ux * ux + vn * vn
            lift = lift_gain * u2 * delta
            drag = drag_gain * u2 * delta * delta
            _add_force_at(g, r, lift * n[0] - drag, lift * n[1], lift * n[2])
        for adr, r, d, (dia, kt0, kts, kq0, kqs, w1, t1, rd4, rd5, tf) in self.propellers:
            n_s = (0.0 if act is None else float(act[adr])) / 60.0
            if n_s > 0.0:
                j_term = (w1 * speed / dia) * abs(n_s)
                kt = kt0 * abs(n_s) * n_s + kts * j_term
                kq = kq0 * abs(n_s) * n_s + kqs * j_term
            else:
                kt = kt0 * abs(n_s) * n_s
                kq = kq0 * abs(n_s) * n_s
            thrust = t1 * (rd4 * kt)
            torque = tf * (rd5 * kq)
            _add_force_at(g, r, thrust * d[0], thrust * d[1], thrust * d[2])
            g[3] += torque * d[0]
            g[4] += torque * d[1]
            g[5] += torque * d[2]

    def control_forces(
        self, rot: np.ndarray, qvel: np.ndarray, act: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The force each control fin and propeller applies (``VehicleSpec.controls`` order) at
        ``n`` states: the formulas of :meth:`_add_controls`, row by row.

        Parameters
        ----------
        rot : (n, 3, 3) hull rotation, MuJoCo world from body.
        qvel : (n, nv) MuJoCo velocities (world linear, body angular first).
        act : (n, na) the actuators' activations.

        Returns
        -------
        along : (n, c) each fin's lift along its lift axis, each propeller's hull force
            ``(1 - t) T`` along its direction (N).
        vector : (n, c, 3) each one's whole force on the hull, MuJoCo body frame (N): a fin's
            lift along its axis and its drag against ``x``, a propeller's thrust.
        """
        n = rot.shape[0]
        c = len(self.control_fins) + len(self.propellers)
        along, vector = np.zeros((n, c)), np.zeros((n, c, 3))
        if c == 0 or n == 0:
            return along, vector
        rel = qvel[:, :3] - self.current_world_mj
        v_r = rot[:, 0, :] * rel[:, 0:1] + rot[:, 1, :] * rel[:, 1:2] + rot[:, 2, :] * rel[:, 2:3]
        w = qvel[:, 3:6]
        r = self.flow_point_mj
        ux = v_r[:, 0] + (w[:, 1] * r[2] - w[:, 2] * r[1])
        uy = v_r[:, 1] + (w[:, 2] * r[0] - w[:, 0] * r[2])
        uz = v_r[:, 2] + (w[:, 0] * r[1] - w[:, 1] * r[0])
        speed = np.sqrt(ux * ux + uy * uy + uz * uz)
        for k, (adr, _, axis, lift_gain, drag_gain) in enumerate(self.control_fins):
            delta = act[:, adr]
            vn = ux * axis[0] + uy * axis[1] + uz * axis[2]
            u2 = ux * ux + vn * vn
            lift = lift_gain * u2 * delta
            drag = drag_gain * u2 * delta * delta
            along[:, k] = lift
            vector[:, k] = lift[:, None] * axis
            vector[:, k, 0] -= drag
        first = len(self.control_fins)
        for k, (adr, _, d, (dia, kt0, kts, _kq0, _kqs, w1, t1, rd4, _, _)) in enumerate(
            self.propellers
        ):
            n_s = act[:, adr] / 60.0
            kt = kt0 * np.abs(n_s) * n_s + np.where(
                n_s > 0.0, kts * ((w1 * speed / dia) * np.abs(n_s)), 0.0
            )
            thrust = t1 * (rd4 * kt)
            along[:, first + k] = thrust
            vector[:, first + k] = thrust[:, None] * d
        return along, vector

    def _add_point_loads(self, rot: np.ndarray, g: np.ndarray) -> None:
        """The hull's world-fixed point loads (``Hull.loads``): ``R^T f`` at ``r``, added to
        ``g`` with its moment ``r x R^T f`` about the CG (MuJoCo frames)."""
        for r, f_world in self.loads:
            f = _rot_t(rot, f_world)
            g[:3] += f
            g[3:] += np.cross(r, f)

    # ---- model form: restoring about a reference point, the linear low-speed model ----------
    def _init_model_form(self, hull: Hull) -> None:
        """Coefficients of :meth:`_add_point_restoring` and :meth:`_add_low_speed_terms`."""
        point = FLIP @ np.array(hull.restoring_point)
        #: ``(columns Z, phi, theta of FLIP6 G_P with the moments moved to the CG, P)`` of a
        #: restoring matrix about a point P other than the CG (MuJoCo body frame); else None.
        self.point_restoring: tuple[np.ndarray, np.ndarray] | None = None
        if hull.is_surface_vessel and point.any():
            cols = (FLIP6 @ np.array(hull.restoring))[:, 2:5]
            moved = cols.copy()
            moved[3:] += np.cross(point, cols[:3].T).T  # m_CG = m_P + r_P x f
            self.point_restoring = (moved, point)
            self.restoring_mj = None
        #: False: Fossen's linear low-speed model (no C_RB, no C_A; Hull.coriolis)
        self.coriolis = hull.coriolis
        self.rigid_mass = float(hull.mass)
        self.rigid_inertia_mj = FLIP @ hull.inertia_tensor() @ FLIP
        #: ``(r, f)`` of each world-fixed point load: body position and world force (MuJoCo)
        self.loads = tuple(
            (FLIP @ np.array(x.position), FLIP @ np.array(x.force)) for x in hull.loads
        )

    def _add_point_restoring(self, rot: np.ndarray, pos: np.ndarray | None, g: np.ndarray) -> None:
        """``-G_P eta_P`` at the restoring point P, as a wrench at the CG, added to ``g``.

        ``eta_P`` is P's exact heave from its equilibrium height (``Z_P = Z + (R r_P)_z``,
        MuJoCo: ``-(z + R_2 . r_P - r_P,z)``) and the roll and pitch angles; the moment of the
        force about the CG is already in the columns (``_init_model_form``).
        """
        cols, p = self.point_restoring  # type: ignore[misc]
        z = 0.0 if pos is None else float(pos[2])
        heave = -(z + rot[2, 0] * p[0] + rot[2, 1] * p[1] + (rot[2, 2] - 1.0) * p[2])
        phi = math.atan2(rot[2, 1], rot[2, 2])
        theta = math.asin(min(1.0, max(-1.0, rot[2, 0])))
        g -= cols[:, 0] * heave + cols[:, 1] * phi + cols[:, 2] * theta

    def _add_low_speed_terms(
        self, rot: np.ndarray, v_r: np.ndarray, w_body: np.ndarray, g: np.ndarray
    ) -> None:
        """The linear low-speed model ``M nu_dot + D nu_r + G eta = tau`` (``Hull.coriolis``
        False), added to ``g``: MuJoCo's coordinates carry the rigid-body terms (its
        translational acceleration is ``R^T a = nu_dot_1 + w x v``, its bias ``w x I_g w``),
        so ``C_RB(nu) nu = [m w x v; w x I_g w]`` is added back, and ``M_A [w x v; 0]`` so that
        the added mass acts on ``nu_dot`` (the body derivative of the absolute ``nu``)."""
        v = v_r + _rot_t(rot, self.current_world_mj)
        c = np.cross(w_body, v)
        ma = self.m_added
        g += ma[:, 0] * c[0] + ma[:, 1] * c[1] + ma[:, 2] * c[2]
        g[:3] += self.rigid_mass * c
        g[3:] += np.cross(w_body, _matvec(self.rigid_inertia_mj, w_body))

    def _add_rotating_force(self, rot: np.ndarray, t: float, g: np.ndarray) -> None:
        """Add the rotating disturbance at time ``t``, in the body frame, to ``g`` (in place)."""
        f = self.disturbance.world_force_mj(t)  # type: ignore[union-attr]
        g[:3] += _rot_t(rot, f)

    def solve(
        self, data: mujoco.MjData, lock_assembly: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Generalized acceleration with added mass as inertia, and the matching applied force.

        The NumPy reference of the step (readable; used to linearize, and by :meth:`apply`):
        the compiled loop is its twin, bit for bit. Needs ``qfrc_actuator``, ``qfrc_passive``,
        ``qfrc_bias`` and ``xmat`` up to date (after ``mj_step1`` + ``mj_fwdActuation``, or
        ``mj_forward``). Returns ``(qacc, qfrc_applied)``. With ``lock_assembly`` the hinge
        acceleration is held at zero (the servo as a rigid lock: the assembly's inertia then
        moves with the hull).
        """
        rot = data.xmat[self.hull_id].reshape(3, 3)
        qvel = data.qvel
        v_r = _rot_t(rot, qvel[:3] - self.current_world_mj)
        g = self._wrench(
            rot, v_r, qvel[3:6].copy(), data.qpos[:3], self.external_wrench.copy(), data.act
        )
        if self.disturbance is not None:
            self._add_rotating_force(rot, float(data.time), g)
        f_mj = data.qfrc_actuator + data.qfrc_passive - data.qfrc_bias
        rhs = f_mj.copy()
        rhs[:3] = _rot_t(rot, f_mj[:3])
        rhs[:6] += g
        if lock_assembly:
            acc_body = np.zeros(self.nv)
            acc_body[:6] = self.m_locked_inv @ rhs[:6]
        else:
            acc_body = _matvec(self.m_total_inv, rhs)
        qfrc = np.zeros(self.nv)
        q = g - _matvec(self.m_added, acc_body[:6])
        qfrc[:3] = _rot(rot, q[:3])
        qfrc[3:6] = q[3:]
        qacc = acc_body.copy()
        qacc[:3] = _rot(rot, acc_body[:3])
        return qacc, qfrc

    def apply(self, data: mujoco.MjData) -> None:
        """Write this step's hydrodynamic generalized force into ``data.qfrc_applied`` (the
        NumPy reference, :meth:`solve`; the compiled loop does the same in machine code)."""
        data.qfrc_applied[:] = self.solve(data)[1]


def _add_force_at(g: np.ndarray, r: np.ndarray, fx: float, fy: float, fz: float) -> None:
    """Add the force ``(fx, fy, fz)`` at body point ``r`` and its moment ``r x f`` to ``g``."""
    g[0] += fx
    g[1] += fy
    g[2] += fz
    g[3] += r[1] * fz - r[2] * fy
    g[4] += r[2] * fx - r[0] * fz
    g[5] += r[0] * fy - r[1] * fx


def _without_roundoff(matrix: np.ndarray) -> np.ndarray:
    """``matrix`` with the entries of at most 1e-14 times its largest magnitude set to 0."""
    out = np.array(matrix, dtype=float)
    scale = float(np.abs(out).max()) if out.size else 0.0
    out[np.abs(out) <= 1e-14 * scale] = 0.0
    return out


def _matvec(matrix: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``matrix @ x`` with each row summed left to right from 0.0 (BLAS sums in its own order,
    which a compiled loop could not reproduce bit for bit)."""
    out = np.zeros(matrix.shape[0])
    for j in range(matrix.shape[1]):
        out += matrix[:, j] * x[j]
    return out


def _rot(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``rot @ v`` (3-vector) summed left to right."""
    return rot[:, 0] * v[0] + rot[:, 1] * v[1] + rot[:, 2] * v[2]


def _rot_t(rot: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``rot.T @ v`` (3-vector) summed left to right."""
    return rot[0] * v[0] + rot[1] * v[1] + rot[2] * v[2]
