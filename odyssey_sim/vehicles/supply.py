"""Fossen's offshore supply vessel (L = 76.2 m, 6000 t): the linear low-speed DP model.

The published model (Fossen, Sagatun and Sorensen 1996; Fossen 2021 App. D) is 3-DOF
(surge, sway, yaw) and has no Coriolis terms::

    M nu_dot + D nu_r = tau,    eta_dot = R(psi) nu

given in Fossen's "bis" system (mass unit ``m``, length unit ``L``, time unit ``sqrt(L/g)``):
``M = m T^-1 M'' T^-1``, ``D = m sqrt(g/L) T^-1 D'' T^-1`` with ``T^-1 = diag(1, 1, L)``.
Here it is a :class:`~odyssey_sim.vehicles.spec.Hull` with ``coriolis=False`` (the plant then
integrates exactly that model, :mod:`odyssey_sim.plant.hydrodynamics`), held in
``X, Y, psi``.

Sources and tags (as in :mod:`odyssey_sim.vehicles.params`)
-----------------------------------------------------------
**[S]** numbers read from Fossen's Python Vehicle Simulator (MIT licence; numbers only, no
code), ``python_vehicle_simulator/vehicles/supply.py``: ``m``, ``L``, ``T_n``, ``n_max``
(``__init__``, lines 103-107), ``K`` and the configuration matrix ``T`` (lines 129-133),
``Mbis`` and ``Dbis`` (lines 140-146), ``g`` (line 80). **[F]** formula on those. **[G]** a
guess, with its reason.

What the 3-DOF source does not give
-----------------------------------
* The split of ``M`` into rigid body and added mass: only the sum enters the low-speed
  model, so the split changes no response in ``X, Y, psi``. MuJoCo's body gets ``m`` and a
  yaw radius of gyration ``0.25 L`` [G] (the usual ship value); the rest of ``M`` is ``M_A``.
* Heave, roll and pitch: the source freezes them (``nu_dot = [., ., 0, 0, 0, .]``). The
  MuJoCo body is 6-DOF, so they are given a waterplane restoring ``G`` from [G] hull
  proportions and are damped; the thrusters act in the CG's horizontal plane and no matrix
  couples them to ``X, Y, psi``, so they stay exactly at rest in the source's manoeuvres.
* The thrust lag: the source lags the propeller *speed* (``T_n = 1 s``), thrust ``K n|n|``;
  here a first-order *force* lag with the same 63 % time [F].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from odyssey_sim.vehicles.spec import Hull, IdealWrench, Thruster, VehicleSpec


@dataclass(frozen=True)
class SupplyParams:
    """The supply vessel's numbers (SI, Fossen body frame, origin at the model's point = CG)."""

    # ---- source (supply.py) ------------------------------------------------------------------
    mass: float = 6000.0e3  # kg [S] line 103
    length: float = 76.2  # m [S] line 104
    gravity: float = 9.81  # m/s^2 [S] line 80
    propeller_time_constant: float = 1.0  # s [S] line 105, on the propeller speed
    #: M'' (bis), rows/columns surge, sway, yaw [S] lines 140-142
    m_bis: tuple[tuple[float, ...], ...] = (
        (1.1274, 0.0, 0.0),
        (0.0, 1.8902, -0.0744),
        (0.0, -0.0744, 0.1278),
    )
    #: D'' (bis) [S] lines 144-146 (not symmetric: as published)
    d_bis: tuple[tuple[float, ...], ...] = (
        (0.0358, 0.0, 0.0),
        (0.0, 0.1183, -0.0124),
        (0.0, -0.0041, 0.0308),
    )
    #: thrust coefficients K (N/RPM^2) and RPM limits: bow tunnel 1-2, stern tunnel 3-4, main
    #: propellers 5 (starboard) and 6 (port) [S] lines 106-107, 129
    thrust_coefficients: tuple[float, ...] = (3.2, 3.2, 3.2, 3.2, 31.2, 31.2)
    rpm_limits: tuple[float, ...] = (250.0, 250.0, 250.0, 250.0, 160.0, 160.0)
    #: tunnel thrusters' x (m, sway force) and main propellers' y (m, from -y F_x = the
    #: configuration matrix's yaw row -8, +8) [S] lines 130-133
    tunnel_x: tuple[float, ...] = (30.0, 22.0, -22.0, -30.0)
    main_y: tuple[float, ...] = (8.0, -8.0)

    # ---- guesses for what the 3-DOF source does not give -------------------------------------
    rho: float = 1025.0  # kg/m^3 [S] sea water (Fossen's default)
    beam: float = 18.0  # m [G] L/B = 4.2, a supply vessel's proportions
    block_coefficient: float = 0.70  # [G] a full-bodied supply vessel
    waterplane_coefficient: float = 0.85  # [G]
    metacentric_height: float = 2.0  # m [G] GM_T of a loaded supply vessel (1-3 m)
    yaw_gyration: float = 0.25  # x L [G] (Fossen: R66 ~ 0.25 L)
    roll_gyration: float = 0.35  # x B [G] (Fossen: R44 ~ 0.35 B)
    pitch_gyration: float = 0.25  # x L [G]
    heave_added_mass: float = 1.0  # x m [G] a ship's low-frequency heave added mass
    roll_added_inertia: float = 0.25  # x I_xx [G]
    pitch_added_inertia: float = 1.0  # x I_yy [G]
    zeta_heave: float = 0.2  # [G] damping ratios of the passive modes (as CSAD)
    zeta_roll: float = 0.05  # [G]
    zeta_pitch: float = 0.2  # [G]

    def replace(self, **changes: object) -> SupplyParams:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    # ---- the published 3-DOF model ------------------------------------------------------------
    def mass_matrix_3dof(self) -> np.ndarray:
        """``M = m T^-1 M'' T^-1`` (surge, sway, yaw) [F] supply.py line 148."""
        t_inv = np.diag([1.0, 1.0, self.length])
        return self.mass * t_inv @ np.array(self.m_bis) @ t_inv

    def damping_matrix_3dof(self) -> np.ndarray:
        """``D = m sqrt(g/L) T^-1 D'' T^-1`` [F] supply.py line 150."""
        t_inv = np.diag([1.0, 1.0, self.length])
        return (
            self.mass * math.sqrt(self.gravity / self.length) * t_inv @ np.array(self.d_bis) @ t_inv
        )

    # ---- derived --------------------------------------------------------------------------------
    @property
    def draft(self) -> float:
        """``T = m / (rho C_B L B)`` (m) [F]."""
        return self.mass / (self.rho * self.block_coefficient * self.length * self.beam)

    def inertia(self) -> tuple[float, float, float]:
        """``(I_xx, I_yy, I_zz)`` from the radii of gyration [F] on [G]."""
        m = self.mass
        return (
            m * (self.roll_gyration * self.beam) ** 2,
            m * (self.pitch_gyration * self.length) ** 2,
            m * (self.yaw_gyration * self.length) ** 2,
        )

    def restoring_matrix(self) -> np.ndarray:
        """``G``: heave ``rho g A_wp``, roll ``rho g V GM_T``, pitch ``rho g V GM_L`` [F], with
        ``A_wp = C_wp L B`` and ``GM_L ~ BM_L = C_wp^2 L^3 B / (12 V)`` [F] on [G]."""
        volume = self.mass / self.rho
        a_wp = self.waterplane_coefficient * self.length * self.beam
        bm_l = self.waterplane_coefficient**2 * self.length**3 * self.beam / (12.0 * volume)
        rg = self.rho * self.gravity
        return np.diag(
            [0.0, 0.0, rg * a_wp, rg * volume * self.metacentric_height, rg * volume * bm_l, 0.0]
        )

    def mass_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(M_RB, M_A)`` 6x6: ``M_RB`` the rigid body, ``M_A = M - M_RB`` in surge, sway and
        yaw (the published total) and [G] fractions in heave, roll and pitch."""
        i_xx, i_yy, i_zz = self.inertia()
        m_rb = np.diag([self.mass] * 3 + [i_xx, i_yy, i_zz])
        m_a = np.zeros((6, 6))
        idx = [0, 1, 5]
        m_a[np.ix_(idx, idx)] = self.mass_matrix_3dof() - m_rb[np.ix_(idx, idx)]
        m_a[2, 2] = self.heave_added_mass * self.mass
        m_a[3, 3] = self.roll_added_inertia * i_xx
        m_a[4, 4] = self.pitch_added_inertia * i_yy
        return m_rb, m_a

    def linear_damping(self) -> np.ndarray:
        """``D`` 6x6: the published surge/sway/yaw block [S]/[F] and, for the passive modes,
        ``2 zeta sqrt(G_ii (M_RB + M_A)_ii)`` [F] on [G] ratios."""
        m_rb, m_a = self.mass_matrices()
        g = self.restoring_matrix()
        d = np.zeros((6, 6))
        idx = [0, 1, 5]
        d[np.ix_(idx, idx)] = self.damping_matrix_3dof()
        for i, zeta in ((2, self.zeta_heave), (3, self.zeta_roll), (4, self.zeta_pitch)):
            d[i, i] = 2.0 * zeta * math.sqrt(g[i, i] * (m_rb[i, i] + m_a[i, i]))
        return d

    def max_thrust(self) -> tuple[float, ...]:
        """``K n_max^2`` per thruster (N) [F] (200 kN tunnel, 799 kN main)."""
        return tuple(
            k * n * n for k, n in zip(self.thrust_coefficients, self.rpm_limits, strict=True)
        )

    @property
    def thrust_time_constant(self) -> float:
        """The first-order force lag with the source's 63 % time [F]: speed ``n(t) = n_c (1 -
        e^(-t/T_n))`` gives thrust ``(1 - e^(-t/T_n))^2``, 63 % at ``-T_n ln(1 - sqrt(1 -
        e^-1))`` = 1.58 s."""
        return -self.propeller_time_constant * math.log(1.0 - math.sqrt(1.0 - math.exp(-1.0)))


DEFAULT_SUPPLY_PARAMS = SupplyParams()


def supply_hull(params: SupplyParams = DEFAULT_SUPPLY_PARAMS) -> Hull:
    """The supply vessel's :class:`Hull`: the linear low-speed model (``coriolis=False``)."""
    m_rb, m_a = params.mass_matrices()
    return Hull(
        mass=params.mass,
        inertia=params.inertia(),
        added_mass=m_a,
        linear_damping=params.linear_damping(),
        quadratic_damping=(0.0,) * 6,
        buoyancy=params.mass * params.gravity,
        center_of_buoyancy=(0.0, 0.0, 0.0),
        length=params.length,
        rho=params.rho,
        gravity=params.gravity,
        restoring=params.restoring_matrix(),
        beam=params.beam,
        draft=params.draft,
        coriolis=False,
    )


def supply(params: SupplyParams = DEFAULT_SUPPLY_PARAMS) -> VehicleSpec:
    """Fossen's supply vessel: four tunnel thrusters (sway) and two main propellers (surge),
    all fixed, at the CG's height (the source's 3-DOF ``tau`` has no roll or pitch moment)."""
    limits = params.max_thrust()
    lag = params.thrust_time_constant
    tunnels = tuple(
        Thruster(
            name=f"tunnel{k + 1}",
            position=(x, 0.0, 0.0),
            direction=(0.0, 1.0, 0.0),
            max_thrust=limits[k],
            time_constant=lag,
        )
        for k, x in enumerate(params.tunnel_x)
    )
    mains = tuple(
        Thruster(
            name=f"main{k + 5}",
            position=(0.0, y, 0.0),
            direction=(1.0, 0.0, 0.0),
            max_thrust=limits[4 + k],
            time_constant=lag,
        )
        for k, y in enumerate(params.main_y)
    )
    surge = limits[4] + limits[5]
    ideal = IdealWrench(
        point=(0.0, 0.0, 0.0),
        force_limit=surge,  # [F] both main propellers
        moment_limit=sum(lim * abs(x) for lim, x in zip(limits, params.tunnel_x, strict=False)),
        time_constant=lag,
    )
    return VehicleSpec(
        name="supply",
        hull=supply_hull(params),
        fixed_thrusters=tunnels + mains,
        ideal_wrench=ideal,
        held_dofs=("X", "Y", "psi"),
        default_scenario="ship-dp",
        # its scenario's current is a steady load: the DP controller with integral action
        default_controller="dp-allocation",
        default_controller_options=(("integral", True),),
        description="Fossen's offshore supply vessel, L = 76.2 m, 6000 t: linear low-speed DP "
        "model, four tunnel thrusters and two main propellers (Python Vehicle Simulator data)",
        parameters=params,
    )


__all__ = [
    "DEFAULT_SUPPLY_PARAMS",
    "SupplyParams",
    "supply",
    "supply_hull",
]
