"""DP-style separation: a vessel LQR producing a body wrench, then quasi-static thrust allocation.

This is the inner-outer design the paper argues against (its introduction: it needs the
thruster loop to be "at least three to five" times faster than the vessel loop), built as
dynamic-positioning practice builds it, so that the comparison with ``split-zoh`` is fair.

Vessel loop
-----------
The held DOFs' linear model ``ẋ = A x + [0; M⁻¹] τ`` (:func:`odyssey_sim.linear.lifted.held_model`,
``x = [q; q̇]``) with the generalized force restricted to what the actuators can produce at
*some* angles, ``τ = U w``, ``U`` an orthonormal basis of the range of the extended-thrust
matrix ``T_e`` (:mod:`odyssey_sim.linear.allocation`; for the paper's vehicle a 2-D subspace of
``(X, Z, M)``, because one unit cannot set pitch moment and force independently; for a DP
vessel with several units ``U = I``). LQR ``w = -K x`` minimising ``∫ xᵀQx + r wᵀw dt`` — an
LQR rather than DP's PID because it needs no per-vehicle tuning and is the vessel controller
the paper itself uses (its Fig. 2), so only the thruster handling differs between the designs.
Default weights are Bryson's, stated for a 2 m vehicle and Froude-scaled to the vehicle's
length ``L`` (``s = L / 2 m``; :func:`bryson_maxima`): ``Q_ii = 1/x_max²`` with ``0.1 s`` m for
positions, 1° for angles, ``0.1 √s`` m/s for speeds and ``0.1 / √s`` rad/s for angular rates;
``R = Uᵀ diag(1/τ_max²) U`` with ``τ_max = F`` (N) for a force and ``F × s`` (N m, a 1 m arm at
2 m) for a moment, ``F`` the sum of every thruster's limit (the larger of its ahead and astern
limits) — so a 76 m ship and a 2 m model get the same design in Froude-scaled units.
``bandwidth_scale = b`` divides ``R`` by ``b²`` (faster vessel loop). The thrusters' force lag
``T`` bounds the loop (``lag_phase_deg``, 30°): where a pole of that design is faster than
``tan(30°) / T``, ``R`` is raised (by bisection) until none is, so the unmodelled lag costs at
most 30° of LQR's 60° phase margin — without it a lightly damped, fast DOF (Odyssey IV's roll,
``dofs=all``: a 132 rad/s pole against the 68 ms lag; the Otter's yaw) limit-cycles in
saturation. Integral action is an option (``integral``, off by default, as the split-ZOH design
has none; on for the surface vessels' own defaults, against their current): the LQR of
``[∫q; q; q̇]``, the integral weighted as each DOF's maximum held for ``T_i = 10 / ω_n``
(Fossen's PID rule ``K_i = ω_n K_p / 10``), its share of the wrench clipped to the actuators'
reach (anti-windup). ``vessel_bandwidth_rad_s`` is the largest closed-loop pole magnitude of
this design (rad/s).

Allocation, every control step ``dt = 1/control_rate_hz``
---------------------------------------------------------
* ``allocation="qp"`` (default): :func:`odyssey_sim.linear.allocation.constrained` — thrust
  limits, azimuth rate limits (``|Δα| <= ω dt``) and forbidden sectors, linearised about the
  measured angles; the units are commanded the ramp ``α_meas + (Δα/dt)(t - t_cmd)``.
* ``allocation="pinv"``: :func:`~odyssey_sim.linear.allocation.pseudo_inverse` — each unit is
  sent straight to its least-norm angle (or that angle + π with the thrust reversed, whichever
  is nearer) and its thrust magnitude, clipped; the drive slews at its rate limit while the
  thrust already acts — the textbook quasi-static assumption.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from odyssey_sim.controllers.configs import DPAllocationConfig
from odyssey_sim.errors import InputError
from odyssey_sim.held_state import held_state
from odyssey_sim.interfaces import (
    Controller,
    Measurement,
    PlantCommand,
    UnitCommand,
    control_period,
    equal_split,
)
from odyssey_sim.linear.allocation import (
    TURN_DEADBAND,
    AllocationProblem,
    QPWeights,
    constrained,
    pseudo_inverse,
)
from odyssey_sim.linear.design import LQRResult, lqr
from odyssey_sim.linear.lifted import (
    HeldModel,
    check_reachable,
    held_dofs_option,
    held_model,
    unstabilisable_dof,
)
from odyssey_sim.validation import weight_matrix

#: Bryson maxima of the default vessel weights at :data:`REFERENCE_LENGTH_M`: position (m),
#: angle (rad), rate (m/s and rad/s).
POSITION_MAX_M = 0.1
ANGLE_MAX_RAD = math.radians(1.0)
RATE_MAX = 0.1
#: The length (m) the maxima above are stated for: 2 m, Odyssey IV's (the paper's vehicle, on
#: which this controller is the baseline the split-ZOH designs are compared with), its twin's
#: and the Otter's. Other lengths get them Froude-scaled: CSAD (2.578 m) by ``s = 1.29``, the
#: 76.2 m supply vessel by 38.
REFERENCE_LENGTH_M = 2.0
#: The lever arm (m) at :data:`REFERENCE_LENGTH_M` that makes a moment cost what a force
#: does in the input weight (a moment of ``F × 1 m`` weighs like a force ``F``).
MOMENT_ARM_M = 1.0
_ANGLES = ("phi", "theta", "psi")


@dataclass(frozen=True)
class BrysonMaxima:
    """The largest acceptable excursion of each kind of variable (Bryson's rule)."""

    position: float  #: m
    angle: float  #: rad
    speed: float  #: m/s
    angular_rate: float  #: rad/s
    moment_arm: float  #: m: a moment's maximum is the force maximum times this


def bryson_maxima(length: float = REFERENCE_LENGTH_M) -> BrysonMaxima:
    """The default maxima Froude-scaled to a vehicle of ``length`` (m), ``s = L / L_ref``:
    lengths ``x s``, speeds ``x sqrt(s)``, angular rates ``/ sqrt(s)``, angles unchanged
    (Froude similarity: time ``x sqrt(s)``). At ``L_ref`` (Odyssey IV) ``s = 1`` exactly."""
    s = float(length) / REFERENCE_LENGTH_M
    root = math.sqrt(s)
    return BrysonMaxima(
        position=POSITION_MAX_M * s,
        angle=ANGLE_MAX_RAD,
        speed=RATE_MAX * root,
        angular_rate=RATE_MAX / root,
        moment_arm=MOMENT_ARM_M * s,
    )


def bryson_q(dofs: tuple[str, ...], length: float = REFERENCE_LENGTH_M) -> np.ndarray:
    """``diag(1/x_max²)`` over ``[q; q̇]`` of ``dofs`` (module docstring), with the maxima of
    :func:`bryson_maxima` at ``length`` (m)."""
    b = bryson_maxima(length)
    pos = [1.0 / (b.angle if d in _ANGLES else b.position) ** 2 for d in dofs]
    rate = [1.0 / (b.angular_rate if d in _ANGLES else b.speed) ** 2 for d in dofs]
    return np.diag(pos + rate)


def bryson_r(dofs: tuple[str, ...], force: float, length: float = REFERENCE_LENGTH_M) -> np.ndarray:
    """``diag(1/τ_max²)`` over the generalized force of ``dofs``: ``τ_max = F`` (N) for a
    force, ``F × moment_arm`` (N m) for a moment (:func:`bryson_maxima` at ``length``)."""
    arm = bryson_maxima(length).moment_arm
    return np.diag([1.0 / (force * arm if d in _ANGLES else force) ** 2 for d in dofs])


def servo_overrun(unit: Any) -> float:
    """How far (rad) a unit's delivered angle can run past its commanded ramp: the distance it
    covers at its rate limit ``ω`` within its velocity servo's time constant ``I_axial / k_v``
    (the first-order decay of the rate after the command changes), ``ω I_axial / k_v``."""
    return float(unit.rate_limit * unit.inertia_axial / unit.servo_kv)


def allocation_problem(
    model: HeldModel,
    vehicle: Any,
    sectors: tuple[tuple[str, float, float], ...] = (),
    sector_margin: float | None = None,
) -> AllocationProblem:
    """The :class:`~odyssey_sim.linear.allocation.AllocationProblem` of a held-DOF model."""
    names = {u.name for u in vehicle.azimuth_units}
    for unit_name, _, _ in sectors:
        if unit_name not in names:
            raise InputError(f"forbidden sector names no unit {unit_name!r}", "forbidden_sectors")
    unit_cols = tuple(
        np.column_stack([model.generalized(cols.Bc), model.generalized(cols.Bs)])
        for cols in model.units
    )
    d = len(model.dofs)
    fixed = (
        np.column_stack([model.generalized(c) for c in model.fixed.T])
        if model.fixed.shape[1]
        else np.zeros((d, 0))
    )
    thr = {t.name: t for t in vehicle.all_thrusters}
    unit_limits = np.array([u.max_total_thrust for u in vehicle.azimuth_units])
    fixed_limits = np.array([thr[n].max_thrust for n in model.fixed_names])
    unit_astern = np.array([u.max_total_astern for u in vehicle.azimuth_units])
    fixed_astern = np.array([thr[n].astern_limit for n in model.fixed_names])
    return AllocationProblem(
        unit_cols=unit_cols,
        fixed_cols=fixed,
        unit_limits=unit_limits,
        fixed_limits=fixed_limits,
        # None: symmetric, the ahead limits bound both signs
        unit_astern_limits=None if np.array_equal(unit_astern, unit_limits) else unit_astern,
        fixed_astern_limits=None if np.array_equal(fixed_astern, fixed_limits) else fixed_astern,
        rate_limits=np.array([u.rate_limit for u in vehicle.azimuth_units]),
        sectors=tuple(
            tuple((lo, hi) for name, lo, hi in sectors if name == u.name)
            for u in vehicle.azimuth_units
        ),
        sector_margins=np.array(
            [
                servo_overrun(u) if sector_margin is None else float(sector_margin)
                for u in vehicle.azimuth_units
            ]
        ),
    )


def _slow_to(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, design: LQRResult, cap: float
) -> tuple[float, LQRResult]:
    """``(β, design)``: the smallest ``β >= 1`` (to 0.1 %, by bisection on ``log β``) whose
    LQR with input weight ``β R`` has every closed-loop pole within ``cap`` (rad/s); ``β = 1``
    and ``design`` itself when it already has."""

    def fastest(d: LQRResult) -> float:
        return float(np.max(np.abs(d.poles)))

    if fastest(design) <= cap:
        return 1.0, design
    lo, hi = 0.0, 1.0
    best = lqr(A, B, Q, R * math.exp(hi))
    while fastest(best) > cap:
        lo, hi = hi, 2.0 * hi
        if hi > 60.0:
            raise InputError(
                f"dp-allocation: no input weight brings the vessel loop within {cap:.3g} rad/s "
                "(lag_phase_deg)",
                "lag_phase_deg",
            )
        best = lqr(A, B, Q, R * math.exp(hi))
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        trial = lqr(A, B, Q, R * math.exp(mid))
        if fastest(trial) > cap:
            lo = mid
        else:
            hi, best = mid, trial
    return math.exp(hi), best


def _room(thruster: Any, share: float, change: float, dead: bool = False) -> float:
    """How far (N, >= 0) ``thruster``'s command ``share`` may move in the direction of
    ``change`` before its limit of that sign (ahead for a positive, astern for a negative
    direction; 0 for a dead thruster)."""
    sign = math.copysign(1.0, change)
    return max(0.0, (0.0 if dead else thruster.limit_towards(sign)) - share * sign)


class DPAllocation(Controller):
    """Vessel LQR + quasi-static thrust allocation (pseudo-inverse or constrained QP)."""

    name = "dp-allocation"
    Config = DPAllocationConfig
    continuous_time = True

    def __init__(self, config: DPAllocationConfig | None = None, **options: Any) -> None:
        super().__init__(config, **options)
        c = self.config
        self.allocation = c.allocation
        self.solver = c.solver
        scale = c.bandwidth_scale
        self.update_period = control_period(c.control_rate_hz)
        self.model = held_model(self.vehicle, held_dofs_option(c.dofs, self.vehicle.held_dofs))
        # a held DOF no actuator reaches leaves T_e without a row to allocate to
        passive = check_reachable(self.model, self.vehicle.name, self.name)
        self.held_dofs = self.model.dofs
        p = 2 * len(self.held_dofs)
        self.problem = allocation_problem(
            self.model, self.vehicle, tuple(c.forbidden_sectors), c.sector_margin
        )
        #: Per differential channel (a unit's thrusters pushing apart, HeldModel.differential):
        #: its ``(d, 2)`` columns ``[t^c, t^s]``; it turns with its unit, so each step it is
        #: allocated as one more fixed column at the unit's measured angle.
        self.differential_cols = tuple(
            np.column_stack(
                [self.model.generalized(ch.columns.Bc), self.model.generalized(ch.columns.Bs)]
            )
            for ch in self.model.differential
        )
        T_e = np.hstack([self.problem.extended, *self.differential_cols])
        u_, sv, _ = np.linalg.svd(T_e)
        rank = int(np.sum(sv > 1e-9 * sv.max()))
        # U = I when the actuators span every held DOF: w is then the wrench itself
        self.basis = np.eye(T_e.shape[0]) if rank == T_e.shape[0] else u_[:, :rank]
        # every thruster counted by its larger limit (ahead or astern)
        total = float(self.problem.unit_scale.sum() + self.problem.fixed_scale.sum())
        length = self.vehicle.hull.length
        self.Q = bryson_q(self.held_dofs, length) if c.Q is None else weight_matrix(c.Q, p, "Q")
        # the input weight on w (tau = U w): tau's per-DOF weight seen through the basis
        R = self.basis.T @ bryson_r(self.held_dofs, total * scale, length) @ self.basis
        B_w = self.model.force_input @ self.basis
        found = unstabilisable_dof(self.model, self.model.A, B_w, discrete=False)
        if found is not None:
            s, dof = found
            why = "no actuator acts on it" if dof in passive else "no wrench it can make reaches it"
            raise InputError(
                f"dofs {','.join(self.held_dofs)}: {self.name} cannot stabilise vehicle "
                f"{self.vehicle.name!r}: the mode at s = {s.real:.3g}{s.imag:+.3g}j (mostly "
                f"{dof}) is unstable and {why} (PBH test)",
                "dofs",
            )
        self.lqr: LQRResult = lqr(self.model.A, B_w, self.Q, R)
        #: The factor (>= 1) the input weight was raised by to respect the thrust lag.
        self.lag_factor = 1.0
        lag = max((t.time_constant for t in self.vehicle.all_thrusters), default=0.0)
        if lag > 0.0 and c.lag_phase_deg < 90.0:
            # no input weight slows a mode below the plant's own (as R grows the poles go to
            # the open-loop ones, mirrored): a passive hydrostatic pitch faster than the bound
            # (CSAD's, the semi-submersible's roll) bounds nothing, it is the plant's
            own = float(np.max(np.abs(np.linalg.eigvals(self.model.A))))
            cap = max(math.tan(math.radians(c.lag_phase_deg)) / lag, own * (1.0 + 1e-9))
            self.lag_factor, self.lqr = _slow_to(self.model.A, B_w, self.Q, R, self.lqr, cap)
        self.K = self.lqr.K
        #: Gain on the integral state ``z = ∫ Uᵀ q dt`` (zero without integral action), and the
        #: integral time (s) it was designed with (``None`` without).
        self.K_i = np.zeros((rank, rank))
        self.integral_time: float | None = None
        if c.integral:
            self.integral_time, self.lqr = self._integral_design(
                B_w, R * self.lag_factor, c.integral_time
            )
            self.K_i, self.K = self.lqr.K[:, :rank], self.lqr.K[:, rank:]
        #: Largest closed-loop pole magnitude (rad/s): the vessel loop's bandwidth.
        self.vessel_bandwidth = float(np.max(np.abs(self.lqr.poles)))
        #: Per held DOF, the largest positive and negative generalized force the actuators
        #: can make (N or N m, both > 0): the bounds of the integral action's share of the
        #: wrench (anti-windup).
        self.reach, self.reach_negative = self._reach(T_e)
        self._z = np.zeros(rank)
        #: Wrench-error normalisation of the QP: the actuators' reach per DOF.
        self.tau_scale = np.maximum(np.abs(T_e).max(axis=1) * total, 1e-9)
        self.weights = QPWeights()
        self.unit_names = tuple(u.name for u in self.vehicle.azimuth_units)
        self.steady_unit_rates = {name: 0.0 for name in self.unit_names}
        self._thrusts = np.zeros(len(self.unit_names))
        #: The allocation problem of the intact vehicle; ``problem`` loses what fails when the
        #: controller is told (:meth:`on_fault`).
        self.nominal_problem = self.problem
        self._dead: set[str] = set()
        self._stuck: dict[int, float] = {}

    # ---- integral action ----
    def _integral_design(
        self, B_w: np.ndarray, R: np.ndarray, integral_time: float | None
    ) -> tuple[float, LQRResult]:
        """``(T_i, design)``: the LQR of ``[z; q; q̇]`` with ``ż = Uᵀ q`` — the position error
        integrated along each wrench direction the actuators make (``U``, the basis of ``w``;
        ``Uᵀ = I`` when they span every held DOF, and a DOF no actuator reaches gets no
        integral: nothing could drive its integral to zero) — the integral weighted as the
        Bryson maximum held for ``T_i`` (``Q_z = Uᵀ Q_qq U / T_i²``); default ``T_i = 10 /
        ω_n``, ``ω_n`` the slowest pole magnitude of the design without integral (Fossen's PID
        rule ``K_i = ω_n K_p / 10``: the integral acts a decade below the loop)."""
        d = len(self.held_dofs)
        U = self.basis
        r = U.shape[1]
        t_i = (
            10.0 / float(np.min(np.abs(self.lqr.poles)))
            if integral_time is None
            else float(integral_time)
        )
        A_a = np.zeros((r + 2 * d, r + 2 * d))
        A_a[:r, r : r + d] = U.T
        A_a[r:, r:] = self.model.A
        B_a = np.vstack([np.zeros((r, B_w.shape[1])), B_w])
        Q_a = np.zeros((r + 2 * d, r + 2 * d))
        Q_a[:r, :r] = U.T @ self.Q[:d, :d] @ U / t_i**2
        Q_a[r:, r:] = self.Q
        try:
            return t_i, lqr(A_a, B_a, Q_a, R)
        except InputError as exc:  # e.g. a held DOF the actuators barely reach
            raise InputError(
                f"integral: vehicle {self.vehicle.name!r} cannot integrate the error of dofs "
                f"{','.join(self.held_dofs)} ({exc}); set integral=false",
                "integral",
            ) from None

    def _reach(self, T_e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per held DOF, ``(positive, negative)``: ``Σ`` over the actuators of their largest
        contribution of that sign. A unit turns to either sign: ``|(t^c, t^s)|`` times its
        larger limit, and so a differential channel. A fixed thruster with column ``t``
        pushes with ``f_max`` along its direction and ``f_ast`` against it: ``t f_max`` or
        ``-t f_ast``, whichever has the sign (``|t| f_max`` both ways when symmetric)."""
        p = self.problem
        k = p.k
        scale = p.unit_scale
        units = np.hypot(T_e[:, 0 : 2 * k : 2], T_e[:, 1 : 2 * k : 2]) @ scale
        diff = sum(
            (
                np.hypot(cols[:, 0], cols[:, 1]) * scale[ch.unit]
                for ch, cols in zip(self.model.differential, self.differential_cols, strict=True)
            ),
            np.zeros(T_e.shape[0]),
        )
        if p.fixed_astern_limits is None:
            fixed = np.abs(p.fixed_cols) @ p.fixed_limits
            both = np.maximum(units + fixed + diff, 1e-12)
            return both, both
        along, against = np.maximum(p.fixed_cols, 0.0), np.maximum(-p.fixed_cols, 0.0)
        positive = along @ p.fixed_limits + against @ p.fixed_astern
        negative = along @ p.fixed_astern + against @ p.fixed_limits
        return (
            np.maximum(units + positive + diff, 1e-12),
            np.maximum(units + negative + diff, 1e-12),
        )

    def _integrate(self, q: np.ndarray) -> None:
        """``z += Uᵀ q dt``, then shrunk so that the integral's wrench ``-U K_i z`` stays within
        :attr:`reach` (:attr:`reach_negative` where it is negative) on every DOF (the
        integrator cannot ask for more than the actuators make: no wind-up while the
        allocation saturates)."""
        self._z = self._z + (self.basis.T @ q) * self.update_period
        w = -(self.basis @ (self.K_i @ self._z))
        over = float(np.max(np.where(w >= 0.0, w / self.reach, -w / self.reach_negative)))
        if over > 1.0:
            self._z = self._z / over

    # ---- end of the integral action ----

    def reset(self, measurement: Measurement) -> None:
        self._z = np.zeros(self.basis.shape[1])
        self._thrusts = np.zeros(len(self.unit_names))
        self.problem = self.nominal_problem
        self._dead, self._stuck = set(), {}

    # ---- failure awareness ----
    def on_fault(self, fault: Any, t: float, angle: float | None) -> None:
        """Told of an actuator fault (:mod:`odyssey_sim.closed_loop.faults`) at ``t`` (s): a
        dead thruster leaves the allocation (its unit's thrust limit drops by its share, a
        unit without a live thruster loses its columns; a dead fixed thruster its column), a
        stuck unit keeps ``angle`` (rad): its turn is bounded to 0 in the QP, and the
        pseudo-inverse gives it the part of its force along that angle."""
        p = self.problem
        units = self.vehicle.azimuth_units
        if fault.kind == "stuck":
            j = self.unit_names.index(fault.actuator)
            self._stuck[j] = float(angle)
            rates = p.rate_limits.copy()
            rates[j] = 0.0
            self.problem = dataclasses.replace(p, rate_limits=rates)
            return
        if fault.actuator in self.unit_names:
            unit = units[self.unit_names.index(fault.actuator)]
            self._dead.update(t_.name for t_ in unit.thrusters)
        else:
            self._dead.add(fault.actuator)
        unit_cols, limits = list(p.unit_cols), p.unit_limits.copy()
        astern = None if p.unit_astern_limits is None else p.unit_astern_limits.copy()
        for j, u in enumerate(units):
            alive = [t_ for t_ in u.thrusters if t_.name not in self._dead]
            live = sum(t_.max_thrust for t_ in alive)
            limits[j] = min(limits[j], live)
            if astern is not None:
                astern[j] = min(astern[j], sum(t_.astern_limit for t_ in alive))
            if live == 0.0:
                unit_cols[j] = np.zeros_like(unit_cols[j])
        fixed_cols, fixed_limits = p.fixed_cols.copy(), p.fixed_limits.copy()
        fixed_astern = None if p.fixed_astern_limits is None else p.fixed_astern_limits.copy()
        for i, name in enumerate(self.model.fixed_names):
            if name in self._dead:
                fixed_cols[:, i] = 0.0
                fixed_limits[i] = 0.0
                if fixed_astern is not None:
                    fixed_astern[i] = 0.0
        self.problem = dataclasses.replace(
            p,
            unit_cols=tuple(unit_cols),
            unit_limits=limits,
            unit_astern_limits=astern,
            fixed_cols=fixed_cols,
            fixed_limits=fixed_limits,
            fixed_astern_limits=fixed_astern,
        )

    def _split(self, unit: Any, total: float) -> tuple[float, ...]:
        """A unit's thrust shared by its thrusters (by the live ones, in proportion to their
        limits of the thrust's sign, once told some are dead)."""
        if not self._dead or not any(t_.name in self._dead for t_ in unit.thrusters):
            return equal_split(unit, total)
        sign = 1.0 if total >= 0.0 else -1.0
        live = [0.0 if t_.name in self._dead else t_.limit_towards(sign) for t_ in unit.thrusters]
        cap = sum(live)
        return tuple(0.0 if cap == 0.0 else total * m / cap for m in live)

    # ---- end of the failure awareness ----

    def wrench(self, state: np.ndarray) -> np.ndarray:
        """The vessel loop's generalized force ``τ = -U (K x + K_i z)`` on the held DOFs (``z``
        the integral state, zero without integral action)."""
        x = np.asarray(state, dtype=float)
        if self.integral_time is None:
            return self.basis @ -(self.K @ x)
        return self.basis @ -(self.K @ x + self.K_i @ self._z)

    # ---- differential thrust within a unit ----
    def _step_problem(self, angles: np.ndarray) -> AllocationProblem:
        """The allocation problem of this step: the differential channels as fixed columns at
        their units' measured angles (their turn within the step neglected, as the trust
        region bounds it), limited both ways by their unit's total (larger) thrust limit
        (:meth:`_with_differential` keeps each thruster within its own)."""
        if not self.differential_cols:
            return self.problem
        p = self.problem
        diff = self.model.differential
        cols = [
            c[:, 0] * math.cos(angles[ch.unit]) + c[:, 1] * math.sin(angles[ch.unit])
            for ch, c in zip(diff, self.differential_cols, strict=True)
        ]
        bounds = [p.unit_scale[ch.unit] for ch in diff]
        astern = p.fixed_astern_limits
        return dataclasses.replace(
            p,
            fixed_cols=np.column_stack([p.fixed_cols, *cols]),
            fixed_limits=np.concatenate([p.fixed_limits, bounds]),
            fixed_astern_limits=None if astern is None else np.concatenate([astern, bounds]),
        )

    def _with_differential(
        self, shares: dict[str, tuple[float, ...]], levels: np.ndarray
    ) -> dict[str, tuple[float, ...]]:
        """Each unit's thruster commands (N): ``shares`` (its level split) plus its
        differential levels (after the fixed ones in ``levels``), each shrunk so that every
        thruster stays within its own limit of the sign it moves to (0 for a thruster known
        dead)."""
        units = self.vehicle.azimuth_units
        dead = self._dead
        first = len(self.unit_names) + len(self.model.fixed_names)
        out = dict(shares)
        for c, ch in enumerate(self.model.differential):
            unit = units[ch.unit]
            level = float(levels[first + c])
            base = out[unit.name]
            room = min(
                _room(t, s, v * level, t.name in dead) / abs(v)
                for s, v, t in zip(base, ch.split, unit.thrusters, strict=True)
                if v != 0.0
            )
            level = math.copysign(min(abs(level), room), level)
            out[unit.name] = tuple(s + v * level for s, v in zip(base, ch.split, strict=True))
        return out

    # ---- end of the differential thrust ----

    def update(self, measurement: Measurement) -> PlantCommand:
        state = held_state(measurement, self.held_dofs)
        tau = self.wrench(state)
        if self.integral_time is not None:
            self._integrate(np.asarray(state[: len(self.held_dofs)], dtype=float))
        angles = np.array([measurement.unit_angles[n] for n in self.unit_names])
        k = len(self.unit_names)
        problem = self._step_problem(angles)
        if self.allocation == "qp":
            levels, dalpha = constrained(
                problem,
                tau,
                angles,
                self._thrusts,
                self.update_period,
                weights=self.weights,
                solver=self.solver,
                tau_scale=self.tau_scale,
                trust_region=self.config.trust_region,
            )
            rates = dalpha / self.update_period
            refs = angles
        else:
            mags, targets = pseudo_inverse(problem, tau)
            levels = mags.copy()
            refs = np.empty(k)
            for j in range(k):
                if j in self._stuck:  # told: the force's part along the stuck angle
                    refs[j] = angles[j]
                    levels[j] = mags[j] * math.cos(targets[j] - self._stuck[j])
                    continue
                if mags[j] <= TURN_DEADBAND * self.problem.unit_scale[j]:
                    refs[j] = angles[j]  # a vanishing force has no direction: hold
                    continue
                # the nearer of α* and α* + π (thrust reversed), unwrapped next to the unit
                d = (targets[j] - angles[j] + math.pi) % (2 * math.pi) - math.pi
                if abs(d) > 0.5 * math.pi:
                    d -= math.copysign(math.pi, d)
                    levels[j] = -levels[j]
                refs[j] = angles[j] + d
            levels = problem.clip(levels)
            rates = np.zeros(k)
        self._thrusts = levels[:k].copy()
        units = {
            u.name: UnitCommand(
                thrust=self._split(u, float(levels[j])), rate=float(rates[j]), angle=float(refs[j])
            )
            for j, u in enumerate(self.vehicle.azimuth_units)
        }
        if self.differential_cols:
            thrusts = self._with_differential({n: c.thrust for n, c in units.items()}, levels)
            units = {n: dataclasses.replace(c, thrust=thrusts[n]) for n, c in units.items()}
        fixed_levels = levels[k : k + len(self.model.fixed_names)]
        fixed = {n: float(f) for n, f in zip(self.model.fixed_names, fixed_levels, strict=True)}
        return PlantCommand(units=units, fixed=fixed)

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "vessel_bandwidth_rad_s": self.vessel_bandwidth,
            "vessel_poles": [[float(p.real), float(p.imag)] for p in self.lqr.poles],
            "wrench_basis_rank": int(self.basis.shape[1]),
            "integral_time_s": self.integral_time,
        }
