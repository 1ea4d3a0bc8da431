"""Maritime Robotics' Otter USV (L = 2 m, 55 kg + 25 kg payload): Fossen's 6-DOF model.

The published model (Fossen 2021; Python Vehicle Simulator, ``vehicles/otter.py``) is written
about a reference point CO on the centre line (``rg`` the CG from CO)::

    M nu_dot + C(nu_r) nu_r + D nu_r + d_N |r| r + G eta = tau + tau_cf(nu_r) + g_0(eta)

with ``M = H^T M_RB,CG H + M_A``, ``C = H^T C_RB,CG H + C_A(nu_r)`` (``m2c``), the linear
damping ``D`` diagonal about CO, a quadratic yaw damping, the restoring ``G`` about CO (moved
there from the waterplane centroid CF), the strip-theory cross-flow drag ``tau_cf``
(``crossFlowDrag``, sway and yaw) and the payload's weight ``g_0`` as a world-fixed force at
its location. Here it is a :class:`~odyssey_sim.vehicles.spec.Hull` about the CG by the exact
transforms of :func:`~odyssey_sim.vehicles.spec.hull_about_reference_point`, with the
cross-flow strips (:class:`~odyssey_sim.vehicles.spec.CrossFlowStrips`) at CO's height and the
payload a :class:`~odyssey_sim.vehicles.spec.PointLoad`.

Two fixed stern propellers, thrust along ``x`` at ``y = -+0.395 m``, each at most
``k_pos n_max^2 = 119.7 N`` ahead and ``k_neg n_min^2 = 66.7 N`` astern: surge force and yaw
moment only. The Otter is underactuated in sway (nothing pushes it sideways); its controllers
hold ``X`` and ``psi`` (docs/vehicles.md).

Sources and tags (as in :mod:`odyssey_sim.vehicles.params`)
-----------------------------------------------------------
**[S]** numbers read from Fossen's Python Vehicle Simulator (MIT licence; numbers only, no
code), ``python_vehicle_simulator/vehicles/otter.py``, ``Otter.__init__`` (line numbers
below) and ``lib/gnc.py`` (``crossFlowDrag`` lines 204-232, ``Hoerner`` lines 180-200).
**[F]** formula on those (the source's, written out here). **[G]** a guess, with its reason.

Taken as published
------------------
* The inertia: the source builds ``Ig = m diag(R44, R55, R66)^2 - m S(r_g)^2 - m_p S(r_p)^2``
  (line 132; the hull's and the payload's parallel-axis terms about CO) and uses it as the
  inertia about the **CG** in ``M_RB,CG`` (line 146) and ``C_RB,CG`` (line 246), moving both to
  CO with ``H(r_g)``. The model's rigid body therefore has that ``Ig`` about its CG: so has
  this description (a full tensor, with the product ``I_xz``).
* The payload's weight is counted twice, as in the source: the displacement (and so the
  buoyancy, which balances the weight at the equilibrium) includes it (line 129), and ``g_0``
  adds it again (lines 259-263); the Otter settles lower and trimmed.
* ``crossFlowDrag`` uses ``rho = 1026`` (gnc.py line 212), the rest ``1025`` (line 72);
  its 21 strips of ``L/20`` run from ``-L/2`` to ``L/2`` (both ends included, as published).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from odyssey_sim.vehicles.spec import (
    CrossFlowStrips,
    Hull,
    IdealWrench,
    PointLoad,
    Thruster,
    VehicleSpec,
    from_reference_point,
    hull_about_reference_point,
    skew,
    transport,
)

#: Hoerner's 2-D cross-flow drag coefficient against ``B / 2T`` [S] gnc.py lines 189-196.
HOERNER_B_2T: tuple[float, ...] = (
    0.0109, 0.1766, 0.3530, 0.4519, 0.4728, 0.4929, 0.4933, 0.5585, 0.6464, 0.8336,
    0.9880, 1.3081, 1.6392, 1.8600, 2.3129, 2.6000, 3.0088, 3.4508, 3.7379, 4.0031,
)  # fmt: skip
HOERNER_CD: tuple[float, ...] = (
    1.9661, 1.9657, 1.8976, 1.7872, 1.5837, 1.2786, 1.2108, 1.0836, 0.9986, 0.8796,
    0.8284, 0.7599, 0.6914, 0.6571, 0.6307, 0.5962, 0.5868, 0.5859, 0.5599, 0.5593,
)  # fmt: skip


@dataclass(frozen=True)
class OtterParams:
    """The Otter's numbers (SI, Fossen body frame; positions from CO unless said)."""

    gravity: float = 9.81  # m/s^2 [S] line 71
    rho: float = 1025.0  # kg/m^3 [S] line 72
    propeller_time_constant: float = 0.1  # s [S] line 91, on the propeller speed
    length: float = 2.0  # m [S] line 92
    beam: float = 1.08  # m [S] line 93
    hull_mass: float = 55.0  # kg [S] line 105
    payload_mass: float = 25.0  # kg [S] line 106
    payload_position: tuple[float, float, float] = (0.05, 0.0, -0.35)  # m from CO [S] line 108
    hull_cg: tuple[float, float, float] = (0.2, 0.0, -0.2)  # m from CO, hull only [S] line 109
    roll_gyration: float = 0.4  # x B [S] line 115
    pitch_gyration: float = 0.25  # x L [S] line 116
    yaw_gyration: float = 0.25  # x L [S] line 117
    sway_time_constant: float = 1.0  # s [S] line 118
    yaw_time_constant: float = 1.0  # s [S] line 119
    max_speed: float = 6 * 0.5144  # m/s [S] line 120 (6 knots)
    pontoon_beam: float = 0.25  # m [S] line 123
    pontoon_y: float = 0.395  # m, centre line to a pontoon's waterline centroid [S] line 124
    pontoon_cw: float = 0.75  # [S] line 125
    pontoon_cb: float = 0.4  # [S] line 126
    #: bollard pull of both propellers forward / astern (kgf): k_pos n_max^2 = 24.4 g / 2 and
    #: k_neg n_min^2 = 13.6 g / 2 per propeller [S] lines 137-140
    bollard_forward_kgf: float = 24.4
    bollard_astern_kgf: float = 13.6
    #: thrust coefficients of one propeller, ahead / astern (N s^2 / rad^2, thrust k n |n|)
    #: [S] lines 137-138 (positive / negative bollard, 0.02216 / 2 and 0.01289 / 2)
    k_pos: float = 0.02216 / 2
    k_neg: float = 0.01289 / 2
    #: added mass as fractions of the hull mass / of Ig's diagonal [S] lines 150-155
    added_mass_fractions: tuple[float, ...] = (0.1, 1.5, 1.0, 0.2, 0.8, 1.7)
    zeta_heave: float = 0.3  # [S] line 199
    zeta_roll: float = 0.2  # [S] line 200
    zeta_pitch: float = 0.4  # [S] line 201
    yaw_quadratic_factor: float = 10.0  # x D_66 on |r| r [S] line 290
    lcf: float = -0.2  # m, the waterplane centroid CF from CO [S] line 187
    longitudinal_inertia_factor: float = 0.8  # I_L = 0.8 x 2 B L^3 / 12 [S] line 173
    cross_flow_rho: float = 1026.0  # kg/m^3 [S] gnc.py line 212
    cross_flow_strips: int = 20  # n: n + 1 strips of L/n [S] gnc.py lines 213-222
    #: the propellers' x from CO (m) [G] at the stern; the source's tau has no pitch moment
    #: and a surge force's yaw moment does not depend on x, so no response depends on it
    propeller_x: float = -1.0

    def replace(self, **changes: object) -> OtterParams:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    # ---- the published model, about CO ---------------------------------------------------------
    @property
    def mass(self) -> float:
        """``m + m_p`` (kg) [F] line 107."""
        return self.hull_mass + self.payload_mass

    def r_g(self) -> np.ndarray:
        """The composite CG from CO [F] line 110."""
        m, mp = self.hull_mass, self.payload_mass
        return (m * np.array(self.hull_cg) + mp * np.array(self.payload_position)) / (m + mp)

    def inertia_cg(self) -> np.ndarray:
        """The source's ``Ig`` [F] lines 131-132: the model's inertia about the CG (module)."""
        m, mp = self.hull_mass, self.payload_mass
        s_g, s_p = skew(self.r_g()), skew(self.payload_position)
        radii = np.array(
            [
                self.roll_gyration * self.beam,
                self.pitch_gyration * self.length,
                self.yaw_gyration * self.length,
            ]
        )
        return m * np.diag(radii**2) - m * s_g @ s_g - mp * s_p @ s_p

    @property
    def volume(self) -> float:
        """``nabla = (m + m_p) / rho`` [F] line 129."""
        return self.mass / self.rho

    @property
    def draft(self) -> float:
        """``T = nabla / (2 C_b B_pont L)`` [F] line 130."""
        return self.volume / (2 * self.pontoon_cb * self.pontoon_beam * self.length)

    def rigid_body_mass(self) -> np.ndarray:
        """``M_RB = H(r_g)^T diag(m I, Ig) H(r_g)`` about CO [F] lines 144-147."""
        m_cg = np.zeros((6, 6))
        m_cg[:3, :3] = self.mass * np.eye(3)
        m_cg[3:, 3:] = self.inertia_cg()
        h = transport(self.r_g())
        return h.T @ m_cg @ h

    def added_mass(self) -> np.ndarray:
        """``M_A`` about CO [F] lines 150-157."""
        ig = self.inertia_cg()
        base = np.array([self.hull_mass] * 3 + [ig[0, 0], ig[1, 1], ig[2, 2]])
        return np.diag(np.array(self.added_mass_fractions) * base)

    def restoring_cf(self) -> np.ndarray:
        """``G_CF = diag(0, 0, G33, G44, G55, 0)`` [F] lines 164-186."""
        cw, b, ll = self.pontoon_cw, self.pontoon_beam, self.length
        a_pont = cw * ll * b
        i_t = (
            2 * (1 / 12) * ll * b**3 * (6 * cw**3 / ((1 + cw) * (1 + 2 * cw)))
            + 2 * a_pont * self.pontoon_y**2
        )
        i_l = self.longitudinal_inertia_factor * 2 * (1 / 12) * b * ll**3
        nabla, t = self.volume, self.draft
        kb = (1 / 3) * (5 * t / 2 - 0.5 * nabla / (ll * b))
        kg = t - self.r_g()[2]
        gm_t = kb + i_t / nabla - kg
        gm_l = kb + i_l / nabla - kg
        rg = self.rho * self.gravity
        return np.diag([0.0, 0.0, rg * 2 * a_pont, rg * nabla * gm_t, rg * nabla * gm_l, 0.0])

    def restoring(self) -> np.ndarray:
        """``G = H(r_CF)^T G_CF H(r_CF)`` about CO, ``r_CF = (LCF, 0, 0)`` [F] lines 187-189."""
        h = transport((self.lcf, 0.0, 0.0))
        return h.T @ self.restoring_cf() @ h

    def damping(self) -> np.ndarray:
        """``D`` about CO (diagonal) [F] lines 192-204, ``M = M_RB + M_A`` about CO."""
        m = self.rigid_body_mass() + self.added_mass()
        g = self.restoring_cf()
        w3, w4, w5 = (math.sqrt(g[i, i] / m[i, i]) for i in (2, 3, 4))
        return np.diag(
            [
                self.bollard_forward_kgf * self.gravity / self.max_speed,
                m[1, 1] / self.sway_time_constant,
                2 * self.zeta_heave * w3 * m[2, 2],
                2 * self.zeta_roll * w4 * m[3, 3],
                2 * self.zeta_pitch * w5 * m[4, 4],
                m[5, 5] / self.yaw_time_constant,
            ]
        )

    def yaw_quadratic_damping(self) -> float:
        """``d_N = 10 D_66`` of ``-d_N |r| r`` [F] line 290 (a pure moment: the same about the
        CG)."""
        return self.yaw_quadratic_factor * float(self.damping()[5, 5])

    def cross_flow_cd(self) -> float:
        """Hoerner's 2-D coefficient at ``B_pont / 2T`` (linear interpolation, clamped at the
        table's ends, as ``np.interp``) [F] gnc.py line 198."""
        return float(np.interp(self.pontoon_beam / (2 * self.draft), HOERNER_B_2T, HOERNER_CD))

    def cross_flow_stations(self) -> tuple[np.ndarray, float]:
        """The strips' ``x`` from CO and their common coefficient ``1/2 rho T C_D dx``
        (N s^2/m^2) [F] gnc.py lines 215-227."""
        n = self.cross_flow_strips
        dx = self.length / n
        x = -self.length / 2 + dx * np.arange(n + 1)
        k = 0.5 * self.cross_flow_rho * self.draft * self.cross_flow_cd() * dx
        return x, k

    def n_max(self) -> float:
        """Largest propeller speed ahead, ``sqrt(24.4 g / 2 / k_pos)`` (rad/s) [F] line 139."""
        return math.sqrt(0.5 * self.bollard_forward_kgf * self.gravity / self.k_pos)

    def n_min(self) -> float:
        """Largest propeller speed astern, ``-sqrt(13.6 g / 2 / k_neg)`` (rad/s, < 0) [F]
        line 140."""
        return -math.sqrt(0.5 * self.bollard_astern_kgf * self.gravity / self.k_neg)

    def max_thrust(self) -> float:
        """Ahead limit of one propeller, ``k_pos n_max^2`` (N, 119.7) [F] lines 139, 272 (the
        thrust ``k_pos n |n|`` at the saturated ``n_max``, line 269): the forward bollard pull."""
        return self.k_pos * self.n_max() ** 2

    def max_thrust_astern(self) -> float:
        """Astern limit of one propeller, ``k_neg n_min^2`` (N, 66.7) [F] lines 140, 274 (the
        thrust ``k_neg n |n|`` at the saturated ``n_min``, line 269): the astern bollard pull."""
        return self.k_neg * self.n_min() ** 2

    @property
    def thrust_time_constant(self) -> float:
        """First-order force lag with the source's 63 % thrust time [F] (as the supply
        vessel's: ``-T_n ln(1 - sqrt(1 - e^-1))``)."""
        return -self.propeller_time_constant * math.log(1.0 - math.sqrt(1.0 - math.exp(-1.0)))


DEFAULT_OTTER_PARAMS = OtterParams()


def otter_hull(params: OtterParams = DEFAULT_OTTER_PARAMS) -> Hull:
    """The Otter's :class:`Hull` about the CG, from the model about CO."""
    r_g = params.r_g()
    x_co, k = params.cross_flow_stations()
    strips = CrossFlowStrips(
        stations=tuple(float(x) for x in x_co - r_g[0]),
        coefficients=(k,) * len(x_co),
        z=float(-r_g[2]),  # at CO's height, where the source's strip sum acts
    )
    payload = PointLoad(
        position=from_reference_point(params.payload_position, r_g),
        force=(0.0, 0.0, params.payload_mass * params.gravity),
    )
    return hull_about_reference_point(
        r_g=r_g,
        mass=params.mass,
        inertia=params.inertia_cg(),
        added_mass=params.added_mass(),
        linear_damping=params.damping(),
        restoring=params.restoring(),
        quadratic_damping=(0.0,) * 5 + (params.yaw_quadratic_damping(),),
        length=params.length,
        beam=params.beam,
        draft=params.draft,
        rho=params.rho,
        gravity=params.gravity,
        loads=(payload,),
        cross_flow=strips,
    )


def otter(params: OtterParams = DEFAULT_OTTER_PARAMS) -> VehicleSpec:
    """The Otter USV: two fixed propellers (``propeller_port``, ``propeller_starboard``) at CO's
    height, thrust along ``x``; held in ``X`` and ``psi`` (underactuated in sway)."""
    r_g = params.r_g()
    propellers = tuple(
        Thruster(
            name=name,
            position=from_reference_point((params.propeller_x, y, 0.0), r_g),
            direction=(1.0, 0.0, 0.0),
            max_thrust=params.max_thrust(),
            max_thrust_astern=params.max_thrust_astern(),
            time_constant=params.thrust_time_constant,
        )
        for name, y in (
            ("propeller_port", -params.pontoon_y),
            ("propeller_starboard", params.pontoon_y),
        )
    )
    limit = params.max_thrust()
    ideal = IdealWrench(
        point=from_reference_point((0.0, 0.0, 0.0), r_g),  # at CO, where the source's tau acts
        force_limit=2 * limit,  # [F] both propellers ahead
        moment_limit=2 * limit * params.pontoon_y,  # [F] the propellers as a couple
        time_constant=params.thrust_time_constant,
    )
    return VehicleSpec(
        name="otter",
        hull=otter_hull(params),
        fixed_thrusters=propellers,
        ideal_wrench=ideal,
        held_dofs=("X", "psi"),
        default_scenario="otter-hold",
        # its scenario's current is a steady load: the DP controller with integral action
        default_controller="dp-allocation",
        default_controller_options=(("integral", True),),
        description="Maritime Robotics' Otter USV, L = 2 m, 80 kg with payload: Fossen's 6-DOF "
        "model with strip-theory cross-flow drag, two fixed propellers (Python Vehicle "
        "Simulator data)",
        parameters=params,
    )


__all__ = ["DEFAULT_OTTER_PARAMS", "OtterParams", "otter", "otter_hull"]
