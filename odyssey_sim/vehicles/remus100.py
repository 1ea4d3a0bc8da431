"""Fossen's REMUS 100 AUV (L = 1.6 m, diameter 0.19 m, 31.0 kg): rudder, stern planes and one
propeller.

The published model (Fossen 2021 Section 8.4.2; Python Vehicle Simulator,
``vehicles/remus100.py``) is written about the hull's centre CO (``r_bg`` the CG from CO, the
CB at CO)::

    M nu_dot + C(nu_r) nu_r + D(U_r) nu_r + g(eta) = tau + tau_liftdrag + tau_crossflow

with ``M = H^T M_RB,CG H + M_A`` (a spheroid and Lamb's k-factors), ``C = m2c(M_RB, nu_r) +
m2c(M_A, nu_r)`` with eight entries of ``C_A`` set to zero, the diagonal damping ``D`` whose
surge and sway entries are scaled by ``exp(-3 U_r)``, the hull's lift and drag with the angle
of attack (``forceLiftDrag``), the strip-theory cross-flow drag (``crossFlowDrag``), and
``tau`` from the rudder, the stern planes and the propeller (thrust and roll torque from the
shaft speed and the advance ratio). Here it is a :class:`~odyssey_sim.vehicles.spec.Hull`
about the CG by the exact transforms of
:func:`~odyssey_sim.vehicles.spec.hull_about_reference_point`, its flow point at CO (where
the source evaluates every flow-dependent term), with ``speed_damping`` (the ``exp(-3 U)``
part), ``lift_drag``, ``munk_mask`` and ``cross_flow`` at CO's height, two
:class:`~odyssey_sim.vehicles.spec.ControlFin` s and a
:class:`~odyssey_sim.vehicles.spec.Propeller`.

REMUS 100 cannot hover: its one propeller pushes along its axis and its fins make no force at
zero speed. It is a transit vehicle (docs/vehicles.md).

Sources and tags (as in :mod:`odyssey_sim.vehicles.params`)
-----------------------------------------------------------
**[S]** numbers read from Fossen's Python Vehicle Simulator (MIT licence; numbers only, no
code), ``python_vehicle_simulator/vehicles/remus100.py`` (``remus100.__init__`` and
``dynamics``, line numbers below) and ``lib/gnc.py`` (``forceLiftDrag`` lines 236-338,
``crossFlowDrag`` lines 204-232, ``Hoerner`` lines 180-200). **[F]** formula on those (the
source's, written out here). **[G]** a guess, with its reason.

Taken as published
------------------
* ``C_RB`` of the source is ``m2c(M_RB, nu_r)`` (line 322): in a current that is not the
  rigid body's ``C_RB(nu)``; the plant uses the rigid body's (MuJoCo's), so the two agree in
  still water only.
* The propeller's advance speed is ``0.944 U`` with ``U`` the speed over ground (line 288);
  here ``U`` is the speed through the water (the same in still water).
* The fins see the hull's flow at CO, not their own local velocity (lines 359-370).
* The propeller torque's roll moment is ``K_prop / 10`` ("scaled down by a factor of 10 to
  match exp. results", line 377): ``torque_factor = 0.1``.
* The fin and propeller limits clip the commands; the source clips the lagged state (the
  same for commands inside the limits).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from odyssey_sim.vehicles.otter import HOERNER_B_2T, HOERNER_CD
from odyssey_sim.vehicles.spec import (
    ControlFin,
    CrossFlowStrips,
    Hull,
    HullLiftDrag,
    Propeller,
    VehicleSpec,
    from_reference_point,
    hull_about_reference_point,
    transport,
)

#: Fossen's eight zeroed entries of ``C_A`` (row, column) [S] lines 327-334: the surge-pitch,
#: heave-pitch, surge-yaw and sway-yaw pairs ("can destabilize the model if quadratic
#: rotational damping is missing")
MUNK_ZEROED: tuple[tuple[int, int], ...] = (
    (4, 0), (0, 4), (4, 2), (2, 4), (5, 0), (0, 5), (5, 1), (1, 5),
)  # fmt: skip


@dataclass(frozen=True)
class Remus100Params:
    """REMUS 100's numbers (SI, Fossen body frame; positions from CO unless said)."""

    rho: float = 1026.0  # kg/m^3 [S] line 83 (also gnc.py forceLiftDrag, crossFlowDrag)
    gravity: float = 9.81  # m/s^2 [S] line 84
    length: float = 1.6  # m [S] line 110
    diameter: float = 0.19  # m [S] line 111
    max_rudder: float = math.radians(15)  # rad [S] line 125
    max_stern_plane: float = math.radians(15)  # rad [S] line 126
    max_rpm: float = 1525.0  # [S] line 127
    fin_time_constant: float = 0.1  # s [S] line 128
    propeller_time_constant: float = 1.0  # s [S] line 129
    area_fraction: float = 0.7  # S = 0.7 L diam [S] line 138
    cg: tuple[float, float, float] = (0.0, 0.0, 0.02)  # m, the CG from CO [S] line 141
    cb: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, the CB from CO [S] line 142
    hull_drag_coefficient: float = 0.42  # Cd on pi b^2 [S] line 147 (Allen et al. 2000)
    roll_added_inertia: float = 0.3  # r44 of A44 = r44 I_x [S] line 164
    fin_area: float = 0.00665  # m^2, one fin [S] line 190
    rudder_lift_slope: float = 0.5  # C_L_delta_r (1/rad) [S] line 193
    stern_plane_lift_slope: float = 0.7  # C_L_delta_s (1/rad) [S] line 198
    surge_time_constant: float = 20.0  # s [S] line 203
    sway_time_constant: float = 20.0  # s [S] line 204 (heave: the same, line 205)
    zeta_roll: float = 0.3  # [S] line 206
    zeta_pitch: float = 0.8  # [S] line 207
    yaw_time_constant: float = 1.0  # s [S] line 208
    speed_decay: float = 3.0  # s/m of exp(-3 U_r) [S] lines 349-350
    oswald: float = 0.7  # Oswald efficiency [S] gnc.py forceLiftDrag
    propeller_diameter: float = 0.14  # m [S] line 285
    thrust_deduction: float = 0.1  # [S] line 286
    wake_fraction: float = 1.0 - 0.944  # V_a = 0.944 U [S] line 288
    advance_ratio_max: float = 0.6632  # J at 2.5 m/s and 1525 rpm [S] line 291
    kt_0: float = 0.4566  # [S] line 296
    kq_0: float = 0.0700  # [S] line 297
    kt_max: float = 0.1798  # K_T at J_max [S] line 299
    kq_max: float = 0.0312  # K_Q at J_max [S] line 300
    torque_factor: float = 0.1  # K_prop / 10 [S] line 377
    cross_flow_strips: int = 20  # n: n + 1 strips of L/n [S] gnc.py lines 213-222
    #: the propeller's x from CO (m) [G] at the tail; its thrust acts along the axis through
    #: CO, so no response depends on it
    propeller_x: float = -0.8
    cruise_rpm: float = 1525.0  # [S] line 414, the step input's (2.5 m/s, lines 9-10)

    def replace(self, **changes: object) -> Remus100Params:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    # ---- the published model, about CO ----------------------------------------------------------
    @property
    def semi_axes(self) -> tuple[float, float]:
        """``(a, b) = (L / 2, diam / 2)`` [F] lines 139-140."""
        return self.length / 2, self.diameter / 2

    @property
    def area(self) -> float:
        """``S = 0.7 L diam`` (m^2) [F] line 138."""
        return self.area_fraction * self.length * self.diameter

    @property
    def mass(self) -> float:
        """The spheroid's ``m = 4/3 pi rho a b^2`` (kg) [F] line 151."""
        a, b = self.semi_axes
        return 4 / 3 * math.pi * self.rho * a * b**2

    def inertia_cg(self) -> np.ndarray:
        """``(I_x, I_y, I_z) = (2/5 m b^2, 1/5 m (a^2 + b^2), I_y)`` about the CG [F] lines
        152-154."""
        a, b = self.semi_axes
        m = self.mass
        i_y = 1 / 5 * m * (a**2 + b**2)
        return np.array([2 / 5 * m * b**2, i_y, i_y])

    def rigid_body_mass(self) -> np.ndarray:
        """``M_RB = H(r_bg)^T diag(m, m, m, I_x, I_y, I_z) H(r_bg)`` about CO [F] lines
        155-157."""
        h = transport(self.cg)
        return h.T @ np.diag([self.mass] * 3 + list(self.inertia_cg())) @ h

    def lamb_factors(self) -> tuple[float, float, float]:
        """Lamb's ``(k1, k2, k')`` of the prolate spheroid [F] lines 168-175."""
        a, b = self.semi_axes
        e = math.sqrt(1 - (b / a) ** 2)
        log = math.log((1 + e) / (1 - e))
        alpha_0 = (2 * (1 - e**2) / e**3) * (0.5 * log - e)
        beta_0 = 1 / e**2 - (1 - e**2) / (2 * e**3) * log
        k1 = alpha_0 / (2 - alpha_0)
        k2 = beta_0 / (2 - beta_0)
        k_prime = (
            e**4 * (beta_0 - alpha_0) / ((2 - e**2) * (2 * e**2 - (2 - e**2) * (beta_0 - alpha_0)))
        )
        return k1, k2, k_prime

    def added_mass(self) -> np.ndarray:
        """``M_A = diag(m k1, m k2, m k2, r44 I_x, k' I_y, k' I_y)`` about CO [F] lines
        164-178."""
        k1, k2, kp = self.lamb_factors()
        m = self.mass
        i_x, i_y, _ = self.inertia_cg()
        return np.diag([m * k1, m * k2, m * k2, self.roll_added_inertia * i_x, kp * i_y, kp * i_y])

    def damping_diagonal(self) -> np.ndarray:
        """The diagonal of ``D`` about CO before the speed scaling [F] lines 185-188, 339-346:
        ``M_ii / T_i`` in surge, sway, heave and yaw, ``2 zeta_i w_i M_ii`` in roll and pitch
        with ``w_i = sqrt(W (z_g - z_b) / M_ii)``, ``M = M_RB + M_A`` about CO."""
        m = self.rigid_body_mass() + self.added_mass()
        w = self.mass * self.gravity
        bg = self.cg[2] - self.cb[2]
        w_roll = math.sqrt(w * bg / m[3, 3])
        w_pitch = math.sqrt(w * bg / m[4, 4])
        return np.array(
            [
                m[0, 0] / self.surge_time_constant,
                m[1, 1] / self.sway_time_constant,
                m[2, 2] / self.sway_time_constant,
                m[3, 3] * 2 * self.zeta_roll * w_roll,
                m[4, 4] * 2 * self.zeta_pitch * w_pitch,
                m[5, 5] / self.yaw_time_constant,
            ]
        )

    def linear_damping(self) -> np.ndarray:
        """The part of ``D`` (about CO) not scaled by the speed: heave, roll, pitch, yaw."""
        d = self.damping_diagonal()
        d[:2] = 0.0
        return np.diag(d)

    def speed_damping(self) -> np.ndarray:
        """The part of ``D`` (about CO) scaled by ``exp(-3 U_r)``: surge and sway [F] lines
        349-350."""
        d = self.damping_diagonal()
        d[2:] = 0.0
        return np.diag(d)

    def parasitic_drag(self) -> float:
        """``C_D0 = Cd pi b^2 / S`` [F] line 148."""
        b = self.semi_axes[1]
        return self.hull_drag_coefficient * math.pi * b**2 / self.area

    def munk_mask(self) -> np.ndarray:
        """Ones with the eight zeroed entries of ``C_A`` [F] lines 327-334."""
        mask = np.ones((6, 6))
        for i, j in MUNK_ZEROED:
            mask[i, j] = 0.0
        return mask

    def cross_flow_cd(self) -> float:
        """Hoerner's 2-D coefficient at ``B / 2T = diam / (2 diam)`` [F] line 353, gnc.py
        line 198."""
        return float(np.interp(self.diameter / (2 * self.diameter), HOERNER_B_2T, HOERNER_CD))

    def cross_flow_stations(self) -> tuple[np.ndarray, float]:
        """The strips' ``x`` from CO and their common ``1/2 rho T C_D dx`` with ``T = diam``
        [F] gnc.py lines 215-227."""
        n = self.cross_flow_strips
        dx = self.length / n
        x = -self.length / 2 + dx * np.arange(n + 1)
        return x, 0.5 * self.rho * self.diameter * self.cross_flow_cd() * dx

    def thrust_slope(self) -> float:
        """``dK_T/dJ = (K_T,max - K_T0) / J_max`` [F] lines 304-305."""
        return (self.kt_max - self.kt_0) / self.advance_ratio_max

    def torque_slope(self) -> float:
        """``dK_Q/dJ = (K_Q,max - K_Q0) / J_max`` [F] lines 304-305."""
        return (self.kq_max - self.kq_0) / self.advance_ratio_max


DEFAULT_REMUS100_PARAMS = Remus100Params()


def remus100_hull(params: Remus100Params = DEFAULT_REMUS100_PARAMS) -> Hull:
    """REMUS 100's :class:`Hull` about the CG, from the model about CO (flow point CO)."""
    r_g = np.array(params.cg)
    x_co, k = params.cross_flow_stations()
    strips = CrossFlowStrips(
        stations=tuple(float(x) for x in x_co - r_g[0]),
        coefficients=(k,) * len(x_co),
        z=float(-r_g[2]),  # at CO's height, where the source's strip sum acts
    )
    return hull_about_reference_point(
        r_g=r_g,
        rigid_body_mass=params.rigid_body_mass(),
        added_mass=params.added_mass(),
        linear_damping=params.linear_damping(),
        speed_damping=params.speed_damping(),
        speed_damping_decay=params.speed_decay,
        center_of_buoyancy=params.cb,
        lift_drag=HullLiftDrag.wing(
            span=params.diameter,  # [S] line 352: b = diam
            area=params.area,
            drag_coefficient=params.parasitic_drag(),
            oswald=params.oswald,
        ),
        munk_mask=params.munk_mask(),
        cross_flow=strips,
        length=params.length,
        diameter=params.diameter,
        rho=params.rho,
        gravity=params.gravity,
    )


def remus100(params: Remus100Params = DEFAULT_REMUS100_PARAMS) -> VehicleSpec:
    """REMUS 100: ``rudder`` and ``stern_plane`` (angles, rad) and ``propeller`` (rpm) at the
    tail, on CO's axis; holds depth ``Z`` and heading ``psi`` in transit."""
    r_g = params.cg
    a = params.semi_axes[0]
    tail = from_reference_point((-a, 0.0, 0.0), r_g)  # x_r = x_s = -a [S] lines 195, 200
    fin_area = 2 * params.fin_area  # A_r = A_s = 2 S_fin [S] lines 194, 199
    rudder = ControlFin(
        name="rudder",
        position=tail,
        lift_axis=(0.0, -1.0, 0.0),  # Y_r = -1/2 rho U^2 A_r C_L delta_r [S] line 367
        area=fin_area,
        lift_slope=params.rudder_lift_slope,
        max_angle=params.max_rudder,
        time_constant=params.fin_time_constant,
        drag_coefficient=params.rudder_lift_slope,  # X_r on C_L delta_r^2 [S] line 363
    )
    stern_plane = ControlFin(
        name="stern_plane",
        position=tail,
        lift_axis=(0.0, 0.0, -1.0),  # Z_s = -1/2 rho U^2 A_s C_L delta_s [S] line 370
        area=fin_area,
        lift_slope=params.stern_plane_lift_slope,
        max_angle=params.max_stern_plane,
        time_constant=params.fin_time_constant,
        drag_coefficient=params.stern_plane_lift_slope,  # X_s [S] line 364
    )
    propeller = Propeller(
        name="propeller",
        position=from_reference_point((params.propeller_x, 0.0, 0.0), r_g),
        direction=(1.0, 0.0, 0.0),
        diameter=params.propeller_diameter,
        thrust_coefficient=params.kt_0,
        thrust_slope=params.thrust_slope(),
        torque_coefficient=params.kq_0,
        torque_slope=params.torque_slope(),
        max_rpm=params.max_rpm,
        time_constant=params.propeller_time_constant,
        wake_fraction=params.wake_fraction,
        thrust_deduction=params.thrust_deduction,
        torque_factor=params.torque_factor,
    )
    return VehicleSpec(
        name="remus100",
        hull=remus100_hull(params),
        control_fins=(rudder, stern_plane),
        propellers=(propeller,),
        held_dofs=("Z", "psi"),
        default_scenario="transit",
        # it cannot hover: its own controller holds depth and heading in transit
        default_controller="transit-lqr",
        description="REMUS 100 AUV, L = 1.6 m, 31 kg: Fossen's 6-DOF model with lift and "
        "drag, cross-flow drag, rudder, stern planes and one propeller (Python Vehicle "
        "Simulator data); a transit vehicle, it cannot hover",
        parameters=params,
    )


__all__ = ["DEFAULT_REMUS100_PARAMS", "MUNK_ZEROED", "Remus100Params", "remus100", "remus100_hull"]
