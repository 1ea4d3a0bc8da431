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
Default weights are Bryson's: ``Q_ii = 1/x_max²`` with 0.1 m for positions, 1° for angles,
0.1 m/s (rad/s) for rates, and ``r = 1/F²``, ``F`` the sum of every thruster's limit (N);
``bandwidth_scale = s`` divides ``r`` by ``s²`` (faster vessel loop). No integral action (the
split-ZOH design has none either). ``vessel_bandwidth_rad_s`` is the largest closed-loop pole
magnitude of this design (rad/s).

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

#: Bryson maxima of the default vessel weights: position (m), angle (rad), rate.
POSITION_MAX_M = 0.1
ANGLE_MAX_RAD = math.radians(1.0)
RATE_MAX = 0.1
_ANGLES = ("phi", "theta", "psi")


def bryson_q(dofs: tuple[str, ...]) -> np.ndarray:
    """``diag(1/x_max²)`` over ``[q; q̇]`` of ``dofs`` (module docstring)."""
    pos = [1.0 / (ANGLE_MAX_RAD if d in _ANGLES else POSITION_MAX_M) ** 2 for d in dofs]
    return np.diag(pos + [1.0 / RATE_MAX**2] * len(dofs))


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
    return AllocationProblem(
        unit_cols=unit_cols,
        fixed_cols=fixed,
        unit_limits=np.array([u.max_total_thrust for u in vehicle.azimuth_units]),
        fixed_limits=np.array([thr[n].max_thrust for n in model.fixed_names]),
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
        total = float(self.problem.unit_limits.sum() + self.problem.fixed_limits.sum())
        self.Q = bryson_q(self.held_dofs) if c.Q is None else weight_matrix(c.Q, p, "Q")
        R = np.eye(rank) / (total * scale) ** 2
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
        self.K = self.lqr.K
        #: Largest closed-loop pole magnitude (rad/s): the vessel loop's bandwidth.
        self.vessel_bandwidth = float(np.max(np.abs(self.lqr.poles)))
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

    def reset(self, measurement: Measurement) -> None:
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
        for j, u in enumerate(units):
            live = sum(t_.max_thrust for t_ in u.thrusters if t_.name not in self._dead)
            limits[j] = min(limits[j], live)
            if live == 0.0:
                unit_cols[j] = np.zeros_like(unit_cols[j])
        fixed_cols, fixed_limits = p.fixed_cols.copy(), p.fixed_limits.copy()
        for i, name in enumerate(self.model.fixed_names):
            if name in self._dead:
                fixed_cols[:, i] = 0.0
                fixed_limits[i] = 0.0
        self.problem = dataclasses.replace(
            p,
            unit_cols=tuple(unit_cols),
            unit_limits=limits,
            fixed_cols=fixed_cols,
            fixed_limits=fixed_limits,
        )

    def _split(self, unit: Any, total: float) -> tuple[float, ...]:
        """A unit's thrust shared by its thrusters (by the live ones, in proportion to their
        limits, once told some are dead)."""
        if not self._dead or not any(t_.name in self._dead for t_ in unit.thrusters):
            return equal_split(unit, total)
        live = [0.0 if t_.name in self._dead else t_.max_thrust for t_ in unit.thrusters]
        cap = sum(live)
        return tuple(0.0 if cap == 0.0 else total * m / cap for m in live)

    # ---- end of the failure awareness ----

    def wrench(self, state: np.ndarray) -> np.ndarray:
        """The vessel loop's generalized force ``τ = -U K x`` on the held DOFs."""
        return self.basis @ -(self.K @ np.asarray(state, dtype=float))

    # ---- differential thrust within a unit ----
    def _step_problem(self, angles: np.ndarray) -> AllocationProblem:
        """The allocation problem of this step: the differential channels as fixed columns at
        their units' measured angles (their turn within the step neglected, as the trust
        region bounds it), limited by their unit's total thrust."""
        if not self.differential_cols:
            return self.problem
        diff = self.model.differential
        cols = [
            c[:, 0] * math.cos(angles[ch.unit]) + c[:, 1] * math.sin(angles[ch.unit])
            for ch, c in zip(diff, self.differential_cols, strict=True)
        ]
        return dataclasses.replace(
            self.problem,
            fixed_cols=np.column_stack([self.problem.fixed_cols, *cols]),
            fixed_limits=np.concatenate(
                [self.problem.fixed_limits, [self.problem.unit_limits[ch.unit] for ch in diff]]
            ),
        )

    def _with_differential(
        self, shares: dict[str, tuple[float, ...]], levels: np.ndarray
    ) -> dict[str, tuple[float, ...]]:
        """Each unit's thruster commands (N): ``shares`` (its level split) plus its
        differential levels (after the fixed ones in ``levels``), each shrunk so that every
        thruster stays within its own limit (0 for a thruster known dead)."""
        units = self.vehicle.azimuth_units
        dead = self._dead
        first = len(self.unit_names) + len(self.model.fixed_names)
        out = dict(shares)
        for c, ch in enumerate(self.model.differential):
            unit = units[ch.unit]
            level = float(levels[first + c])
            base = out[unit.name]
            room = min(
                max(
                    0.0,
                    (0.0 if t.name in dead else t.max_thrust) - s * math.copysign(1.0, v * level),
                )
                / abs(v)
                for s, v, t in zip(base, ch.split, unit.thrusters, strict=True)
                if v != 0.0
            )
            level = math.copysign(min(abs(level), room), level)
            out[unit.name] = tuple(s + v * level for s, v in zip(base, ch.split, strict=True))
        return out

    # ---- end of the differential thrust ----

    def update(self, measurement: Measurement) -> PlantCommand:
        tau = self.wrench(held_state(measurement, self.held_dofs))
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
                if mags[j] <= TURN_DEADBAND * self.problem.unit_limits[j]:
                    refs[j] = angles[j]  # a vanishing force has no direction: hold
                    continue
                # the nearer of α* and α* + π (thrust reversed), unwrapped next to the unit
                d = (targets[j] - angles[j] + math.pi) % (2 * math.pi) - math.pi
                if abs(d) > 0.5 * math.pi:
                    d -= math.copysign(math.pi, d)
                    levels[j] = -levels[j]
                refs[j] = angles[j] + d
            limits = np.concatenate([problem.unit_limits, problem.fixed_limits])
            levels = np.clip(levels, -limits, limits)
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
        }
