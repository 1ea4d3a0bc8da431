"""Split-ZOH / sequential-linearization discrete LQR (paper §3-4, eqs. 5-8, Fig. 4).

Azimuth trajectory
------------------
The assembly turns at the constant rate ``ω = 2π / Δt`` (one turn per cycle ``Δt``, s). The
controller commands the ramp ``PlantCommand(assembly_angle = α_ref(t), assembly_rate = ω)``
at every update, so the drive's position loop phase-locks the assembly to

    α_ref(t) = α_lock + ω (t - t_0),      α_lock ≡ α_0 (mod 2π), nearest the measured angle.

Phase ``α_0`` (rad, the azimuth at each sampling instant ``t_k``):

* ``phase="centered"`` (default): ``α_0 = -π/n``, so sub-interval ``i`` (1-based) is centred on
  the axis ``(i-1)·2π/n`` — for n = 4 the thrust of ``u_1, u_2, u_3, u_4`` points on average
  along ``+U, +V, -U, -V``, the quarters of the paper's eq. 6;
* ``phase="start"``: ``α_0 = 0``, sub-interval ``i`` *starts* on the axis ``(i-1)·2π/n``.

Option ``sweep_amplitude = ᾱ`` (rad, 0 < ᾱ <= π): the hard-limited sweep of §4,
``α(t) = ᾱ cos(2π (t - t_k) / Δt)``; the controller is then called at its control rate
(``control_rate_hz``, default 500 Hz) to stream the angle reference ``ᾱ cos(·)`` with the rate
feed-forward ``-ᾱ ω sin(·)``.

Discrete design
---------------
Each cycle is split into ``n`` even sub-intervals of ``Δt/n``; the thrust level ``u_i`` (N,
signed, along the assembly direction) is held over sub-interval ``i``. With
``b(α) = B_c cos α + B_s sin α`` (``B_c``, ``B_s`` the ``u_U``, ``u_V`` columns of the hover
model's ``B``) the exact cycle map is ``x[k+1] = Φ x[k] + Γ u[k]``,
``Γ_i = ∫_{sub-interval i} e^{A(Δt-s)} b(α(s)) ds``:

* ``design="exact"`` (default): the direction keeps turning inside each sub-interval —
  :func:`odyssey_sim.linear.discretize.rotating_zoh_constant_rate` (or
  :func:`~odyssey_sim.linear.discretize.rotating_zoh` for the sweep);
* ``design="quarter"``: the paper's approximation (eq. 6): sub-interval ``i`` uses the fixed
  direction of its axis ``(i-1)·2π/n`` (for the sweep: ``α`` at the sub-interval's midpoint),
  through :func:`~odyssey_sim.linear.discretize.split_zoh`.

The plant is augmented with the delay state ``x_7[k+1] = u_n[k]`` and the eq. 8 cost
(:func:`odyssey_sim.linear.design.thrust_change_penalty`, weights ``a`` on levels and ``b``
on changes, 1/N²), and ``u[k] = -K [x[k]; x_7[k]]`` comes from
:func:`odyssey_sim.linear.design.dlqr`. The controller tracks ``x_7`` itself (the last *commanded*
level of the previous cycle, after clipping each level to ``±F_max``, ``F_max`` = the
unit's total thrust).

Timing: with ``update_period = Δt/n`` the runner calls :meth:`SplitZOH.update` at
``t_0 + j Δt/n``; call ``j`` applies ``u_{(j mod n) + 1}`` and, when ``j mod n = 0``, first
recomputes ``u[k]`` from the measured state. No computation delay (as in the paper). The
design neglects the plant's 68 ms thrust lag and the drive's phase-locking transient, as the
paper neglects jet dynamics; their effect is measured in ``tests/test_paper_findings.py``.

k azimuth units
---------------
A vehicle with ``k`` units (``odyssey4-twin``: two; a DP vessel: six) gives each unit its own
azimuth trajectory of the same cycle, offset by a phase ``φ_j`` (rad): the spin
``α_j(t) = α_0 + φ_j + ω t``, the sweep ``α_j(t) = ᾱ cos(ω t + φ_j)``. ``phases`` sets every
``φ_j``; by default they are ``φ_j = j · stagger`` with ``stagger = π/k``: with reversible
thrust a unit at ``α + π`` is the unit at ``α`` with its sign flipped, so spreading the units
evenly over a *half* turn is the even spread of their directions (for two units: always
orthogonal). The lifted model (:func:`odyssey_sim.linear.lifted.lifted_cycle_model`) stacks
every unit's n levels, then one level per cycle for each fixed thruster that acts on the held
DOFs (none on the paper's vertical plane: the cross-body pair pushes sideways); eq. 8 applies
per unit with one delay state per unit
(:func:`odyssey_sim.linear.lifted.stacked_thrust_change_penalty`). For one unit this is the
paper's design above, to the bit.

Defaults are the paper's Fig. 4 values: ``Δt = 1.0 s``, ``Q = diag(1e4, 1e4, 1e5, 1e-4, 1e-4,
1e-4)``, ``a = 1e-4``, ``b = 1e-2``, ``n = 4``.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from odyssey_sim.controllers.configs import (
    DESIGNS,
    FIG4_Q,
    MAX_CYCLE_S,
    MAX_SUBINTERVALS,
    MAX_WEIGHT,
    PHASES,
    SplitZOHConfig,
)
from odyssey_sim.controllers.dp_allocation import bryson_q
from odyssey_sim.controllers.held_state import held_state

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import (
    Controller,
    Measurement,
    PlantCommand,
    UnitCommand,
    control_period,
    equal_split,
)
from odyssey_sim.linear.design import AugmentedDesign, LQRResult, dlqr
from odyssey_sim.linear.lag import lag_state_update, lagged_rotating_zoh
from odyssey_sim.linear.lifted import (
    Azimuth,
    HeldModel,
    held_dofs_option,
    held_model,
    lifted_cycle_model,
    stacked_thrust_change_penalty,
)
from odyssey_sim.validation import (
    boolean,
    choice,
    finite_vector,
    integer,
    positive_number,
    real_number,
    weight_matrix,
)
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.vehicles.spec import Thruster, VehicleSpec


def _validate_n(n: object) -> int:
    return integer(n, "n", low=1, high=MAX_SUBINTERVALS, allow_integral_float=True)


def unit_phases(
    k: int, phases: ArrayLike | None = None, stagger: float | None = None
) -> tuple[float, ...]:
    """Each unit's phase offset ``φ_j`` (rad): ``phases`` as given, else ``j · stagger``
    (default ``stagger = π/k``)."""
    if phases is not None:
        return finite_vector(phases, "phases", k)
    step = math.pi / k if stagger is None else real_number(stagger, "stagger")
    return tuple(j * step for j in range(k))


def azimuths(
    cycle: float,
    n: int,
    phases: tuple[float, ...],
    *,
    phase: str = "centered",
    sweep_amplitude: float | None = None,
) -> tuple[Azimuth, ...]:
    """Every unit's :class:`~odyssey_sim.linear.lifted.Azimuth` of the design."""
    if sweep_amplitude is not None:
        return tuple(
            Azimuth("sweep", cycle, amplitude=sweep_amplitude, phase=phi) for phi in phases
        )
    alpha0 = -math.pi / n if phase == "centered" else 0.0
    # phi = 0 adds nothing: the one-unit angles keep their bits
    return tuple(
        Azimuth("spin", cycle, alpha0=alpha0 + phi if phi else alpha0, axis0=phi) for phi in phases
    )


def cycle_model(
    cycle: float,
    n: int,
    *,
    design: str = "exact",
    phase: str = "centered",
    sweep_amplitude: float | None = None,
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
    phases: ArrayLike | None = None,
    stagger: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(Φ, Γ)`` (p×p, p×(k n + m_f)) of one cycle for the chosen design (module docstring)."""
    choice(design, "design", DESIGNS)
    choice(phase, "phase", PHASES)
    spec = get_vehicle(vehicle)
    model = held_model(spec)
    k = len(model.units)
    az = azimuths(
        cycle, n, unit_phases(k, phases, stagger), phase=phase, sweep_amplitude=sweep_amplitude
    )
    return lifted_cycle_model(model.A, model.units, az, n, model.fixed, design=design)


# ---- issue 11: defaults that depend on the vehicle ------------------------------------------
#: Fraction of a unit's rate limit the default spin may use: the drive's phase lock adds
#: ``k_p (α_ref - α)`` on top of ``ω``, and with no headroom it saturates and loses the lock
#: (CSAD, limit 2 rad/s: at ω/limit = 0.90 the lock error reached 0.8 rad, at 0.79 it stayed
#: below 1e-4 rad; docs/findings.md "Time-scale separation").
SPIN_HEADROOM = 0.8
#: Default cycles are multiples of this (s), so they print exactly.
CYCLE_STEP_S = 0.5


def default_cycle(vehicle: VehicleSpec, paper_cycle: float = 1.0) -> float:
    """The default cycle Δt (s): the paper's 1 s, or the shortest multiple of 0.5 s whose spin
    ``2π/Δt`` stays within :data:`SPIN_HEADROOM` of every unit's rate limit."""
    slowest = min(u.rate_limit for u in vehicle.azimuth_units)
    needed = 2.0 * math.pi / (SPIN_HEADROOM * slowest)
    return max(paper_cycle, CYCLE_STEP_S * math.ceil(needed / CYCLE_STEP_S - 1e-9))


def default_weights(dofs: tuple[str, ...], vehicle: VehicleSpec) -> tuple[Any, float, float]:
    """``(Q diagonal, a, b)``: Fig. 4's on the paper's vertical plane; on any other DOFs the
    Bryson state weight of ``dp-allocation``
    (:func:`odyssey_sim.controllers.dp_allocation.bryson_q`, so the two designs weigh the state
    alike) and ``a = b = 1/F²``, ``F`` the largest unit thrust (N)."""
    if tuple(dofs) == ("X", "Z", "theta"):
        return FIG4_Q, 1e-4, 1e-2
    force = max(u.max_total_thrust for u in vehicle.azimuth_units)
    return np.diag(bryson_q(tuple(dofs))), 1.0 / force**2, 1.0 / force**2


# ---- end issue 11 ---------------------------------------------------------------------------


class SplitZOH(Controller):
    """Sequential-linearization discrete LQR with constantly turning (or sweeping) units.

    Parameters
    ----------
    cycle : cycle time Δt (s, > 0), one unit turn. Default 1.0 (Fig. 4).
    n : sub-intervals (thrust levels) per cycle and unit, integer >= 1. Default 4.
    Q : 6-vector (diagonal) or 6×6 weight on the held DOFs' ``[q; q̇]``
        (``[X, Z, theta, Xdot, Zdot, thetadot]`` for the paper's vehicle).
    a : weight on each thrust level (1/N², > 0). b : weight on thrust changes (1/N², >= 0).
    design : ``"exact"`` (rotating-thrust discretization) or ``"quarter"`` (paper eq. 6).
    phase : ``"centered"`` or ``"start"`` (see the module docstring).
    sweep_amplitude : ``None`` (constant rate) or ᾱ (rad) for the sweep ``ᾱ cos(2πt/Δt)``.
    penalty_form : ``"literal"`` or ``"printed"`` eq. 8 matrices (same gain).
    vehicle : the vehicle of the design model.
    force_limit : clip of each unit level (N), default each unit's total thrust (a fixed
        thruster is clipped at its own limit).
    lag_compensation : **not in the paper** (default off). The thrusters' first-order force lag
        ``tau`` (the unit thrusters' ``time_constant``) delays each level by about ``tau``, while
        the thrust direction keeps turning at ``omega``: the force arrives ``omega tau`` (24° at
        Δt = 1 s) past the direction the design assumed. With compensation each unit is
        phase-locked ``omega tau`` *behind* the design's azimuth, so the lagged force points
        where the design expects it (a delay approximation of the lag; constant spin only).
    lag_in_design : **not in the paper** (default off, so Fig. 4 stays the paper's design).
        The design model carries the thrusters' first-order force lag as a state ``f``
        (:func:`odyssey_sim.linear.lag.lagged_rotating_zoh`, exact): ``z = [x; f]``,
        ``u[k] = -K [x; f; x_d]``; the controller tracks ``f`` from its own levels
        (``f[k+1] = e^{-Δt/τ} f[k] + g·u[k]``, :func:`~odyssey_sim.linear.lag.lag_state_update`).
        One unit, constant spin, exact design only.
    stagger, phases : the units' phase offsets ``φ_j`` (module docstring).

    Every design is also checked on the exact rotating model (with and without the thrust
    lag): ``describe()["exact_model_spectral_radius"]`` and ``["lagged_model_spectral_radius"]``,
    and a :class:`UserWarning` when the gain is unstable on the exact rotating model (e.g.
    ``design="quarter", phase="start"``).
    """

    name = "split-zoh"
    Config = SplitZOHConfig

    def __init__(self, config: SplitZOHConfig | None = None, **options: Any) -> None:
        super().__init__(config, **options)
        c = self.config
        if not self.vehicle.azimuth_units:
            raise InputError(
                f"controller {self.name!r} needs an azimuth unit; vehicle "
                f"{self.vehicle.name!r} has none"
            )
        self.units = self.vehicle.azimuth_units
        #: The first (for the paper's vehicle: the only) unit.
        self.unit = self.units[0]
        self.cycle = (
            default_cycle(self.vehicle)
            if c.cycle is None
            else real_number(c.cycle, "cycle", low=0.0, low_open=True, high=MAX_CYCLE_S)
        )
        self.cycle_s = self.cycle
        lag_compensation = boolean(c.lag_compensation, "lag_compensation")
        sweep_amplitude = c.sweep_amplitude
        if lag_compensation and sweep_amplitude is not None:
            raise InputError("lag_compensation applies to the constant spin, not to the sweep")
        self.n = _validate_n(c.n)
        # issue 11: the held DOFs (option dofs) and their weights
        self.model: HeldModel = held_model(
            self.vehicle, held_dofs_option(c.dofs, self.vehicle.held_dofs)
        )
        Q0, a0, b0 = default_weights(self.model.dofs, self.vehicle)
        self.Q = weight_matrix(Q0 if c.Q is None else c.Q, 2 * len(self.model.dofs), "Q")
        self.a = real_number(
            a0 if c.a is None else c.a, "a", low=0.0, low_open=True, high=MAX_WEIGHT
        )
        self.b = real_number(b0 if c.b is None else c.b, "b", low=0.0, high=MAX_WEIGHT)
        if sweep_amplitude is not None:
            sweep_amplitude = positive_number(sweep_amplitude, "sweep_amplitude")
            if sweep_amplitude > math.pi:
                raise InputError(
                    f"sweep_amplitude must be a finite number in (0, 3.14159], got "
                    f"{sweep_amplitude!r}",
                    "sweep_amplitude",
                )
        self.sweep_amplitude = sweep_amplitude
        self.design_model = choice(c.design, "design", DESIGNS)
        self.phase = choice(c.phase, "phase", PHASES)
        k = len(self.units)
        self.phases = unit_phases(k, c.phases, c.stagger)
        if c.force_limit is None:
            self.unit_limits = np.array([u.max_total_thrust for u in self.units])
        else:
            self.unit_limits = np.full(k, positive_number(c.force_limit, "force_limit"))
        #: Clip of the first unit's levels (N): the paper's single ``F_max``.
        self.force_limit = float(self.unit_limits[0])
        self.omega = 2.0 * math.pi / self.cycle
        self.lag_compensation = lag_compensation
        lags = [self.omega * u.thrusters[0].time_constant for u in self.units]
        #: Azimuth lag of each unit's lock behind its design azimuth (rad), ``omega tau``.
        self.phase_lags = tuple(lag if lag_compensation else 0.0 for lag in lags)
        self.phase_lag = self.phase_lags[0]
        self.held_dofs = self.model.dofs
        self.fixed_names = self.model.fixed_names
        self.azimuths = azimuths(
            self.cycle, self.n, self.phases, phase=self.phase, sweep_amplitude=sweep_amplitude
        )
        self.alpha0 = sweep_amplitude if sweep_amplitude is not None else self.azimuths[0].alpha0
        self.Phi, self.Gamma = lifted_cycle_model(
            self.model.A,
            self.model.units,
            self.azimuths,
            self.n,
            self.model.fixed,
            design=self.design_model,
        )
        # ---- lag in the design (issue 12) -------------------------------------------------
        self.lag_in_design = boolean(c.lag_in_design, "lag_in_design")
        self._lag_a, self._lag_g = 0.0, np.zeros(0)
        Q_design = self.Q
        if self.lag_in_design:
            self.Phi, self.Gamma, self._lag_a, self._lag_g = self._lagged_model()
            Q_design = np.zeros((self.Phi.shape[0],) * 2)
            Q_design[:6, :6] = self.Q  # no weight on the force state itself
        #: Rows of the design state beyond the held DOFs' (1 with the lag in the design).
        self.lag_states = self.Phi.shape[0] - self.Q.shape[0]
        # ---- end lag in the design ------------------------------------------------------------
        self.augmented: AugmentedDesign = stacked_thrust_change_penalty(
            self.Phi, self.Gamma, Q_design, self.a, self.b, k, self.n, form=c.penalty_form
        )
        aug = self.augmented
        self.lqr: LQRResult = dlqr(aug.Phi, aug.Gamma, aug.Q, aug.R, aug.N)
        self.K = self.lqr.K
        self.exact_model_radius, self.lagged_model_radius = self._check_on_exact_models(
            c.penalty_form
        )
        if self.exact_model_radius >= 1.0:
            warnings.warn(
                f"split-zoh: the {self.design_model!r} design (phase {self.phase!r}) is unstable "
                f"on the exact rotating model (spectral radius {self.exact_model_radius:.3f})",
                UserWarning,
                stacklevel=2,
            )
        fixed_limits = [self.vehicle_thruster(name).max_thrust for name in self.fixed_names]
        #: Clip of every channel (N): each unit's n levels, then the fixed thrusters.
        self.channel_limits = np.concatenate([np.repeat(self.unit_limits, self.n), fixed_limits])
        if sweep_amplitude is not None:
            # the sweep streams its angle reference at the control rate
            self.update_period = control_period(c.control_rate_hz)
            self.continuous_time = True
        else:
            self.update_period = self.cycle / self.n
        self.steady_unit_rates = {
            u.name: az.rate(0.0) for u, az in zip(self.units, self.azimuths, strict=True)
        }
        # start on the phase the design wants at t_0 (issue 12: from 0 the drive would first
        # spin backwards to reach -pi/n)
        self.steady_unit_angles = {
            u.name: az.angle(0.0) - lag
            for u, az, lag in zip(self.units, self.azimuths, self.phase_lags, strict=True)
        }
        self._reset_state(0.0, {u.name: 0.0 for u in self.units})

    # ---- lag in the design and the exact-model check (issue 12) -----------------------------
    def _lagged_model(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """``(Φ_z, Γ_z, a, g)``: the exact rotating model with the force-lag state."""
        if len(self.units) != 1 or self.sweep_amplitude is not None:
            raise InputError("lag_in_design needs one azimuth unit and the constant spin")
        if self.design_model != "exact" or self.lag_compensation:
            raise InputError(
                "lag_in_design works with design='exact' and without lag_compensation",
                "lag_in_design",
            )
        if self.model.fixed.shape[1]:
            raise InputError("lag_in_design: fixed thrusters on the held DOFs are not supported")
        cols = self.model.units[0]
        if np.abs(cols.B0).max() > 1e-12 * max(1.0, np.abs(cols.Bc).max()):
            raise InputError("lag_in_design: the unit's thrust must be normal to its axis")
        tau = self.unit.thrusters[0].time_constant
        if tau <= 0 or any(t.time_constant != tau for t in self.unit.thrusters):
            raise InputError("lag_in_design needs one time constant > 0 for the unit's thrusters")
        Phi, Gamma = lagged_rotating_zoh(
            self.model.A,
            cols.Bc[:, None],
            cols.Bs[:, None],
            np.full(self.n, self.cycle / self.n),
            tau,
            alpha0=self.azimuths[0].alpha0,
            rate=self.omega,
        )
        a, g = lag_state_update(Phi, Gamma)
        return Phi, Gamma, a, g

    def _check_on_exact_models(self, form: str) -> tuple[float, float]:
        """Spectral radii of this gain on the exact rotating model without and with the lag
        (``nan`` where a model does not apply: k units or the sweep for the lagged one)."""
        k = len(self.units)
        Phi_e, Gamma_e = lifted_cycle_model(
            self.model.A, self.model.units, self.azimuths, self.n, self.model.fixed, design="exact"
        )
        K = self.K
        if self.lag_states:  # this gain also reads f; on the lag-free model f stays 0
            K = np.delete(K, range(6, 6 + self.lag_states), axis=1)
        aug = stacked_thrust_change_penalty(Phi_e, Gamma_e, self.Q, self.a, self.b, k, self.n, form)
        exact = float(np.max(np.abs(np.linalg.eigvals(aug.Phi - aug.Gamma @ K))))
        if self.lag_states:
            return exact, float(np.max(np.abs(self.lqr.poles)))
        if k != 1 or self.sweep_amplitude is not None or self.model.fixed.shape[1]:
            return exact, float("nan")
        tau = self.unit.thrusters[0].time_constant
        if tau <= 0:
            return exact, exact
        cols = self.model.units[0]
        Phi_l, Gamma_l = lagged_rotating_zoh(
            self.model.A,
            cols.Bc[:, None],
            cols.Bs[:, None],
            np.full(self.n, self.cycle / self.n),
            tau,
            alpha0=self.azimuths[0].alpha0 - self.phase_lag,
            rate=self.omega,
        )
        Ql = np.zeros((7, 7))
        Ql[:6, :6] = self.Q
        aug_l = stacked_thrust_change_penalty(Phi_l, Gamma_l, Ql, self.a, self.b, 1, self.n, form)
        K_l = np.insert(self.K, 6, 0.0, axis=1)  # the lag-free gain ignores f
        return exact, float(np.max(np.abs(np.linalg.eigvals(aug_l.Phi - aug_l.Gamma @ K_l))))

    # ---- end lag in the design and the exact-model check ----------------------------------------
    def vehicle_thruster(self, name: str) -> Thruster:
        """The vehicle's thruster called ``name``."""
        return next(t for t in self.vehicle.all_thrusters if t.name == name)

    # ---- runtime ------------------------------------------------------------------------
    def _reset_state(self, t0: float, angles: dict[str, float]) -> None:
        self._t0 = t0
        self._calls = 0
        self._cycle_index = -1
        k = len(self.units)
        self._delay = np.zeros(k)
        self._u = np.zeros((k, self.n))
        self._u_fixed = np.zeros(len(self.fixed_names))
        self._force = 0.0  # the lag state f (N) of a lag-aware design: thrust starts at 0
        locks = []
        for unit, az, lag in zip(self.units, self.azimuths, self.phase_lags, strict=True):
            lock0 = az.angle(0.0) - lag
            turns = round((angles[unit.name] - lock0) / (2.0 * math.pi))
            locks.append(lock0 + 2.0 * math.pi * turns)
        #: Each unit's accumulated angle at the run's first sample instant (rad).
        self.alpha_locks = tuple(locks)
        self.alpha_lock = locks[0]
        #: ``(t_k, measured x[k], u[k])`` of every cycle of the run (u: all channels).
        self.history: list[tuple[float, np.ndarray, np.ndarray]] = []

    def reset(self, measurement: Measurement) -> None:
        angles = {u.name: float(measurement.unit_angles[u.name]) for u in self.units}
        self._reset_state(float(measurement.t), angles)

    def levels(self, state: np.ndarray, delay: float | ArrayLike) -> np.ndarray:
        """``u[k] = clip(-K [x; x_d], ±limits)`` (N): every channel of one cycle.

        ``delay`` holds each unit's last level of the previous cycle (a number for one unit).
        """
        x = np.asarray(state, dtype=float)
        if self.lag_states and x.shape[0] == self.Q.shape[0]:
            x = np.append(x, self._force)  # the tracked lag state
        x_aug = np.concatenate((x, np.atleast_1d(delay)))
        return np.clip(-(self.K @ x_aug), -self.channel_limits, self.channel_limits)

    def _delays(self, u: np.ndarray) -> np.ndarray:
        return u[self.n - 1 : len(self.units) * self.n : self.n].copy()

    def _new_cycle(self, measurement: Measurement) -> None:
        state = held_state(measurement, self.held_dofs)
        u = self.levels(state, self._delay)
        k = len(self.units)
        self._u = u[: k * self.n].reshape(k, self.n)
        self._u_fixed = u[k * self.n :]
        self._delay = self._delays(u)
        if self.lag_states:
            self._force = self._lag_a * self._force + float(self._lag_g @ u[: self.n])
        self.history.append((float(measurement.t), np.array(state), u.copy()))

    def _command(self, i: int, angles: list[tuple[float, float]]) -> PlantCommand:
        units = {
            unit.name: UnitCommand(
                thrust=equal_split(unit, float(self._u[j, i])), rate=rate, angle=angle
            )
            for j, (unit, (angle, rate)) in enumerate(zip(self.units, angles, strict=True))
        }
        fixed = {name: float(f) for name, f in zip(self.fixed_names, self._u_fixed, strict=True)}
        return PlantCommand(units=units, fixed=fixed, subinterval=i + 1)

    def update(self, measurement: Measurement) -> PlantCommand:
        tau = float(measurement.t) - self._t0
        if self.sweep_amplitude is None:
            i = self._calls % self.n
            if i == 0:
                self._new_cycle(measurement)
            self._calls += 1
            return self._command(
                i, [(lock + self.omega * tau, self.omega) for lock in self.alpha_locks]
            )
        k = math.floor(tau / self.cycle + 1e-9)
        if k != self._cycle_index:
            self._cycle_index = k
            self._new_cycle(measurement)
        phase_t = tau - k * self.cycle
        i = min(int(phase_t / (self.cycle / self.n) + 1e-9), self.n - 1)
        arg = self.omega * phase_t
        amp = self.sweep_amplitude
        refs = []
        for lock, az in zip(self.alpha_locks, self.azimuths, strict=True):
            # (lock - ᾱ cos φ) + ᾱ cos(arg + φ): for φ = 0 the one-unit expression, bit for bit
            start = amp * math.cos(az.phase)
            refs.append(
                (
                    lock - start + amp * math.cos(arg + az.phase),
                    -amp * self.omega * math.sin(arg + az.phase),
                )
            )
        return self._command(i, refs)

    # ---- analysis -----------------------------------------------------------------------
    def predict(self, x0: ArrayLike, cycles: int, delay0: float | ArrayLike = 0.0) -> np.ndarray:
        """Discrete closed loop of the design model from ``x0``: states at ``t_k`` (cycles+1, 6).

        ``x[k+1] = Φ x[k] + Γ u[k]``, ``u[k] = clip(-K [x[k]; x_d[k]])``, ``x_{d,j}[k+1] =
        u_{j,n}[k]`` (the same law and clipping as :meth:`update`).
        """
        x = np.asarray(x0, dtype=float).copy()
        if self.lag_states:
            x = np.append(x, np.zeros(self.lag_states))  # thrust at rest at t_0
        p = self.Q.shape[0]
        out = [x[:p].copy()]
        delay = np.broadcast_to(np.asarray(delay0, dtype=float), (len(self.units),)).copy()
        for _ in range(int(cycles)):
            u = self.levels(x, delay)
            x = self.Phi @ x + self.Gamma @ u
            delay = self._delays(u)
            out.append(x[:p].copy())
        return np.array(out)

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "alpha0_rad": self.alpha0,
            "unit_phases_rad": list(self.phases),
            "lag_compensation_rad": self.phase_lag,
            "sweep_amplitude_rad": self.sweep_amplitude,
            "Q_diag": np.diag(self.Q).tolist(),
            "force_limit_N": self.force_limit,
            "closed_loop_pole_moduli": sorted(float(abs(p)) for p in self.lqr.poles),
            "exact_model_spectral_radius": self.exact_model_radius,
            "lagged_model_spectral_radius": self.lagged_model_radius,
        }
