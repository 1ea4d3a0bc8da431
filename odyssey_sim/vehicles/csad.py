"""C/S Arctic Drillship (CSAD): NTNU's 1:90 lab model with six azimuth thrusters.

A surface dynamic-positioning (DP) vessel, held in the horizontal plane (surge, sway, yaw:
``held_dofs = ("X", "Y", "psi")``). Its MuJoCo body is 6-DOF: heave, roll and pitch are held
by the linear hydrostatic restoring matrix ``G`` about the floating equilibrium
(:class:`~odyssey_sim.vehicles.spec.Hull`, "Surface vessels"), so they are passive, stable
and lightly damped, as on the real model in the basin.

Sources and tags (as in :mod:`odyssey_sim.vehicles.params`)
-----------------------------------------------------------
**[S]** numbers read from NTNU's MCSimPython toolbox data (GPL-3.0: numbers only, no code),
public copy ``github.com/janerikhy/Wave-Model``:

* ``src/MCSimPython/vessel_data/CSAD/vesselABC_json.json`` (commit d5fffea): the model-scale
  rigid-body matrix ``MRB``, added mass ``MA`` and restoring matrix ``G``;
* ``src/MCSimPython/vessel_data/CSAD/thruster_data.py`` (commit 80614a7): thruster positions
  ``lx``, ``ly``, thrust limit, azimuth rate limit, propeller acceleration limit and the thrust
  coefficients ``K``.

Which added mass: the file's ``MA`` is the **infinite-frequency** ``A(inf)`` that goes with
its fluid-memory state-space fit (``Ar``, ``Br``, ``Cr``, Cummins' equation). It is the only
model-scale added mass in the stored data, so it is used as the constant ``M_A``; the fluid
memory is not modelled, so at the low frequencies of DP the inertia is somewhat
under-estimated (for a ship the zero-frequency surge and sway added mass is larger than
``A(inf)``). The toolbox's ``vessel_data/CSAD/csad_params.json`` is **not** used: its "main"
block (Lpp 82.8 m, B 19.2 m, T 6 m, m 6.36e6 kg) is the particulars of Fossen's supply
vessel, not a 1:90-scaled drillship (its mass scaled by 90^3 would be 8.7 kg against the
model's 127.5 kg).

The data's ``MA`` is not exactly symmetric (e.g. sway-roll -0.302 vs -0.810): potential-flow
added mass is symmetric, so the asymmetry is fitting noise and ``M_A = (MA + MA^T) / 2``
**[F]**. ``G`` has a 0.001 N m roll-yaw entry with no mirror; a yaw restoring term is
unphysical (water does not care where the ship points), so it is dropped **[F]**. The data
gives ``r_g = (0.043, 0, 0)`` but a diagonal ``MRB``: the toolbox's own 6-DOF model uses the
matrices about one origin; so does this description, which puts the body origin (the CG of
:mod:`odyssey_sim.conventions`) there and the thruster positions as given **[S]** (the 4.3 cm
is 1.7 % of the length; stated, not hidden).

Everything else is **[F]** (formula on [S]/[G] inputs) or **[G]** (a guess, with its reason),
tagged on its field.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np

from odyssey_sim.vehicles.drag import describing_function_damping, stokes_shear_coefficient
from odyssey_sim.vehicles.spec import AzimuthUnit, Hull, IdealWrench, Thruster, VehicleSpec

#: Names of the six thrusters, bow to stern (MCSimPython's numbering 1..6).
THRUSTER_COUNT = 6


@dataclass(frozen=True)
class CSADParams:
    """CSAD model-scale parameters (SI, Fossen body frame at the body origin/CG).

    Matrix entries are fields (``a24`` is ``M_A[1, 3]`` as the data gives it); the methods
    (:meth:`rigid_body_mass_matrix`, :meth:`added_mass_matrix`, ...) build the 6x6 forms.
    """

    # ---- environment -------------------------------------------------------------------
    # The MC-Lab basin is fresh water [S]; consistent with G_33 = rho g A_wp giving a
    # waterplane of 1.07 m^2 for a 2.58 m x 0.44 m hull (C_wp 0.94) [F].
    rho: float = 1000.0  # kg/m^3 [S]
    gravity: float = 9.81  # m/s^2 [S]

    # ---- rigid body (vesselABC_json.json "MRB") ------------------------------------------
    mass: float = 127.51217  # kg [S]
    ixx: float = 3.1031363  # kg m^2 [S]
    iyy: float = 61.768932  # kg m^2 [S]
    izz: float = 61.768936  # kg m^2 [S]

    # ---- added mass A(inf) ("MA"; symmetrized [F], module docstring) ----------------------
    a11: float = 3.6974808211475283  # kg [S]
    a22: float = 29.117907327012819  # kg [S]
    a33: float = 297.391915689402  # kg [S]
    a44: float = 1.292470234323539  # kg m^2 [S]
    a55: float = 121.61890691343402  # kg m^2 [S]
    a66: float = 12.608479549615133  # kg m^2 [S]
    a24: float = -0.30167920265679227  # kg m [S] (mirror a42 = -0.81023717)
    a42: float = -0.81023717  # kg m [S]
    a26: float = 1.1558772870582825  # kg m [S] (mirror a62 = 0.59218287)
    a62: float = 0.59218287  # kg m [S]
    a35: float = 22.456582183929832  # kg m [S] (mirror a53 = 18.942947)
    a53: float = 18.942947  # kg m [S]
    a46: float = -0.11064754011954404  # kg m^2 [S] (mirror a64 = -0.18886338)
    a64: float = -0.18886338  # kg m^2 [S]

    # ---- hydrostatic restoring ("G") ------------------------------------------------------
    g33: float = 10463.068  # N/m [S] rho g A_wp
    g44: float = 81.093613  # N m/rad [S] rho g V GM_T (GM_T = 0.065 m [F])
    g55: float = 4880.8135  # N m/rad [S] rho g V GM_L (GM_L = 3.90 m [F])
    g35: float = 870.6709  # N/rad = N m/m [S] heave-pitch (waterplane centroid off the CG)

    # ---- hull dimensions --------------------------------------------------------------------
    # [G]: the MC-Lab CSAD handbook values as recalled (not in the stored data): length
    # 2.578 m, beam 0.44 m, draft 0.133 m. Checks on the [S] numbers: the thrusters span
    # x = -1.16 .. 1.07 m (inside the length); V = m / rho = 0.1275 m^3 gives a block
    # coefficient 0.85 (a drillship's 0.8-0.85); A_wp = 1.07 m^2 a waterplane coefficient 0.94.
    length: float = 2.578  # m [G]
    beam: float = 0.44  # m [G]
    draft: float = 0.133  # m [G]

    # ---- damping ------------------------------------------------------------------------------
    # Quadratic drag 1/2 rho C_D A [F] on [G] coefficients: surge C_D 0.5 on the frontal
    # area B T; sway cross-flow C_D 1.0 (Hoerner's 2-D value for B / 2T = 1.65 is ~0.9-1.0)
    # on the lateral area L T; yaw the strip integral 1/2 rho C_D T int |x|^3 dx = 1/2 rho C_D
    # T L^4 / 32 of the same cross-flow drag.
    cd_surge: float = 0.5  # [G]
    cd_sway: float = 1.0  # [G]
    # Design model only: the "station-keeping floor", describing-function equivalents
    # 8/(3 pi) d a of the quadratic terms at [G] amplitudes 0.05 m/s (surge, sway; a
    # model-scale DP drift) and 0.05 rad/s (yaw) [F], on top of the plant's linear part.
    # Potential (radiation) damping is negligible at these frequencies (it vanishes as
    # omega -> 0).
    amplitude_speed: float = 0.05  # m/s [G]
    amplitude_yaw_rate: float = 0.05  # rad/s [G]
    # Plant, horizontal linear part: laminar Stokes-layer shear rho sqrt(omega nu / 2)
    # (odyssey_sim.vehicles.drag) on the wetted box L (B + 2T) [F] for surge and sway, and
    # its moment, the same shear times int x^2 dS = S L^2 / 12, for yaw [F]; at [G] a DP
    # closed-loop frequency of 0.5 rad/s, in the basin's fresh water at 15 C [S].
    kinematic_viscosity: float = 1.14e-6  # m^2/s [S] fresh water at 15 C (ITTC 2011)
    skin_friction_frequency: float = 0.5  # rad/s [G]
    # Heave, roll, pitch: linear damping from a damping ratio zeta of the hydrostatic mode,
    # d = 2 zeta sqrt(G_ii (M_ii + A_ii)) [F] on [G] ratios: heave and pitch 0.2 (radiation
    # damping of a ship near its heave/pitch resonance is strong), roll 0.05 (ships roll with
    # little damping; MCSimPython doubles its roll damping for the same reason).
    zeta_heave: float = 0.2  # [G]
    zeta_roll: float = 0.05  # [G]
    zeta_pitch: float = 0.2  # [G]

    # ---- thrusters (thruster_data.py) -----------------------------------------------------------
    thruster_x: tuple[float, ...] = (1.0678, 0.9344, 0.9344, -1.1644, -0.9911, -0.9911)  # m [S]
    thruster_y: tuple[float, ...] = (0.0, 0.11, -0.11, 0.0, -0.1644, 0.1644)  # m [S]
    max_thrust: float = 1.5  # N per thruster [S]
    azimuth_rate_limit: float = 2.0  # rad/s [S] alpha_dot_max
    propeller_accel_limit: float = 5.0  # 1/s^2 [S] n_dot_max
    thrust_coefficients: tuple[float, ...] = (
        0.3763,
        0.3901,
        0.3776,
        0.5641,
        0.4799,
        0.5588,
    )  # N s^2 [S] K in T = K n |n|
    # Propeller centre depth below the body origin: at the keel, one draft down [G]
    # (azimuth pods hang under the bottom; the origin is taken at the waterline, the CG of a
    # drillship model lying near it [G]).
    thruster_depth: float = 0.133  # m [G]
    # Azimuth drive [G]: a 0.3 kg pod, inertia about its shaft 1e-4 kg m^2 (a 2.6 cm-radius
    # cylinder, m r^2 / 2), transverse 1e-4 kg m^2; a velocity servo with a 10 ms time
    # constant (kv = I / 0.01 s) and a 10 /s position loop.
    pod_mass: float = 0.3  # kg [G]
    pod_inertia: float = 1.0e-4  # kg m^2 [G]
    servo_time_constant: float = 0.01  # s [G]
    servo_kp: float = 10.0  # 1/s [G]

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            for v in values:
                if not isinstance(v, numbers.Real) or isinstance(v, bool) or not math.isfinite(v):
                    raise ValueError(f"parameter {f.name!r} must be finite real numbers")
        positive = (
            "rho gravity mass ixx iyy izz a11 a22 a33 a44 a55 a66 g33 g44 g55 length beam "
            "draft cd_surge cd_sway amplitude_speed amplitude_yaw_rate max_thrust "
            "azimuth_rate_limit propeller_accel_limit pod_mass pod_inertia "
            "servo_time_constant servo_kp kinematic_viscosity skin_friction_frequency"
        ).split()
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"parameter {name!r} must be > 0, got {getattr(self, name)!r}")
        for name in ("zeta_heave", "zeta_roll", "zeta_pitch"):
            if getattr(self, name) < 0:
                raise ValueError(f"parameter {name!r} must be >= 0")
        lengths = {
            len(self.thruster_x),
            len(self.thruster_y),
            len(self.thrust_coefficients),
        }
        if lengths != {THRUSTER_COUNT}:
            raise ValueError(f"thruster tables must have {THRUSTER_COUNT} entries each")

    def replace(self, **changes: object) -> CSADParams:
        """A copy with some fields changed (validated again)."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"unknown CSAD parameter(s): {', '.join(map(repr, unknown))}")
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    # ---- matrices -------------------------------------------------------------------------------
    @property
    def weight(self) -> float:
        """``W = m g`` (N)."""
        return self.mass * self.gravity

    def rigid_body_mass_matrix(self) -> np.ndarray:
        """``M_RB = diag(m, m, m, I_xx, I_yy, I_zz)`` (the data's diagonal ``MRB``)."""
        return np.diag([self.mass] * 3 + [self.ixx, self.iyy, self.izz])

    def added_mass_matrix(self) -> np.ndarray:
        """``M_A`` (6x6), the data's ``A(inf)`` symmetrized [F] (module docstring)."""
        m_a = np.diag([self.a11, self.a22, self.a33, self.a44, self.a55, self.a66])
        for (i, j), (a, b) in {
            (1, 3): (self.a24, self.a42),
            (1, 5): (self.a26, self.a62),
            (2, 4): (self.a35, self.a53),
            (3, 5): (self.a46, self.a64),
        }.items():
            m_a[i, j] = m_a[j, i] = 0.5 * (a + b)
        return m_a

    def restoring_matrix(self) -> np.ndarray:
        """``G`` (6x6) about the floating equilibrium (heave, roll, pitch, heave-pitch)."""
        g = np.zeros((6, 6))
        g[2, 2], g[3, 3], g[4, 4] = self.g33, self.g44, self.g55
        g[2, 4] = g[4, 2] = self.g35
        return g

    def quadratic_damping(self) -> np.ndarray:
        """Diagonal quadratic drag ``d`` (6,) [F], force ``-d |nu| nu`` (surge, sway, yaw)."""
        half_rho = 0.5 * self.rho
        d_u = half_rho * self.cd_surge * self.beam * self.draft
        d_v = half_rho * self.cd_sway * self.length * self.draft
        d_r = half_rho * self.cd_sway * self.draft * self.length**4 / 32.0
        return np.array([d_u, d_v, 0.0, 0.0, 0.0, d_r])

    def linear_damping_matrix(self) -> np.ndarray:
        """The plant's ``D_L`` (6x6) [F]: horizontal Stokes-layer skin friction, vertical
        damping ratios."""
        m = self.rigid_body_mass_matrix() + self.added_mass_matrix()
        g = self.restoring_matrix()

        def modal(i: int, zeta: float) -> float:
            return 2.0 * zeta * math.sqrt(g[i, i] * m[i, i])

        shear = stokes_shear_coefficient(
            self.rho, self.kinematic_viscosity, self.skin_friction_frequency
        )
        wetted = self.length * (self.beam + 2.0 * self.draft)
        return np.diag(
            [
                shear * wetted,
                shear * wetted,
                modal(2, self.zeta_heave),
                modal(3, self.zeta_roll),
                modal(4, self.zeta_pitch),
                shear * wetted * self.length**2 / 12.0,
            ]
        )

    def design_damping_matrix(self) -> np.ndarray:
        """The design models' damping (6x6) [F]: ``D_L`` plus the describing-function floor
        ``8/(3 pi) d a`` of the horizontal quadratic drag."""
        amplitudes = np.array([self.amplitude_speed] * 3 + [self.amplitude_yaw_rate] * 3)
        return self.linear_damping_matrix() + np.diag(
            describing_function_damping(self.quadratic_damping(), amplitudes)
        )

    @property
    def thrust_time_constant(self) -> float:
        """First-order thrust lag (s) [F] equivalent to the propeller acceleration limit.

        Full thrust needs ``n_max = sqrt(T_max / K)`` (mean ``K``), reached in ``t_r =
        n_max / n_dot_max`` at the acceleration limit; a first-order lag with the same
        10-90 % rise (``0.8 t_r`` for the ramp) has ``tau = 0.8 t_r / 2.2``.
        """
        k_mean = float(np.mean(self.thrust_coefficients))
        ramp = math.sqrt(self.max_thrust / k_mean) / self.propeller_accel_limit
        return 0.8 * ramp / 2.2


DEFAULT_CSAD_PARAMS = CSADParams()

#: Thrust direction at azimuth angle 0 (forward) and the azimuth axis (body +z, down): a
#: positive angle turns the thrust from forward to starboard, Fossen's azimuth convention
#: ``(cos alpha, sin alpha)`` in body ``(x, y)``.
FORWARD = (1.0, 0.0, 0.0)
AZIMUTH_AXIS = (0.0, 0.0, 1.0)


def csad_hull(params: CSADParams = DEFAULT_CSAD_PARAMS) -> Hull:
    """The CSAD :class:`Hull`: buoyancy = weight at the CG plus the restoring matrix ``G``."""
    return Hull(
        mass=params.mass,
        inertia=(params.ixx, params.iyy, params.izz),
        added_mass=params.added_mass_matrix(),
        linear_damping=params.linear_damping_matrix(),
        quadratic_damping=tuple(params.quadratic_damping()),
        design_damping=params.design_damping_matrix(),
        buoyancy=params.weight,
        center_of_buoyancy=(0.0, 0.0, 0.0),
        length=params.length,
        diameter=params.beam,
        rho=params.rho,
        gravity=params.gravity,
        restoring=params.restoring_matrix(),
        beam=params.beam,
        draft=params.draft,
    )


def csad(params: CSADParams = DEFAULT_CSAD_PARAMS) -> VehicleSpec:
    """CSAD: six azimuth units (one thruster each, no hard angle limit), no fixed thrusters."""
    kv = params.pod_inertia / params.servo_time_constant
    units = tuple(
        AzimuthUnit(
            name=f"azimuth{k + 1}",
            axis_point=(x, y, params.thruster_depth),
            axis=AZIMUTH_AXIS,
            thrusters=(
                Thruster(
                    name=f"thruster{k + 1}",
                    position=(0.0, 0.0, 0.0),
                    direction=FORWARD,
                    max_thrust=params.max_thrust,
                    time_constant=params.thrust_time_constant,
                ),
            ),
            rate_limit=params.azimuth_rate_limit,
            angle_range=None,  # [G] azimuth pods turn through 360 deg
            mass=params.pod_mass,
            inertia_axial=params.pod_inertia,
            inertia_transverse=params.pod_inertia,
            servo_kv=kv,
            servo_kp=params.servo_kp,
        )
        for k, (x, y) in enumerate(zip(params.thruster_x, params.thruster_y, strict=True))
    )
    total = THRUSTER_COUNT * params.max_thrust
    arm = max(abs(x) for x in params.thruster_x)
    ideal = IdealWrench(
        point=(0.0, 0.0, 0.0),  # at the CG: the body wrench of the DP vessel controller
        force_limit=total,  # [F] all six thrusters aligned
        moment_limit=total * arm,  # [F] the same force at the longest lever arm
        time_constant=params.thrust_time_constant,
    )
    return VehicleSpec(
        name="csad",
        hull=csad_hull(params),
        azimuth_units=units,
        ideal_wrench=ideal,
        held_dofs=("X", "Y", "psi"),
        default_scenario="surface-dp",
        description="NTNU C/S Arctic Drillship, 1:90 lab model: surface DP vessel with six "
        "azimuth thrusters (MCSimPython data)",
        parameters=params,
    )


__all__ = ["CSADParams", "DEFAULT_CSAD_PARAMS", "csad", "csad_hull"]
