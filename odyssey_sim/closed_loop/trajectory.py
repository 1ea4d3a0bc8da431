"""A closed-loop run's time histories, in one container shared by metrics, recording, figures.

Every array has one row per logged sample (``N`` rows), times on a common simulation-time axis.
Actuator columns follow the vehicle description: ``k`` azimuth units (``unit_names``) and ``m``
thrusters (``thruster_names``: each unit's, in unit order, then the fixed ones). Frames and
signs: :mod:`odyssey_sim.conventions`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from odyssey_sim.conventions import STATE_NAMES

#: Pose columns ``eta = [X, Y, Z, phi, theta, psi]`` (Fossen, m and rad).
POSE_NAMES: tuple[str, ...] = ("X", "Y", "Z", "phi", "theta", "psi")


@dataclass
class Trajectory:
    """Logged signals of one run.

    Attributes
    ----------
    t : (N,) simulation time (s).
    state : (N, 6) paper state ``[X, Z, theta, Xdot, Zdot, thetadot]`` (true, not measured).
    pose : (N, 6) 6-DOF pose ``[X, Y, Z, phi, theta, psi]`` (m, rad).
    nu : (N, 6) body velocities ``[u, v, w, p, q, r]`` (Fossen body frame; m/s, rad/s).
    pos_mj : (N, 3) hull CG position in the MuJoCo world frame (m; z up), for 3-D views.
    quat_mj : (N, 4) hull attitude, MuJoCo ``[w, x, y, z]``.
    unit_names : the azimuth units, in column order of the three ``unit_*`` arrays.
    unit_angle : (N, k) accumulated unit angles (rad).
    unit_angle_ref : (N, k) the drives' angle references (rad); NaN when rate-commanded.
    unit_rate : (N, k) unit rates relative to the hull (rad/s).
    thruster_names : the thrusters, in column order of ``thrust_cmd`` / ``thrust_actual``.
    unit_thrusters : for each unit, the ``thrust_*`` columns of its thrusters.
    thrust_cmd : (N, m) commanded thrust of each thruster (N, signed).
    thrust_actual : (N, m) delivered (lagged, clipped) thrust of each thruster (N).
    ideal_wrench_cmd : (N, 6) commanded ideal body wrench ``[X, Y, Z, K, M, N]`` (N, N m).
    ideal_wrench_actual : (N, 6) delivered ideal body wrench.
    applied_force : (N, 3) total actuator force actually applied, body ``(x, y, z)`` (N): every
        thruster's delivered thrust along its current direction, the ideal force and every
        control fin's and propeller's force (``control_force_vector`` summed).
    azimuth : (N, k) the direction of the control force that the metrics score for "azimuth
        action" (rad, unwrapped): the unit angles for physical thrusters; for a run on the
        ideal wrench one column, the unwrapped ``atan2(u_V, u_U)`` of the commanded force.
    subinterval : (N,) split-ZOH sub-interval index in force, -1 when not applicable.
    control_names : the control fins, then the propellers (``VehicleSpec.controls``), in
        column order of the three ``control_*`` arrays (empty for a vehicle without them).
    control_actual : (N, c) each one's activation in force: a fin's angle (rad), a
        propeller's shaft speed (rpm).
    control_force : (N, c) each one's applied force along its axis (N): a fin's lift along its
        lift axis, a propeller's hull thrust ``(1 - t) T`` along its direction.
    control_force_vector : (N, c, 3) each one's whole applied force, body ``(x, y, z)`` (N):
        the fin's lift plus its drag (against ``x``), the propeller's thrust.
    meta : free-form run description (controller, parameters, scenario, seed, ...).
    """

    t: np.ndarray
    state: np.ndarray
    pose: np.ndarray
    nu: np.ndarray
    pos_mj: np.ndarray
    quat_mj: np.ndarray
    unit_names: tuple[str, ...]
    unit_angle: np.ndarray
    unit_angle_ref: np.ndarray
    unit_rate: np.ndarray
    thruster_names: tuple[str, ...]
    unit_thrusters: tuple[tuple[int, ...], ...]
    thrust_cmd: np.ndarray
    thrust_actual: np.ndarray
    ideal_wrench_cmd: np.ndarray
    ideal_wrench_actual: np.ndarray
    applied_force: np.ndarray
    azimuth: np.ndarray
    subinterval: np.ndarray
    meta: dict[str, object] = field(default_factory=dict)
    # ---- control fins and propellers (empty columns for a vehicle without them) ----
    control_names: tuple[str, ...] = ()
    control_actual: np.ndarray | None = None
    control_force: np.ndarray | None = None
    control_force_vector: np.ndarray | None = None
    # ---- estimator output (empty for the truth estimator) ----
    #: Filter instants (K,) s; estimate (K, 6) paper state; its std (K, 6) from the covariance
    #: diagonal; innovation (K, 7) per channel component (names
    #: :data:`odyssey_sim.closed_loop.estimation.INNOVATION_NAMES`, NaN where none delivered).
    estimate_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    estimate: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    estimate_std: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    innovation: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))

    def __post_init__(self) -> None:
        n, c = int(np.shape(self.t)[0]), len(self.control_names)
        if self.control_actual is None:
            self.control_actual = np.zeros((n, c))
        if self.control_force is None:
            self.control_force = np.zeros((n, c))
        if self.control_force_vector is None:
            self.control_force_vector = np.zeros((n, c, 3))

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def state_column(self, name: str) -> np.ndarray:
        """One paper-state column by name (``"X"``, ``"Z"``, ``"theta"``, ...)."""
        return self.state[:, STATE_NAMES.index(name)]

    def pose_column(self, name: str) -> np.ndarray:
        """One pose column by DOF name (``"X"``, ``"Y"``, ..., ``"psi"``)."""
        return self.pose[:, POSE_NAMES.index(name)]

    def rows(self, index: np.ndarray | slice) -> Trajectory:
        """The samples ``index`` (e.g. every k-th row, for a lighter recording)."""
        kept = {
            name: getattr(self, name)[index]
            for name in (
                "t state pose nu pos_mj quat_mj unit_angle unit_angle_ref unit_rate thrust_cmd "
                "thrust_actual ideal_wrench_cmd ideal_wrench_actual applied_force azimuth "
                "subinterval control_actual control_force control_force_vector"
            ).split()
        }
        return Trajectory(
            **kept,
            unit_names=self.unit_names,
            thruster_names=self.thruster_names,
            unit_thrusters=self.unit_thrusters,
            meta=dict(self.meta),
            control_names=self.control_names,
            # the estimator's series are per filter instant, not per row: kept whole
            estimate_t=self.estimate_t,
            estimate=self.estimate,
            estimate_std=self.estimate_std,
            innovation=self.innovation,
        )

    # ---- the one-unit view of the paper's vehicle --------------------------------------------
    @property
    def assembly_angle(self) -> np.ndarray:
        """(N,) the first unit's angle (rad): *the* assembly of a one-unit vehicle."""
        return self.unit_angle[:, 0]

    @property
    def assembly_angle_ref(self) -> np.ndarray:
        """(N,) the first unit's angle reference (rad)."""
        return self.unit_angle_ref[:, 0]

    @property
    def assembly_rate(self) -> np.ndarray:
        """(N,) the first unit's rate (rad/s)."""
        return self.unit_rate[:, 0]

    @property
    def ideal_force_cmd(self) -> np.ndarray:
        """(N, 2) commanded ideal force ``(u_U, u_V)`` (N): the wrench's X and Z."""
        return self.ideal_wrench_cmd[:, [0, 2]]

    @property
    def ideal_force_actual(self) -> np.ndarray:
        """(N, 2) delivered ideal force ``(u_U, u_V)`` (N)."""
        return self.ideal_wrench_actual[:, [0, 2]]
