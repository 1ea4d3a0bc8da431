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
level of the previous cycle, after clipping each level to ``[-F_ast, F_max]``, ``F_max`` and
``F_ast`` = the unit's total ahead and astern thrust, the same for symmetric thrusters).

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

Design and runtime
------------------
:class:`SplitZOHDesign` is the design, frozen and computed once from the config by
:func:`design_split_zoh` (held model, ``Φ``, ``Γ``, the eq. 8 augmentation, the gain, the
channel limits, the checks on the exact models); :class:`SplitZOH` is the run-time state
machine that reads it (sub-interval counter, delay and lag states, phase locks, history).
Any held-DOF set (``dofs``) of any vehicle gets a design whose discrete closed loop is stable,
or one :class:`~odyssey_sim.errors.InputError` naming ``dofs``: a DOF no actuator acts on
(:func:`~odyssey_sim.linear.lifted.check_reachable`), or a mode the lifted model cannot
stabilise (PBH test, :func:`~odyssey_sim.linear.lifted.unreached_mode`).

Defaults are the paper's Fig. 4 values: ``Δt = 1.0 s``, ``Q = diag(1e4, 1e4, 1e5, 1e-4, 1e-4,
1e-4)``, ``a = 1e-4``, ``b = 1e-2``, ``n = 4``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from odyssey_sim.controllers.configs import DESIGNS, FIG4_Q, PHASES, SplitZOHConfig
from odyssey_sim.controllers.dp_allocation import bryson_q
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
from odyssey_sim.linear.design import AugmentedDesign, LQRResult, dlqr
from odyssey_sim.linear.discretize import even_widths
from odyssey_sim.linear.lag import lag_state_update, lagged_rotating_zoh
from odyssey_sim.linear.lifted import (
    Azimuth,
    HeldModel,
    check_reachable,
    held_dofs_option,
    held_model,
    lifted_cycle_model,
    stacked_thrust_change_penalty,
    unstabilisable_dof,
)
from odyssey_sim.validation import choice, finite_vector, real_number, weight_matrix
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.vehicles.spec import Thruster, VehicleSpec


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


# ---- defaults that depend on the vehicle ----------------------------------------------------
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


def _readonly(a: np.ndarray) -> np.ndarray:
    """``a`` as a read-only array (the design is frozen, its arrays too)."""
    a = np.asarray(a)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class SplitZOHDesign:
    """One split-ZOH design, computed once by :func:`design_split_zoh` (module docstring).

    Attributes
    ----------
    vehicle : the design's vehicle. model : its held DOFs' linear model
        (:class:`~odyssey_sim.linear.lifted.HeldModel`).
    cycle : Δt (s). n : sub-intervals per cycle and unit. widths : their widths (s), Δt/n each.
    design, phase, sweep_amplitude, penalty_form : the options of the same names.
    phases : each unit's phase offset ``φ_j`` (rad). azimuths : each unit's trajectory.
    lag_compensation : the lock lags ``omega tau``; phase_lags : each unit's (rad, 0 without).
    lag_in_design : the thrust lag is a design state; lag_a, lag_g : its update
        ``f[k+1] = lag_a f[k] + lag_g · u[k]`` (0, empty without).
    Q : (p, p) state weight on ``[q; q̇]`` of the held DOFs; a, b : eq. 8 weights (1/N²).
    Phi, Gamma : the lifted cycle model (with the lag state when ``lag_in_design``).
    augmented : it with the delay states and the eq. 8 weights. lqr : the discrete LQR of it.
    unit_limits : each unit's level clip (N). channel_limits : every channel's upper clip (N);
    channel_astern_limits : its lower clip, as positive numbers (N; astern: ``u >= -limit``).
    exact_model_radius, lagged_model_radius : spectral radius of this gain on the exact
        rotating model without and with the thrust lag (``nan`` where it does not apply).
    """

    vehicle: VehicleSpec
    model: HeldModel
    cycle: float
    n: int
    widths: tuple[float, ...]
    design: str
    phase: str
    sweep_amplitude: float | None
    penalty_form: str
    phases: tuple[float, ...]
    azimuths: tuple[Azimuth, ...]
    lag_compensation: bool
    phase_lags: tuple[float, ...]
    lag_in_design: bool
    lag_a: float
    lag_g: np.ndarray
    Q: np.ndarray
    a: float
    b: float
    Phi: np.ndarray
    Gamma: np.ndarray
    augmented: AugmentedDesign
    lqr: LQRResult
    unit_limits: np.ndarray
    channel_limits: np.ndarray
    channel_astern_limits: np.ndarray
    exact_model_radius: float
    lagged_model_radius: float

    @property
    def dofs(self) -> tuple[str, ...]:
        """The held DOFs, in pose order."""
        return self.model.dofs

    @property
    def K(self) -> np.ndarray:
        """``(k n + m_f, p + lag states + k)`` gain: ``u[k] = -K [x; f; x_d]``."""
        return self.lqr.K

    @property
    def units(self) -> int:
        """Number of azimuth units ``k``."""
        return len(self.model.units)

    @property
    def blocks(self) -> int:
        """Blocks of ``n`` levels: the ``k`` units' common levels, then the differential
        channels (:attr:`~odyssey_sim.linear.lifted.HeldModel.differential`); one delay state
        each."""
        return len(self.model.units) + len(self.model.differential)

    @property
    def state_size(self) -> int:
        """``p = 2 d``: the held DOFs' ``[q; q̇]``."""
        return 2 * len(self.model.dofs)

    @property
    def lag_states(self) -> int:
        """Rows of the design state beyond the held DOFs' (1 with the lag in the design)."""
        return self.Phi.shape[0] - self.state_size

    @property
    def omega(self) -> float:
        """The spin ``2π/Δt`` (rad/s)."""
        return 2.0 * math.pi / self.cycle

    @property
    def fixed_names(self) -> tuple[str, ...]:
        """The fixed thrusters of the design, after the units' channels."""
        return self.model.fixed_names

    @property
    def closed_loop_radius(self) -> float:
        """Spectral radius of the discrete closed loop ``Φ_a - Γ_a K`` (< 1: stabilising)."""
        return float(np.max(np.abs(self.lqr.poles)))

    def levels(self, state: ArrayLike, delay: float | ArrayLike) -> np.ndarray:
        """``u[k] = clip(-K [x; x_d], -astern limits, limits)`` (N): every channel of one
        cycle.

        ``state`` is the design state (with the lag state ``f`` when the design has one);
        ``delay`` each unit's last level of the previous cycle (a number for one unit).
        """
        x_aug = np.concatenate((np.asarray(state, dtype=float), np.atleast_1d(delay)))
        u = np.clip(-(self.K @ x_aug), -self.channel_astern_limits, self.channel_limits)
        if self.model.differential:
            self._limit_differential(u)
        return u

    def _limit_differential(self, u: np.ndarray) -> None:
        """Shrink each differential level (in place) so that every thruster of its unit stays
        within its own limit (of the sign it moves to) on top of the (already clipped) common
        level."""
        n, k = self.n, self.units
        for c, ch in enumerate(self.model.differential):
            unit = self.vehicle.azimuth_units[ch.unit]
            thrusters = unit.thrusters
            for i in range(n):
                share = u[ch.unit * n + i] / len(thrusters)
                row = (k + c) * n + i
                room = math.inf
                for v, t in zip(ch.split, thrusters, strict=True):
                    if v != 0.0:
                        sign = math.copysign(1.0, v * u[row])
                        room = min(room, max(0.0, t.limit_towards(sign) - share * sign) / abs(v))
                u[row] = math.copysign(min(abs(u[row]), room), u[row])

    def thrusts(self, u: np.ndarray, j: int, i: int) -> tuple[float, ...]:
        """Unit ``j``'s thruster commands (N) in sub-interval ``i`` of a cycle's levels ``u``:
        the equal split of its common level plus its differential levels' patterns."""
        unit = self.vehicle.azimuth_units[j]
        shares = equal_split(unit, float(u[j * self.n + i]))
        k = self.units
        for c, ch in enumerate(self.model.differential):
            if ch.unit == j:
                level = float(u[(k + c) * self.n + i])
                shares = tuple(s + v * level for s, v in zip(shares, ch.split, strict=True))
        return shares

    def delays(self, u: np.ndarray) -> np.ndarray:
        """Each block's last level ``u_{j,n}`` of a cycle's levels ``u``: the next delay state."""
        return u[self.n - 1 : self.blocks * self.n : self.n].copy()

    def predict(self, x0: ArrayLike, cycles: int, delay0: float | ArrayLike = 0.0) -> np.ndarray:
        """Discrete closed loop of the design model from ``x0``: states at ``t_k`` (cycles+1, p).

        ``x[k+1] = Φ x[k] + Γ u[k]``, ``u[k] = clip(-K [x[k]; x_d[k]])``, ``x_{d,j}[k+1] =
        u_{j,n}[k]`` (the same law and clipping as :meth:`SplitZOH.update`).
        """
        x = np.asarray(x0, dtype=float).copy()
        if self.lag_states:
            x = np.append(x, np.zeros(self.lag_states))  # thrust at rest at t_0
        p = self.state_size
        out = [x[:p].copy()]
        delay = np.broadcast_to(np.asarray(delay0, dtype=float), (self.blocks,)).copy()
        for _ in range(int(cycles)):
            u = self.levels(x, delay)
            x = self.Phi @ x + self.Gamma @ u
            delay = self.delays(u)
            out.append(x[:p].copy())
        return np.array(out)


def design_split_zoh(config: SplitZOHConfig) -> SplitZOHDesign:
    """The :class:`SplitZOHDesign` of ``config`` (its fields already checked by the config).

    Raises
    ------
    InputError
        The vehicle has no azimuth unit; a held DOF no actuator reaches, or a mode of the
        lifted model no thrust level reaches (PBH), naming ``dofs``; a weight that is not
        PSD/PD; an option combination the design does not support (``lag_in_design``).
    """
    c = config
    vehicle = c.spec()
    if not vehicle.azimuth_units:
        raise InputError(
            f"controller {SplitZOH.name!r} needs an azimuth unit; vehicle "
            f"{vehicle.name!r} has none",
            "vehicle",
        )
    units = vehicle.azimuth_units
    k = len(units)
    cycle = default_cycle(vehicle) if c.cycle is None else c.cycle
    if c.lag_compensation and c.sweep_amplitude is not None:
        raise InputError(
            "lag_compensation applies to the constant spin, not to the sweep", "lag_compensation"
        )
    n = c.n
    model = held_model(vehicle, held_dofs_option(c.dofs, vehicle.held_dofs))
    passive = check_reachable(model, vehicle.name, SplitZOH.name)
    p = 2 * len(model.dofs)
    Q0, a0, b0 = default_weights(model.dofs, vehicle)
    Q = weight_matrix(Q0 if c.Q is None else c.Q, p, "Q")
    a = a0 if c.a is None else c.a
    b = b0 if c.b is None else c.b
    phases = unit_phases(k, c.phases, c.stagger)
    if c.force_limit is None:
        unit_limits = np.array([u.max_total_thrust for u in units])
        unit_astern = np.array([u.max_total_astern for u in units])
    else:  # the user's clip, both ways
        unit_limits = np.full(k, c.force_limit)
        unit_astern = unit_limits
    omega = 2.0 * math.pi / cycle
    lags = [omega * u.thrusters[0].time_constant for u in units]
    phase_lags = tuple(lag if c.lag_compensation else 0.0 for lag in lags)
    az = azimuths(cycle, n, phases, phase=c.phase, sweep_amplitude=c.sweep_amplitude)
    # the units' common levels, then the differential ones (thrusters of a unit whose lever
    # arms differ on the held DOFs), each on its unit's trajectory
    columns, channel_az = model.channels(az)
    blocks = len(columns)
    if c.lag_in_design and blocks != k:
        raise InputError(
            "lag_in_design: differential thrust within a unit is not supported", "lag_in_design"
        )
    Phi, Gamma = lifted_cycle_model(model.A, columns, channel_az, n, model.fixed, design=c.design)
    _check_stabilisable(Phi, Gamma, model, vehicle.name, n, passive, c.dofs is not None)
    lag_a, lag_g = 0.0, np.zeros(0)
    Q_design = Q
    if c.lag_in_design:
        Phi, Gamma, lag_a, lag_g = _lagged_model(c, model, units, cycle, n, az, omega)
        Q_design = np.zeros((Phi.shape[0],) * 2)
        Q_design[:p, :p] = Q  # no weight on the force state itself
    augmented = stacked_thrust_change_penalty(
        Phi, Gamma, Q_design, a, b, blocks, n, form=c.penalty_form
    )
    lqr = dlqr(augmented.Phi, augmented.Gamma, augmented.Q, augmented.R, augmented.N)
    fixed = [_thruster(vehicle, name) for name in model.fixed_names]
    # a differential channel pushes a unit's thrusters apart, both ways: its clip is the unit's
    # larger limit (each thruster's own is kept by _limit_differential)
    diff_limits = [max(unit_limits[ch.unit], unit_astern[ch.unit]) for ch in model.differential]
    channel_limits = np.concatenate(
        [np.repeat(unit_limits, n), np.repeat(diff_limits, n), [t.max_thrust for t in fixed]]
    )
    channel_astern = np.concatenate(
        [np.repeat(unit_astern, n), np.repeat(diff_limits, n), [t.astern_limit for t in fixed]]
    )
    exact, lagged = _radii_on_exact_models(
        model, az, n, c, Q, a, b, lqr, Phi.shape[0] - p, phase_lags[0], units, cycle, omega
    )
    return SplitZOHDesign(
        vehicle=vehicle,
        model=model,
        cycle=cycle,
        n=n,
        widths=tuple(float(w) for w in even_widths(cycle, n)),
        design=c.design,
        phase=c.phase,
        sweep_amplitude=c.sweep_amplitude,
        penalty_form=c.penalty_form,
        phases=phases,
        azimuths=az,
        lag_compensation=c.lag_compensation,
        phase_lags=phase_lags,
        lag_in_design=c.lag_in_design,
        lag_a=lag_a,
        lag_g=_readonly(lag_g),
        Q=_readonly(Q),
        a=a,
        b=b,
        Phi=_readonly(Phi),
        Gamma=_readonly(Gamma),
        augmented=augmented,
        lqr=lqr,
        unit_limits=_readonly(unit_limits),
        channel_limits=_readonly(channel_limits),
        channel_astern_limits=_readonly(channel_astern),
        exact_model_radius=exact,
        lagged_model_radius=lagged,
    )


def _thruster(vehicle: VehicleSpec, name: str) -> Thruster:
    return next(t for t in vehicle.all_thrusters if t.name == name)


def _check_stabilisable(
    Phi: np.ndarray,
    Gamma: np.ndarray,
    model: HeldModel,
    vehicle: str,
    n: int,
    passive: tuple[str, ...],
    given: bool,
) -> None:
    """InputError when a mode of the lifted model with ``|z| >= 1`` is out of every thrust
    level's reach (PBH; the delay states add only stable modes, so the plain model decides)."""
    found = unstabilisable_dof(model, Phi, Gamma, discrete=True)
    if found is None:
        return
    z, dof = found
    why = "no actuator acts on it" if dof in passive else "no thrust level reaches it"
    raise InputError(
        f"dofs {','.join(model.dofs)}: split-zoh has no stabilising solution on vehicle "
        f"{vehicle!r} with n={n}: the mode at |z| = {abs(z):.6g} (mostly {dof}) is unstable "
        f"and {why} (PBH test)",
        "dofs" if given else "n",
    )


def _lagged_model(
    c: SplitZOHConfig,
    model: HeldModel,
    units: tuple[Any, ...],
    cycle: float,
    n: int,
    az: tuple[Azimuth, ...],
    omega: float,
) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """``(Φ_z, Γ_z, a, g)``: the exact rotating model with the force-lag state."""
    if len(units) != 1 or c.sweep_amplitude is not None:
        raise InputError(
            "lag_in_design needs one azimuth unit and the constant spin", "lag_in_design"
        )
    if c.design != "exact" or c.lag_compensation:
        raise InputError(
            "lag_in_design works with design='exact' and without lag_compensation",
            "lag_in_design",
        )
    if model.fixed.shape[1]:
        raise InputError(
            "lag_in_design: fixed thrusters on the held DOFs are not supported", "lag_in_design"
        )
    cols = model.units[0]
    if np.abs(cols.B0).max() > 1e-12 * max(1.0, np.abs(cols.Bc).max()):
        raise InputError(
            "lag_in_design: the unit's thrust must be normal to its axis", "lag_in_design"
        )
    tau = units[0].thrusters[0].time_constant
    if tau <= 0 or any(t.time_constant != tau for t in units[0].thrusters):
        raise InputError(
            "lag_in_design needs one time constant > 0 for the unit's thrusters", "lag_in_design"
        )
    Phi, Gamma = lagged_rotating_zoh(
        model.A,
        cols.Bc[:, None],
        cols.Bs[:, None],
        np.full(n, cycle / n),
        tau,
        alpha0=az[0].alpha0,
        rate=omega,
    )
    a, g = lag_state_update(Phi, Gamma)
    return Phi, Gamma, a, g


def _radii_on_exact_models(
    model: HeldModel,
    az: tuple[Azimuth, ...],
    n: int,
    c: SplitZOHConfig,
    Q: np.ndarray,
    a: float,
    b: float,
    lqr: LQRResult,
    lag_states: int,
    phase_lag: float,
    units: tuple[Any, ...],
    cycle: float,
    omega: float,
) -> tuple[float, float]:
    """Spectral radii of the gain on the exact rotating model without and with the lag
    (``nan`` where a model does not apply: k units, the sweep or fixed thrusters for the
    lagged one)."""
    columns, channel_az = model.channels(az)
    k = len(columns)
    p = Q.shape[0]
    form = c.penalty_form
    Phi_e, Gamma_e = lifted_cycle_model(
        model.A, columns, channel_az, n, model.fixed, design="exact"
    )
    K = lqr.K
    if lag_states:  # this gain also reads f; on the lag-free model f stays 0
        K = np.delete(K, range(p, p + lag_states), axis=1)
    aug = stacked_thrust_change_penalty(Phi_e, Gamma_e, Q, a, b, k, n, form)
    exact = float(np.max(np.abs(np.linalg.eigvals(aug.Phi - aug.Gamma @ K))))
    if lag_states:
        return exact, float(np.max(np.abs(lqr.poles)))
    if k != 1 or c.sweep_amplitude is not None or model.fixed.shape[1]:
        return exact, float("nan")
    tau = units[0].thrusters[0].time_constant
    if tau <= 0:
        return exact, exact
    cols = model.units[0]
    Phi_l, Gamma_l = lagged_rotating_zoh(
        model.A,
        cols.Bc[:, None],
        cols.Bs[:, None],
        np.full(n, cycle / n),
        tau,
        alpha0=az[0].alpha0 - phase_lag,
        rate=omega,
    )
    Ql = np.zeros((p + 1, p + 1))
    Ql[:p, :p] = Q
    aug_l = stacked_thrust_change_penalty(Phi_l, Gamma_l, Ql, a, b, 1, n, form)
    K_l = np.insert(lqr.K, p, 0.0, axis=1)  # the lag-free gain ignores f
    return exact, float(np.max(np.abs(np.linalg.eigvals(aug_l.Phi - aug_l.Gamma @ K_l))))


class SplitZOH(Controller):
    """Sequential-linearization discrete LQR with constantly turning (or sweeping) units: the
    run-time state machine of a :class:`SplitZOHDesign` (``self.design``).

    Parameters (the fields of :class:`~odyssey_sim.controllers.configs.SplitZOHConfig`)
    ----------
    cycle : cycle time Δt (s, > 0), one unit turn. Default 1.0 (Fig. 4).
    n : sub-intervals (thrust levels) per cycle and unit, integer >= 1. Default 4.
    Q : 2d-vector (diagonal) or 2d×2d weight on the held DOFs' ``[q; q̇]``
        (``[X, Z, theta, Xdot, Zdot, thetadot]`` for the paper's vehicle).
    a : weight on each thrust level (1/N², > 0). b : weight on thrust changes (1/N², >= 0).
    dofs : the held DOFs (default the vehicle's).
    design : ``"exact"`` (rotating-thrust discretization) or ``"quarter"`` (paper eq. 6).
    phase : ``"centered"`` or ``"start"`` (see the module docstring).
    sweep_amplitude : ``None`` (constant rate) or ᾱ (rad) for the sweep ``ᾱ cos(2πt/Δt)``.
    penalty_form : ``"literal"`` or ``"printed"`` eq. 8 matrices (same gain).
    vehicle : the vehicle of the design model.
    force_limit : clip of each unit level (N, both ways), default each unit's total ahead and
        astern thrust (a fixed thruster is clipped at its own limits).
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
        #: The frozen design this runtime reads.
        self.design: SplitZOHDesign = design_split_zoh(c)
        d = self.design
        if d.exact_model_radius >= 1.0:
            warnings.warn(
                f"split-zoh: the {d.design!r} design (phase {d.phase!r}) is unstable "
                f"on the exact rotating model (spectral radius {d.exact_model_radius:.3f})",
                UserWarning,
                stacklevel=2,
            )
        self.units = self.vehicle.azimuth_units
        #: The first (for the paper's vehicle: the only) unit.
        self.unit = self.units[0]
        self.cycle_s = d.cycle
        self.held_dofs = d.dofs
        if d.sweep_amplitude is not None:
            # the sweep streams its angle reference at the control rate
            self.update_period = control_period(c.control_rate_hz)
            self.continuous_time = True
        else:
            self.update_period = d.cycle / d.n
        self.steady_unit_rates = {
            u.name: a.rate(0.0) for u, a in zip(self.units, d.azimuths, strict=True)
        }
        # start on the phase the design wants at t_0 (from 0 the drive would first spin
        # backwards to reach -pi/n)
        self.steady_unit_angles = {
            u.name: a.angle(0.0) - lag
            for u, a, lag in zip(self.units, d.azimuths, d.phase_lags, strict=True)
        }
        #: The design of the intact vehicle (a told fault switches ``design`` away from it).
        self.nominal_design = d
        self._faults_told: tuple[set[str], dict[str, float]] = (set(), {})
        self._pending: SplitZOHDesign | None = None
        self._stuck_units: dict[str, float] = {}
        #: One line per told fault the remaining actuators could not be redesigned for.
        self.redesign_notes: list[str] = []
        self._reset_state(0.0, {u.name: 0.0 for u in self.units})

    # ---- the design, read through (analysis code and tests use these names) ----------------
    cycle = property(lambda self: self.design.cycle, doc="Δt (s).")
    design_model = property(
        lambda self: self.design.design, doc="``exact`` or ``quarter`` (the design option)."
    )
    n = property(lambda self: self.design.n, doc="Sub-intervals per cycle.")
    omega = property(lambda self: self.design.omega, doc="Spin 2π/Δt (rad/s).")
    model = property(lambda self: self.design.model, doc="The held DOFs' model.")
    Q = property(lambda self: self.design.Q, doc="State weight (p, p).")
    a = property(lambda self: self.design.a, doc="Level weight (1/N²).")
    b = property(lambda self: self.design.b, doc="Change weight (1/N²).")
    Phi = property(lambda self: self.design.Phi, doc="Lifted Φ.")
    Gamma = property(lambda self: self.design.Gamma, doc="Lifted Γ.")
    augmented = property(lambda self: self.design.augmented, doc="Eq. 8 augmented model.")
    lqr = property(lambda self: self.design.lqr, doc="The discrete LQR.")
    K = property(lambda self: self.design.K, doc="The gain.")
    lag_states = property(lambda self: self.design.lag_states, doc="Lag states in the design.")
    azimuths = property(lambda self: self.design.azimuths, doc="Each unit's trajectory.")
    phases = property(lambda self: self.design.phases, doc="Each unit's phase offset (rad).")
    phase_lags = property(lambda self: self.design.phase_lags, doc="Lock lags (rad).")
    phase_lag = property(lambda self: self.design.phase_lags[0], doc="First unit's lock lag.")
    sweep_amplitude = property(lambda self: self.design.sweep_amplitude, doc="ᾱ (rad) or None.")
    fixed_names = property(lambda self: self.design.fixed_names, doc="Fixed thrusters used.")
    unit_limits = property(lambda self: self.design.unit_limits, doc="Unit clips (N).")
    channel_limits = property(lambda self: self.design.channel_limits, doc="Channel clips (N).")
    force_limit = property(
        lambda self: float(self.design.unit_limits[0]), doc="First unit's clip (N): F_max."
    )
    force_limit_astern = property(
        lambda self: float(self.design.channel_astern_limits[0]),
        doc="First unit's astern clip (N, > 0): its level stays >= -F_ast.",
    )
    exact_model_radius = property(lambda self: self.design.exact_model_radius)
    lagged_model_radius = property(lambda self: self.design.lagged_model_radius)

    @property
    def alpha0(self) -> float:
        """The azimuth at the sample instants (rad): ᾱ for the sweep."""
        d = self.design
        return d.sweep_amplitude if d.sweep_amplitude is not None else d.azimuths[0].alpha0

    # ---- runtime ------------------------------------------------------------------------
    def _reset_state(self, t0: float, angles: dict[str, float]) -> None:
        d = self.design
        self._t0 = t0
        self._calls = 0
        self._cycle_index = -1
        k = len(self.units)
        self._delay = np.zeros(d.blocks)
        self._levels = np.zeros(d.blocks * d.n + len(d.fixed_names))
        self._u = np.zeros((k, d.n))
        self._u_fixed = np.zeros(len(d.fixed_names))
        self._force = 0.0  # the lag state f (N) of a lag-aware design: thrust starts at 0
        locks = []
        for unit, az, lag in zip(self.units, d.azimuths, d.phase_lags, strict=True):
            lock0 = az.angle(0.0) - lag
            turns = round((angles[unit.name] - lock0) / (2.0 * math.pi))
            locks.append(lock0 + 2.0 * math.pi * turns)
        #: Each unit's accumulated angle at the run's first sample instant (rad).
        self.alpha_locks = tuple(locks)
        self.alpha_lock = locks[0]
        #: ``(t_k, measured x[k], u[k])`` of every cycle of the run (u: all channels).
        self.history: list[tuple[float, np.ndarray, np.ndarray]] = []

    def reset(self, measurement: Measurement) -> None:
        self.design, self.units = self.nominal_design, self.vehicle.azimuth_units
        self._faults_told, self._pending, self._stuck_units = (set(), {}), None, {}
        self.redesign_notes = []
        angles = {u.name: float(measurement.unit_angles[u.name]) for u in self.units}
        self._reset_state(float(measurement.t), angles)

    # ---- failure awareness ----
    def on_fault(self, fault: Any, t: float, angle: float | None) -> None:
        """Told of an actuator fault (:mod:`odyssey_sim.closed_loop.faults`) at ``t`` (s):
        design again for the vehicle the remaining actuators make
        (:func:`~odyssey_sim.closed_loop.faults.vehicle_after`: a dead thruster gone, a stuck
        unit a fixed thruster at its frozen ``angle``), with the same cycle, ``n`` and the
        remaining units' phases, and switch to it at the next cycle start. Where no design
        stabilises the held DOFs, one line goes to :attr:`redesign_notes` (and a
        :class:`UserWarning`) and the current design stays."""
        from odyssey_sim.closed_loop.faults import vehicle_after

        dead, stuck = self._faults_told
        if fault.kind == "stuck":
            stuck[fault.actuator] = float(angle)
        else:
            dead.add(fault.actuator)
        intact = self.vehicle
        after = vehicle_after(intact, dead, stuck)
        phases = self.nominal_design.phases
        phase_of = {u.name: phi for u, phi in zip(intact.azimuth_units, phases, strict=True)}
        try:
            config = dataclasses.replace(
                self.config,
                vehicle=after,
                cycle=self.nominal_design.cycle,
                phases=tuple(phase_of[u.name] for u in after.azimuth_units) or None,
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                design = design_split_zoh(config)
        except InputError as exc:
            note = f"split-zoh: no design for the remaining actuators after {fault.label}: {exc}"
            self.redesign_notes.append(note)
            warnings.warn(note, UserWarning, stacklevel=2)
            return
        self._pending = design

    def _switch_design(self) -> None:
        """Start the pending redesign (at a cycle start): the remaining units keep their phase
        locks and delay states; a stuck unit is driven as the design's fixed thruster."""
        new, self._pending = self._pending, None
        old = {u.name: j for j, u in enumerate(self.units)}
        names = [u.name for u in new.vehicle.azimuth_units]
        delay = [self._delay[old[n]] for n in names]
        # then each differential channel's, by its unit (one the old design lacked starts at 0)
        cur = self.design
        old_diff = {
            cur.vehicle.azimuth_units[ch.unit].name: cur.units + c
            for c, ch in enumerate(cur.model.differential)
        }
        for ch in new.model.differential:
            name = new.vehicle.azimuth_units[ch.unit].name
            delay.append(self._delay[old_diff[name]] if name in old_diff else 0.0)
        self._delay = np.array(delay)
        self.alpha_locks = tuple(self.alpha_locks[old[n]] for n in names)
        self.units = new.vehicle.azimuth_units
        self.design = new
        self._stuck_units = dict(self._faults_told[1])

    # ---- end of the failure awareness ----

    def levels(self, state: np.ndarray, delay: float | ArrayLike) -> np.ndarray:
        """``u[k] = clip(-K [x; x_d], ±limits)`` (N): every channel of one cycle.

        ``state`` is the held DOFs' ``[q; q̇]`` (the tracked lag state is appended when the
        design has one) or the whole design state; ``delay`` holds each unit's last level of
        the previous cycle (a number for one unit).
        """
        x = np.asarray(state, dtype=float)
        if self.design.lag_states and x.shape[0] == self.design.state_size:
            x = np.append(x, self._force)  # the tracked lag state
        return self.design.levels(x, delay)

    def _new_cycle(self, measurement: Measurement) -> None:
        if self._pending is not None:
            self._switch_design()
        d = self.design
        state = held_state(measurement, self.held_dofs)
        u = self.levels(state, self._delay)
        k = len(self.units)
        self._levels = u
        self._u = u[: k * d.n].reshape(k, d.n)
        self._u_fixed = u[d.blocks * d.n :]
        self._delay = d.delays(u)
        if d.lag_states:
            self._force = d.lag_a * self._force + float(d.lag_g @ u[: d.n])
        self.history.append((float(measurement.t), np.array(state), u.copy()))

    def _command(self, i: int, angles: list[tuple[float, float]]) -> PlantCommand:
        d = self.design
        units = {
            unit.name: UnitCommand(
                thrust=d.thrusts(self._levels, j, i)
                if d.model.differential
                else equal_split(unit, float(self._u[j, i])),
                rate=rate,
                angle=angle,
            )
            for j, (unit, (angle, rate)) in enumerate(zip(self.units, angles, strict=True))
        }
        fixed = {
            name: float(f) for name, f in zip(self.design.fixed_names, self._u_fixed, strict=True)
        }
        for name, angle in self._stuck_units.items():  # its thrusters are the design's fixed
            unit = self.vehicle.unit(name)
            thrust = tuple(float(fixed.pop(t.name, 0.0)) for t in unit.thrusters)
            units[name] = UnitCommand(thrust=thrust, rate=0.0, angle=angle)
        return PlantCommand(units=units, fixed=fixed, subinterval=i + 1)

    def update(self, measurement: Measurement) -> PlantCommand:
        d = self.design
        tau = float(measurement.t) - self._t0
        omega = d.omega
        if d.sweep_amplitude is None:
            i = self._calls % d.n
            if i == 0:
                self._new_cycle(measurement)
            self._calls += 1
            return self._command(i, [(lock + omega * tau, omega) for lock in self.alpha_locks])
        k = math.floor(tau / d.cycle + 1e-9)
        if k != self._cycle_index:
            self._cycle_index = k
            self._new_cycle(measurement)
        phase_t = tau - k * d.cycle
        i = min(int(phase_t / (d.cycle / d.n) + 1e-9), d.n - 1)
        arg = omega * phase_t
        amp = d.sweep_amplitude
        refs = []
        for lock, az in zip(self.alpha_locks, d.azimuths, strict=True):
            # (lock - ᾱ cos φ) + ᾱ cos(arg + φ): for φ = 0 the one-unit expression, bit for bit
            start = amp * math.cos(az.phase)
            refs.append(
                (
                    lock - start + amp * math.cos(arg + az.phase),
                    -amp * omega * math.sin(arg + az.phase),
                )
            )
        return self._command(i, refs)

    # ---- analysis -----------------------------------------------------------------------
    def predict(self, x0: ArrayLike, cycles: int, delay0: float | ArrayLike = 0.0) -> np.ndarray:
        """:meth:`SplitZOHDesign.predict` of this controller's design."""
        return self.design.predict(x0, cycles, delay0)

    def describe(self) -> dict[str, Any]:
        d = self.design
        return {
            **super().describe(),
            "alpha0_rad": self.alpha0,
            "unit_phases_rad": list(d.phases),
            "lag_compensation_rad": d.phase_lags[0],
            "sweep_amplitude_rad": d.sweep_amplitude,
            "Q_diag": np.diag(d.Q).tolist(),
            "force_limit_N": self.force_limit,
            "force_limit_astern_N": self.force_limit_astern,
            "closed_loop_pole_moduli": sorted(float(abs(p)) for p in d.lqr.poles),
            "exact_model_spectral_radius": d.exact_model_radius,
            "lagged_model_spectral_radius": d.lagged_model_radius,
        }
