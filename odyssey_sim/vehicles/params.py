"""Odyssey IV vehicle parameters: the single source of every number the plant uses.

All values are in SI units and in the paper (Fossen) body frame of
:mod:`odyssey_sim.conventions`: origin at the CG, ``x`` forward, ``y`` starboard, ``z`` down.
Hydrodynamic derivatives follow Fossen's sign convention (added-mass and damping derivatives
are negative numbers; the added-mass matrix is ``M_A = -diag(X_udot, ...)``).

Every field carries a source tag, as in ``shared/reference/odyssey-parameters.md``:

* **[S]** public source, **[F]** standard formula on [S]/[G] inputs,
* **[G]** guess (with the reasoning), **[C]** calibrated to the paper's 1.53 rad/s pitch mode.

The MJCF model (``mjcf/odyssey4.xml``) is *generated* from these values by
:mod:`odyssey_sim.plant.mjcf`; a test keeps the committed file identical to the generator.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from odyssey_sim.vehicles.drag import describing_function_damping, rotating_plate_drag

RHO_SEAWATER = 1025.0  # kg/m^3 [S] standard seawater
GRAVITY = 9.81  # m/s^2 [S]


@dataclass(frozen=True)
class VehicleParams:
    """Odyssey IV parameters (SI units, Fossen body frame at the CG).

    Construct with keyword overrides, e.g. ``VehicleParams(bg=0.08)``, or
    :meth:`replace`. Construction validates every field and raises :class:`ValueError` naming
    the offending parameter.
    """

    # ---- environment -------------------------------------------------------------------
    rho: float = RHO_SEAWATER  # kg/m^3 [S]
    gravity: float = GRAVITY  # m/s^2 [S]

    # ---- rigid body --------------------------------------------------------------------
    mass: float = 450.0  # kg [S] "1000 lb" in air, New Scientist 2008 / Popular Mechanics 2009
    length: float = 2.0  # m [S] "two-meter-long", MIT Technology Review 2007
    # Hull diameter: [F] equivalent prolate spheroid with the neutral-buoyancy volume,
    # D = sqrt(6 V / (pi L)) with V = m / rho = 0.439 m^3.
    diameter: float = 0.647  # m [F]
    # Composite inertia about the CG. [F]/[G] uniform prolate spheroid, a = L/2, b = D/2:
    # I_yy = I_zz = m (a^2 + b^2) / 5 = 99.4; I_xx = 2 m b^2 / 5 = 18.8 (plausible 70-130 for
    # I_yy; the mass is not uniform, hence also [G]).
    ixx: float = 18.8  # kg m^2 [F]/[G]
    iyy: float = 99.4  # kg m^2 [F]/[G]
    izz: float = 99.4  # kg m^2 [F]/[G]
    # CB above CG by BG. [C]: with the added masses below this puts the pitch pendulum at
    # 1.53 rad/s, the paper's representative model (W*BG = 1.53^2 * effective pitch inertia).
    bg: float = 0.0935  # m [C]
    # Net buoyancy B - W (N); 0 = neutral [F], the hover design point.
    net_buoyancy: float = 0.0  # N

    # ---- added mass (Fossen derivatives, negative) --------------------------------------
    # Hull: Lamb's k-factors for an L/D = 3.09 spheroid, k1 = 0.117, k2 = 0.810, k' = 0.481
    # (Fossen, Handbook of Marine Craft Hydrodynamics 2021, sec. 8.4.2) [F].
    # Fins: strip theory, 48 kg at x_f = -0.80 m (Blevins 1979; Prestero 2001) [F], adding
    # -48 kg to Z_wdot, -m_f x_f^2 to M_qdot and m_f x_f to Z_qdot = M_wdot.
    x_udot: float = -52.7  # kg [F]
    y_vdot: float = -364.6  # kg [F] hull only (no vertical fins on the model)
    z_wdot: float = -412.7  # kg [F] hull -364.6 + fins -48
    # Roll added mass of an axisymmetric hull is zero; the fin pair adds
    # -m_f * (mean span station)^2 ~ -48 * 0.28^2 = -3.8 kg m^2 [F]/[G].
    k_pdot: float = -3.8  # kg m^2 [F]/[G]
    m_qdot: float = -78.7  # kg m^2 [F] hull -47.8 + fins -30.9
    n_rdot: float = -47.8  # kg m^2 [F] hull only
    z_qdot: float = -38.5  # kg m [F] fin cross term, = M_wdot by symmetry of M_A
    m_wdot: float = -38.5  # kg m [F]

    # ---- damping ------------------------------------------------------------------------
    # The plant's linear damping is the laminar Stokes-layer friction of the hull at hover
    # amplitudes, :mod:`odyssey_sim.vehicles.drag` [F] on the [S] viscosity below at the
    # pitch mode's omega = 1.53 rad/s [S] (paper); the fins' own Stokes layer (0.14 N s/m) is
    # neglected. It is linear in velocity; the quadratic drag below is added to it, and the
    # design model uses their describing-function equivalent (:meth:`design_damping_matrix`).
    kinematic_viscosity: float = 1.19e-6  # m^2/s [S] seawater at 15 C (ITTC 2011)
    x_u: float = -3.25  # N s/m [F] tangential shear on the 3.32 m^2 wetted area
    y_v: float = -6.24  # N s/m [F] Stokes-Wang cross-flow, c_w pi D L / 4
    z_w: float = -6.24  # N s/m [F] as y_v
    k_p: float = -0.245  # N m s [F] tangential shear, slender-body strip
    m_q: float = -1.56  # N m s [F] c_w pi D (L/2)^3 / 8
    n_r: float = -1.56  # N m s [F] as m_q
    z_q: float = 0.0  # N s [F] c_w int D(x) x dx = 0: the spheroid is fore-aft symmetric
    m_w: float = 0.0  # N s [F]
    # Quadratic drag, 1/2 rho C_D A [F] on [G] coefficients: axial C_D 0.3 on the frontal
    # area, hull cross-flow C_D 1.0 on the planform pi L D / 4 (hull only: the fins' drag acts
    # at their station, ``fin_drag_coefficient``).
    x_uu: float = -50.6  # N s^2/m^2 [F]
    y_vv: float = -520.9  # N s^2/m^2 [F]
    z_ww: float = -520.9  # N s^2/m^2 [F]
    k_pp: float = -2.0  # N m s^2 [G]
    m_qq: float = -88.4  # N m s^2 [F] strip integral of the cross-flow drag times |x|^3
    n_rr: float = -88.4  # N m s^2 [F] as m_qq
    # Describing-function amplitudes of the design model ("hover floor") [G]: 0.1 m/s (surge,
    # sway, heave, and the fins' local cross-flow) and the pitch rate of a 5 deg oscillation
    # [G] at 1.53 rad/s [S] (roll and yaw rates too). They make the paper's "lightly damped
    # mode" (pitch damping ratio ~0.03).
    hover_speed_amplitude: float = 0.1  # m/s [G]
    hover_rate_amplitude: float = 0.1335  # rad/s [F] 0.0873 rad x 1.53 rad/s

    # ---- horizontal fin pair -------------------------------------------------------------
    fin_area: float = 0.072  # m^2, both fins [G]
    fin_aspect_ratio: float = 1.8  # [G]
    fin_x: float = -0.80  # m, centroid [G]
    # Lift slope, Helmbold/Prandtl low-aspect-ratio formula:
    # C_La = pi AR / (1 + sqrt(1 + (AR/2)^2)) [F] -> 2.41 /rad for AR = 1.8.
    fin_lift_slope: float = 2.41  # 1/rad [F]
    # Cross-flow drag of the fin plates, 1/2 rho C_D S |w_f| w_f at the fin station [G]: a
    # flat plate normal to the flow, C_D 1.2 (Hoerner 1965, ch. 3). The same plates rolling
    # with the hull meet the cross-flow p y at their span station y: the roll drag
    # ``fin_roll_drag`` [F] (the strip integral over both fins, :func:`rotating_plate_drag`).
    fin_drag_coefficient: float = 1.2  # [G]

    # ---- actuators ------------------------------------------------------------------------
    # Pitching assembly axis ("near the centre of the body", paper Fig. 1) [G]: shaft at CB
    # height, 0.10 m forward of the CG.
    assembly_x: float = 0.10  # m [G]
    assembly_z: float = -0.094  # m [G] (z down: above the CG)
    thruster_half_spacing: float = 0.40  # m, each vectored thruster at y = +-0.40 [G]
    # Max thrust per vectored thruster: the vehicle software caps 160 sqrt(F) RPM at 1600 RPM,
    # so F <= 100 (units unstated, plausibly N) [S]/[G]. Propellers are reversible [G].
    max_thrust_per_thruster: float = 100.0  # N [S]/[G]
    # Assembly drive: mass and inertia about the shaft [G] (two ~7 kg pods, shaft, slip ring);
    # its inertia is symmetric about the shaft (I_xx = I_zz) so the composite inertia is the
    # same at every assembly angle.
    assembly_mass: float = 20.0  # kg [G], part of `mass`
    assembly_inertia_axial: float = 0.30  # kg m^2 about the shaft [G]
    assembly_inertia_transverse: float = 2.4  # kg m^2, 2 * 7 kg * 0.4^2 + shaft [G]
    # Max slew rate of the drive. [G]: the paper's cycle times need 2 pi / 1.0 s; the
    # public-information estimate (60 deg/s, odyssey-parameters.md) would make its Fig. 2 and
    # Fig. 4 runs impossible, so the plant allows cycles down to 0.5 s (720 deg/s).
    max_slew_rate: float = 4.0 * math.pi  # rad/s [G]
    # Drive: velocity servo gain (N m s) and its position-loop gain (1/s) [G]. The velocity
    # loop's time constant is assembly_inertia_axial / servo_kv = 10 ms.
    servo_kv: float = 30.0  # N m s [G]
    servo_kp: float = 40.0  # 1/s [G]
    # Thruster force response: first-order lag. Paper §4 cites rise times of 0.1-0.2 s; a
    # first-order lag has a 10-90 % rise time of 2.2 tau, so tau = 0.15 s / 2.2 [F].
    thrust_time_constant: float = 0.068  # s [F]
    # Thrust gain: delivered / commanded thrust of the vectored pair in steady state. 1 is the
    # nominal calibration; robustness studies perturb it (propeller wear, inflow) [G].
    thrust_gain: float = 1.0
    # Cross-body thrusters (bow and stern, pushing to starboard) [S] layout, [G] numbers.
    cross_thruster_x: float = 0.75  # m, at +-0.75 [G]
    max_cross_thrust: float = 50.0  # N [G]
    # Ideal body-force actuator pair (direct LQR only): a limit per axis equal to the
    # vectored pair's total thrust [F].
    ideal_force_limit: float = 200.0  # N

    #: Free-form provenance notes, not used in computation.
    notes: tuple[str, ...] = field(default=(), compare=False)

    # ---------------------------------------------------------------------------------------
    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "notes":
                continue
            value = getattr(self, f.name)
            if not isinstance(value, numbers.Real) or isinstance(value, bool):
                raise ValueError(f"parameter {f.name!r} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"parameter {f.name!r} must be finite, got {value!r}")
        positive = (
            "rho gravity mass length diameter ixx iyy izz assembly_mass assembly_inertia_axial "
            "assembly_inertia_transverse max_thrust_per_thruster max_slew_rate servo_kv servo_kp "
            "max_cross_thrust ideal_force_limit fin_aspect_ratio thrust_gain"
        ).split()
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"parameter {name!r} must be > 0, got {getattr(self, name)!r}")
        nonneg = (
            "fin_area fin_lift_slope fin_drag_coefficient thrust_time_constant "
            "thruster_half_spacing kinematic_viscosity hover_speed_amplitude "
            "hover_rate_amplitude"
        ).split()
        for name in nonneg:
            if getattr(self, name) < 0:
                raise ValueError(f"parameter {name!r} must be >= 0, got {getattr(self, name)!r}")
        if self.assembly_mass >= self.mass:
            raise ValueError("parameter 'assembly_mass' must be smaller than 'mass'")
        if self.displaced_volume <= 0:
            raise ValueError(
                f"parameter 'net_buoyancy' gives a non-positive displaced volume "
                f"({self.displaced_volume!r} m^3)"
            )
        for name in "x_u y_v z_w k_p m_q n_r x_uu y_vv z_ww k_pp m_qq n_rr".split():
            if getattr(self, name) > 0:
                raise ValueError(
                    f"damping parameter {name!r} must be <= 0 (Fossen sign), "
                    f"got {getattr(self, name)!r}"
                )
        m_total = self.rigid_body_mass_matrix() + self.added_mass_matrix()
        if not np.allclose(m_total, m_total.T) or np.linalg.eigvalsh(m_total).min() <= 0:
            raise ValueError(
                "total mass matrix M_RB + M_A is not symmetric positive definite: check "
                "'x_udot', 'z_wdot', 'm_qdot', 'z_qdot', 'm_wdot' and the inertias"
            )
        d_lin = self.linear_damping_matrix()
        if np.linalg.eigvalsh(0.5 * (d_lin + d_lin.T)).min() < 0:
            raise ValueError(
                "linear damping matrix is not positive semidefinite (energy would be created): "
                "check 'z_q', 'm_w' against 'z_w', 'm_q'"
            )

    def replace(self, **changes: float) -> VehicleParams:
        """A copy with some fields changed (validated again)."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"unknown vehicle parameter(s): {', '.join(map(repr, unknown))}")
        return dataclasses.replace(self, **changes)

    # ---- derived quantities ------------------------------------------------------------------
    @property
    def weight(self) -> float:
        """W = m g (N)."""
        return self.mass * self.gravity

    @property
    def buoyancy(self) -> float:
        """B = W + net buoyancy (N)."""
        return self.weight + self.net_buoyancy

    @property
    def displaced_volume(self) -> float:
        """Displaced volume (m^3): B / (rho g) [F]."""
        return (self.mass * self.gravity + self.net_buoyancy) / (self.rho * self.gravity)

    @property
    def center_of_buoyancy(self) -> np.ndarray:
        """CB in the body frame (m): BG above the CG, i.e. ``(0, 0, -BG)`` with z down."""
        return np.array([0.0, 0.0, -self.bg])

    @property
    def assembly_position(self) -> np.ndarray:
        """Pitching-assembly axis point in the body frame (m)."""
        return np.array([self.assembly_x, 0.0, self.assembly_z])

    @property
    def max_vectored_thrust(self) -> float:
        """Total thrust of the vectored pair (N)."""
        return 2.0 * self.max_thrust_per_thruster

    def rigid_body_mass_matrix(self) -> np.ndarray:
        """M_RB (6x6) about the CG: ``diag(m, m, m, I_xx, I_yy, I_zz)`` (Fossen eq. 3.44)."""
        return np.diag([self.mass] * 3 + [self.ixx, self.iyy, self.izz])

    def added_mass_matrix(self) -> np.ndarray:
        """M_A (6x6) about the CG, ``-[[X_udot ...]]`` with the fin cross terms (w, q)."""
        m_a = -np.diag(
            [self.x_udot, self.y_vdot, self.z_wdot, self.k_pdot, self.m_qdot, self.n_rdot]
        )
        m_a[2, 4] = -self.z_qdot
        m_a[4, 2] = -self.m_wdot
        return m_a

    def linear_damping_matrix(self) -> np.ndarray:
        """D_L (6x6): the linear damping, force = ``-D_L nu``."""
        d = -np.diag([self.x_u, self.y_v, self.z_w, self.k_p, self.m_q, self.n_r])
        d[2, 4] = -self.z_q
        d[4, 2] = -self.m_w
        return d

    def quadratic_damping(self) -> np.ndarray:
        """Diagonal quadratic drag coefficients d_i (6,), force_i = ``-d_i |nu_i| nu_i``."""
        return -np.array([self.x_uu, self.y_vv, self.z_ww, self.k_pp, self.m_qq, self.n_rr])

    @property
    def fin_drag(self) -> float:
        """Fin-pair cross-flow drag ``d_f = 1/2 rho C_D S`` (N s^2/m^2) on ``|w_f| w_f``."""
        return 0.5 * self.rho * self.fin_drag_coefficient * self.fin_area

    @property
    def fin_span(self) -> float:
        """Span of *each* fin (m) [F]: the exposed pair is a wing of aspect ratio ``AR`` and
        area ``S``, total span ``sqrt(AR S)`` (0.36 m), half of it per side (as the MJCF draws
        it)."""
        return 0.5 * math.sqrt(self.fin_aspect_ratio * self.fin_area)

    @property
    def fin_chord(self) -> float:
        """Chord of the (rectangular) fins (m) [F]: ``S / (2 span)`` = 0.20 m."""
        span = self.fin_span
        return self.fin_area / (2.0 * span) if span > 0 else 0.0

    @property
    def fin_root(self) -> float:
        """Span station of the fin roots (m) [F]: the spheroid's radius at ``fin_x``,
        ``(D/2) sqrt(1 - (2 x_f / L)^2)`` = 0.194 m."""
        return (
            0.5 * self.diameter * math.sqrt(max(0.0, 1.0 - (2.0 * self.fin_x / self.length) ** 2))
        )

    @property
    def fin_roll_drag(self) -> float:
        """Quadratic roll drag of the fin pair ``k_f,p`` (N m s^2) on ``|p| p`` [F]: the plates'
        cross-flow drag at their span-wise arm, :func:`rotating_plate_drag` from the root
        (:attr:`fin_root`) to the tip (+ :attr:`fin_span`) = 1.12 N m s^2."""
        root = self.fin_root
        return rotating_plate_drag(
            self.rho, self.fin_drag_coefficient, self.fin_chord, root, root + self.fin_span
        )

    def design_damping_matrix(self) -> np.ndarray:
        """Design-model linear damping (6x6): ``D_L`` plus the describing-function equivalent
        ``8/(3 pi) d a`` of every quadratic term at the hover amplitudes.

        The hull's diagonal terms use ``hover_speed_amplitude`` (u, v, w) and
        ``hover_rate_amplitude`` (p, q, r). The fins' drag ``d_f |w_f| w_f`` on the local
        cross-flow ``w_f = w - x_f q`` becomes ``k_f w_f`` with ``k_f = 8/(3 pi) d_f a``, i.e.
        ``k_f [[1, -x_f], [-x_f, x_f^2]]`` in the (w, q) rows and columns (force ``-k_f w_f``,
        its pitch moment ``-x_f`` times that): the heave/pitch coupling of the fin area. The
        fins' roll drag ``fin_roll_drag |p| p`` adds ``8/(3 pi) k_f,p a`` to the roll diagonal
        at ``hover_rate_amplitude``.
        """
        amplitudes = np.array([self.hover_speed_amplitude] * 3 + [self.hover_rate_amplitude] * 3)
        d = self.linear_damping_matrix() + np.diag(
            describing_function_damping(self.quadratic_damping(), amplitudes)
        )
        k_f = describing_function_damping(self.fin_drag, self.hover_speed_amplitude)
        x_f = self.fin_x
        d[np.ix_([2, 4], [2, 4])] += k_f * np.array([[1.0, -x_f], [-x_f, x_f * x_f]])
        d[3, 3] += describing_function_damping(self.fin_roll_drag, self.hover_rate_amplitude)
        return d

    def restoring_stiffness_pitch(self) -> float:
        """W * BG (N m / rad): the hydrostatic pitch (and roll) stiffness at neutral buoyancy."""
        return self.weight * self.bg


DEFAULT_PARAMS = VehicleParams()
