"""Fossen's semi-submersible (27 000 t, pontoons 84.6 m): a 6-DOF linear low-speed DP model
published about a reference point CO that is not the CG.

The source model (Fossen 2021; Python Vehicle Simulator ``semisub.py``)::

    (M_RB + M_A) nu_dot + D nu_r + G eta = tau,    eta_dot = J(eta) nu

has no Coriolis terms, and every matrix is about CO, 19.6 m below the CG (``M_RB``'s coupling
block ``-m S(r_g)`` gives ``r_g = (-0.52, 0, -19.63)`` m). The description moves it to the CG
exactly (:func:`~odyssey_sim.vehicles.spec.hull_about_reference_point`): ``M_A`` and ``D`` by
``H(-r_g)^T X H(-r_g)``, the inertia ``I_g = I_o + m S(r_g)^2`` (products of inertia come
out of it), and ``G`` is applied at CO with CO's exact heave (``Hull.restoring_point``).
Thruster positions are given from CO and measured from the CG here.

Sources and tags (as in :mod:`odyssey_sim.vehicles.params`)
-----------------------------------------------------------
**[S]** numbers read from Fossen's Python Vehicle Simulator (MIT licence; numbers only, no
code), ``python_vehicle_simulator/vehicles/semisub.py``, ``__init__``: ``L`` and ``T_n``
(lines 100-101), ``n_max`` (102-104), ``MRB`` (120-130), ``MA`` (132-142), ``D`` (144-154),
``G`` (156), ``K`` and ``T`` (163-171). **[F]** formula on those; **[G]** guess with reason.
The source's thrusters act at CO (its 3-DOF ``tau`` has no roll or pitch moment about CO),
so their height is CO's [S].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from odyssey_sim.vehicles.spec import (
    Hull,
    IdealWrench,
    Thruster,
    VehicleSpec,
    from_reference_point,
    hull_about_reference_point,
    rigid_body_about_cg,
)

Rows = tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class SemisubParams:
    """The semi-submersible's numbers about CO (SI, Fossen body frame)."""

    length: float = 84.6  # m [S] line 100 (pontoon length)
    propeller_time_constant: float = 1.0  # s [S] line 101, on the propeller speed
    scale_mass: float = 1.0e10  # [S] the factor of MRB and MA (lines 120, 132)
    scale_damping: float = 1.0e9  # [S] the factor of D (line 144)
    #: MRB / 1e10 about CO [S] lines 122-127
    m_rb: Rows = (
        (0.0027, 0, 0, 0, -0.0530, 0),
        (0, 0.0027, 0, 0.0530, 0, -0.0014),
        (0, 0, 0.0027, 0, 0.0014, 0),
        (0, 0.0530, 0, 3.4775, 0, -0.0265),
        (-0.0530, 0, 0.0014, 0, 3.8150, 0),
        (0, -0.0014, 0, -0.0265, 0, 3.7192),
    )
    #: MA / 1e10 about CO [S] lines 134-139
    m_a: Rows = (
        (0.0017, 0, 0, 0, -0.0255, 0),
        (0, 0.0042, 0, 0.0365, 0, 0),
        (0, 0, 0.0021, 0, 0, 0),
        (0, 0.0365, 0, 1.3416, 0, 0),
        (-0.0255, 0, 0, 0, 2.2267, 0),
        (0, 0, 0, 0, 0, 3.2049),
    )
    #: D / 1e9 about CO [S] lines 146-151
    d: Rows = (
        (0.0004, 0, 0, 0, -0.0085, 0),
        (0, 0.0003, 0, 0.0067, 0, -0.0002),
        (0, 0, 0.0034, 0, 0.0017, 0),
        (0, 0.0067, 0, 4.8841, 0, -0.0034),
        (-0.0085, 0, 0.0017, 0, 7.1383, 0),
        (0, -0.0002, 0, -0.0034, 0, 0.8656),
    )
    #: diag(G) / 1e10 about CO [S] line 156
    g_diag: tuple[float, ...] = (0.0, 0.0, 0.0006, 1.4296, 2.6212, 0.0)
    #: K (N/RPM^2) and RPM limits: bow tunnel 1-2, aft tunnel 3-4, main 5 (starboard pontoon)
    #: and 6 (port) [S] lines 102-104, 163
    thrust_coefficients: tuple[float, ...] = (3.5, 3.5, 25.0, 25.0, 25.0, 25.0)
    rpm_limits: tuple[float, ...] = (160.0, 160.0, 160.0, 160.0, 250.0, 250.0)
    #: tunnel thrusters' x (m) and the main propellers' y = +-L/2 (from -y F_x = the yaw row's
    #: -L/2, +L/2), all from CO [S] lines 165-170
    tunnel_x: tuple[float, ...] = (30.0, 20.0, -20.0, -30.0)
    gravity: float = 9.81  # m/s^2 [S] (Fossen's g)
    rho: float = 1025.0  # kg/m^3 [S] sea water
    # visuals only [G]: the overall beam is the pontoons' spacing L (the main propellers at
    # +-L/2) plus a pontoon width 12 m (the source's docstring, B_p); the box is drawn from the
    # body origin (the CG) down to CO, 19.6 m.
    pontoon_width: float = 12.0  # m [S] docstring line 6

    def replace(self, **changes: object) -> SemisubParams:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def rigid_body_mass(self) -> np.ndarray:
        """``M_RB`` about CO (6x6, kg, kg m, kg m^2) [S]."""
        return self.scale_mass * np.array(self.m_rb, dtype=float)

    def added_mass(self) -> np.ndarray:
        """``M_A`` about CO [S]."""
        return self.scale_mass * np.array(self.m_a, dtype=float)

    def damping(self) -> np.ndarray:
        """``D`` about CO [S]."""
        return self.scale_damping * np.array(self.d, dtype=float)

    def restoring(self) -> np.ndarray:
        """``G`` about CO [S]."""
        return self.scale_mass * np.diag(self.g_diag)

    def r_g(self) -> np.ndarray:
        """The CG from CO (m) [F] from ``M_RB``'s coupling block ``-m S(r_g)``."""
        return rigid_body_about_cg(self.rigid_body_mass())[1]

    def max_thrust(self) -> tuple[float, ...]:
        """``K n_max^2`` per thruster (N) [F]."""
        return tuple(
            k * n * n for k, n in zip(self.thrust_coefficients, self.rpm_limits, strict=True)
        )

    @property
    def thrust_time_constant(self) -> float:
        """First-order force lag with the source's 63 % thrust time [F] (as the supply
        vessel's: ``-T_n ln(1 - sqrt(1 - e^-1))``)."""
        return -self.propeller_time_constant * math.log(1.0 - math.sqrt(1.0 - math.exp(-1.0)))


DEFAULT_SEMISUB_PARAMS = SemisubParams()


def semisub_hull(params: SemisubParams = DEFAULT_SEMISUB_PARAMS) -> Hull:
    """The semi-submersible's :class:`Hull` about the CG, from the matrices about CO."""
    r_g = params.r_g()
    return hull_about_reference_point(
        r_g=r_g,
        rigid_body_mass=params.rigid_body_mass(),
        added_mass=params.added_mass(),
        linear_damping=params.damping(),
        restoring=params.restoring(),
        length=params.length,
        beam=params.length + params.pontoon_width,
        draft=float(-r_g[2]),
        rho=params.rho,
        gravity=params.gravity,
        coriolis=False,
    )


def semisub(params: SemisubParams = DEFAULT_SEMISUB_PARAMS) -> VehicleSpec:
    """Fossen's semi-submersible: four tunnel thrusters (sway) and two main propellers (surge),
    fixed, at CO's height."""
    r_g = params.r_g()
    limits = params.max_thrust()
    lag = params.thrust_time_constant
    tunnels = tuple(
        Thruster(
            name=f"tunnel{k + 1}",
            position=from_reference_point((x, 0.0, 0.0), r_g),
            direction=(0.0, 1.0, 0.0),
            max_thrust=limits[k],
            time_constant=lag,
        )
        for k, x in enumerate(params.tunnel_x)
    )
    half = params.length / 2
    mains = tuple(
        Thruster(
            name=f"main{k + 5}",
            position=from_reference_point((0.0, y, 0.0), r_g),
            direction=(1.0, 0.0, 0.0),
            max_thrust=limits[4 + k],
            time_constant=lag,
        )
        for k, y in enumerate((half, -half))
    )
    ideal = IdealWrench(
        point=from_reference_point((0.0, 0.0, 0.0), r_g),  # at CO, where the source's tau acts
        force_limit=limits[4] + limits[5],  # [F] both main propellers
        moment_limit=(limits[4] + limits[5]) * half,  # [F] the mains as a couple
        time_constant=lag,
    )
    return VehicleSpec(
        name="semisub",
        hull=semisub_hull(params),
        fixed_thrusters=tunnels + mains,
        ideal_wrench=ideal,
        held_dofs=("X", "Y", "psi"),
        default_scenario="ship-dp",
        # its scenario's current is a steady load: the DP controller with integral action
        default_controller="dp-allocation",
        default_controller_options=(("integral", True),),
        description="Fossen's semi-submersible, 27 000 t: 6-DOF linear low-speed DP model about "
        "a point 19.6 m below the CG, tunnel thrusters and pontoon propellers (Python Vehicle "
        "Simulator data)",
        parameters=params,
    )


__all__ = ["DEFAULT_SEMISUB_PARAMS", "SemisubParams", "semisub", "semisub_hull"]
