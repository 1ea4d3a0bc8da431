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

Defaults are the paper's Fig. 4 values: ``Δt = 1.0 s``, ``Q = diag(1e4, 1e4, 1e5, 1e-4, 1e-4,
1e-4)``, ``a = 1e-4``, ``b = 1e-2``, ``n = 4``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from controllers.base import (
    DEFAULT_CONTROL_RATE_HZ,
    Controller,
    ControllerConfig,
    Measurement,
    PlantCommand,
    UnitCommand,
    control_period,
    equal_split,
    option,
    single_unit,
)
from odyssey_sim.errors import InputError
from odyssey_sim.linear.design import AugmentedDesign, LQRResult, dlqr, thrust_change_penalty
from odyssey_sim.linear.discretize import (
    even_widths,
    fixed_direction_inputs,
    rotating_zoh,
    rotating_zoh_constant_rate,
    split_zoh,
    sweep_azimuth,
)
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.validation import boolean, choice, integer, positive_number, weight_matrix
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle
from odyssey_sim.vehicles.spec import VehicleSpec

#: Fig. 4 state weight: Q_X = Q_Z = 1e4, Q_theta = 1e5, velocities 1e-4.
FIG4_Q: tuple[float, ...] = (1e4, 1e4, 1e5, 1e-4, 1e-4, 1e-4)
DESIGNS = ("exact", "quarter")
#: Most sub-intervals per cycle: a 1 s cycle at the 2 ms physics step holds 500 steps.
MAX_SUBINTERVALS = 1000
PHASES = ("centered", "start")
PENALTY_FORMS = ("literal", "printed")


def _validate_n(n: object) -> int:
    return integer(n, "n", low=1, high=MAX_SUBINTERVALS, allow_integral_float=True)


def cycle_model(
    cycle: float,
    n: int,
    *,
    design: str = "exact",
    phase: str = "centered",
    sweep_amplitude: float | None = None,
    vehicle: VehicleSpec | str = DEFAULT_VEHICLE,
) -> tuple[np.ndarray, np.ndarray]:
    """``(Φ, Γ)`` (6×6, 6×n) of one cycle for the chosen design model (see module docstring)."""
    choice(design, "design", DESIGNS)
    choice(phase, "phase", PHASES)
    spec = get_vehicle(vehicle)
    unit = single_unit(spec, SplitZOH.name)
    model = hover_linear_model(spec, point=unit.axis_point)
    A, Bc, Bs = model.A, model.B[:, :1], model.B[:, 1:]
    widths = even_widths(cycle, n)
    if sweep_amplitude is None:
        omega = 2.0 * math.pi / cycle
        if design == "exact":
            alpha0 = -math.pi / n if phase == "centered" else 0.0
            return rotating_zoh_constant_rate(A, Bc, Bs, widths, alpha0=alpha0, rate=omega)
        dirs = fixed_direction_inputs(Bc, Bs, widths, alpha=lambda t: omega * t, at=0.0)
        return split_zoh(A, dirs, widths)
    alpha = sweep_azimuth(cycle, sweep_amplitude)
    if design == "exact":
        return rotating_zoh(A, Bc, Bs, widths, alpha)
    return split_zoh(A, fixed_direction_inputs(Bc, Bs, widths, alpha=alpha, at=0.5), widths)


@dataclass(frozen=True)
class SplitZOHConfig(ControllerConfig):
    """Options of :class:`SplitZOH` (defaults: the paper's Fig. 4)."""

    cycle: float = option(1.0, "cycle time Δt (s): one assembly turn")
    n: int = option(4, "sub-intervals (thrust levels) per cycle")
    Q: tuple[float, ...] = option(FIG4_Q, "state weight diagonal", cli=False)
    a: float = option(1e-4, "thrust-level weight a (1/N^2)")
    b: float = option(1e-2, "thrust-change weight b (1/N^2)")
    design: str = option("exact", "design model", choices=DESIGNS)
    phase: str = option("centered", "azimuth phase at the sample instants", choices=PHASES)
    sweep_amplitude: float | None = option(
        None, "sweep ᾱ cos(2πt/Δt) of amplitude ᾱ (rad) instead of spinning"
    )
    penalty_form: str = option("literal", "eq. 8 matrices", choices=PENALTY_FORMS)
    force_limit: float | None = option(None, "clip of each level (N; default: the unit's total)")
    lag_compensation: bool = option(
        False, "lock the spin omega*tau behind the design azimuth (not in the paper)"
    )
    control_rate_hz: float = option(
        DEFAULT_CONTROL_RATE_HZ, "rate of the angle-reference stream of the sweep (Hz)"
    )


class SplitZOH(Controller):
    """Sequential-linearization discrete LQR with a constantly turning (or sweeping) thruster.

    Parameters
    ----------
    cycle : cycle time Δt (s, > 0), one assembly turn. Default 1.0 (Fig. 4).
    n : sub-intervals (thrust levels) per cycle, integer >= 1. Default 4.
    Q : 6-vector (diagonal) or 6×6 weight on ``[X, Z, theta, Xdot, Zdot, thetadot]``.
    a : weight on each thrust level (1/N², > 0). b : weight on thrust changes (1/N², >= 0).
    design : ``"exact"`` (rotating-thrust discretization) or ``"quarter"`` (paper eq. 6).
    phase : ``"centered"`` or ``"start"`` (see the module docstring).
    sweep_amplitude : ``None`` (constant rate) or ᾱ (rad) for the sweep ``ᾱ cos(2πt/Δt)``.
    penalty_form : ``"literal"`` or ``"printed"`` eq. 8 matrices (same gain).
    vehicle : the vehicle (one azimuth unit) of the design model.
    force_limit : clip of each level (N), default the unit's total thrust.
    lag_compensation : **not in the paper** (default off). The thrusters' first-order force lag
        ``tau`` (the unit thrusters' ``time_constant``) delays each level by about ``tau``, while
        the thrust direction keeps turning at ``omega``: the force arrives ``omega tau`` (24° at
        Δt = 1 s) past the direction the design assumed. With compensation the assembly is
        phase-locked ``omega tau`` *behind* the design's azimuth, so the lagged force points
        where the design expects it (a delay approximation of the lag; constant spin only).
    """

    name = "split-zoh"
    Config = SplitZOHConfig

    def __init__(self, config: SplitZOHConfig | None = None, **options: Any) -> None:
        super().__init__(config, **options)
        c = self.config
        self.unit = single_unit(self.vehicle, self.name)
        self.cycle = positive_number(c.cycle, "cycle")
        self.cycle_s = self.cycle
        lag_compensation = boolean(c.lag_compensation, "lag_compensation")
        sweep_amplitude = c.sweep_amplitude
        if lag_compensation and sweep_amplitude is not None:
            raise InputError("lag_compensation applies to the constant spin, not to the sweep")
        self.n = _validate_n(c.n)
        self.Q = weight_matrix(c.Q, 6, "Q")
        self.a = positive_number(c.a, "a")
        self.b = positive_number(c.b, "b", allow_zero=True)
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
        limit = self.unit.max_total_thrust if c.force_limit is None else c.force_limit
        self.force_limit = positive_number(limit, "force_limit")
        self.omega = 2.0 * math.pi / self.cycle
        self.lag_compensation = lag_compensation
        tau = self.unit.thrusters[0].time_constant
        #: Azimuth lag of the drive's lock behind the design azimuth (rad), ``omega tau``.
        self.phase_lag = self.omega * tau if lag_compensation else 0.0
        self.alpha0 = -math.pi / self.n if self.phase == "centered" else 0.0
        if sweep_amplitude is not None:
            self.alpha0 = sweep_amplitude
        self.Phi, self.Gamma = cycle_model(
            self.cycle,
            self.n,
            design=self.design_model,
            phase=self.phase,
            sweep_amplitude=sweep_amplitude,
            vehicle=self.vehicle,
        )
        self.augmented: AugmentedDesign = thrust_change_penalty(
            self.Phi, self.Gamma, self.Q, self.a, self.b, form=c.penalty_form
        )
        aug = self.augmented
        self.lqr: LQRResult = dlqr(aug.Phi, aug.Gamma, aug.Q, aug.R, aug.N)
        self.K = self.lqr.K
        if sweep_amplitude is not None:
            # the sweep streams its angle reference at the control rate
            self.update_period = control_period(c.control_rate_hz)
            self.continuous_time = True
        else:
            self.update_period = self.cycle / self.n
        # the sweep starts each cycle at rest (alpha_dot = 0 at t_k); the spin at omega
        self.steady_unit_rates = {
            self.unit.name: 0.0 if sweep_amplitude is not None else self.omega
        }
        self._reset_state(0.0, 0.0)

    # ---- runtime ------------------------------------------------------------------------
    def _reset_state(self, t0: float, alpha_meas: float) -> None:
        self._t0 = t0
        self._calls = 0
        self._cycle_index = -1
        self._delay = 0.0
        self._u = np.zeros(self.n)
        lock0 = self.alpha0 - self.phase_lag
        turns = round((alpha_meas - lock0) / (2.0 * math.pi))
        self.alpha_lock = lock0 + 2.0 * math.pi * turns
        #: ``(t_k, measured x[k], u[k])`` of every cycle of the run.
        self.history: list[tuple[float, np.ndarray, np.ndarray]] = []

    def reset(self, measurement: Measurement) -> None:
        self._reset_state(float(measurement.t), float(measurement.unit_angles[self.unit.name]))

    def levels(self, state: np.ndarray, delay: float) -> np.ndarray:
        """``u[k] = clip(-K [x; x_7], ±F_max)`` (N), the n thrust levels of one cycle."""
        x_aug = np.append(np.asarray(state, dtype=float), delay)
        return np.clip(-(self.K @ x_aug), -self.force_limit, self.force_limit)

    def _new_cycle(self, measurement: Measurement) -> None:
        self._u = self.levels(measurement.state, self._delay)
        self._delay = float(self._u[-1])
        self.history.append((float(measurement.t), np.array(measurement.state), self._u.copy()))

    def update(self, measurement: Measurement) -> PlantCommand:
        tau = float(measurement.t) - self._t0
        if self.sweep_amplitude is None:
            i = self._calls % self.n
            if i == 0:
                self._new_cycle(measurement)
            self._calls += 1
            command = UnitCommand(
                thrust=equal_split(self.unit, float(self._u[i])),
                rate=self.omega,
                angle=self.alpha_lock + self.omega * tau,
            )
            return PlantCommand(units={self.unit.name: command}, subinterval=i + 1)
        k = math.floor(tau / self.cycle + 1e-9)
        if k != self._cycle_index:
            self._cycle_index = k
            self._new_cycle(measurement)
        phase_t = tau - k * self.cycle
        i = min(int(phase_t / (self.cycle / self.n) + 1e-9), self.n - 1)
        arg = self.omega * phase_t
        amp = self.sweep_amplitude
        command = UnitCommand(
            thrust=equal_split(self.unit, float(self._u[i])),
            rate=-amp * self.omega * math.sin(arg),
            angle=self.alpha_lock - amp + amp * math.cos(arg),
        )
        return PlantCommand(units={self.unit.name: command}, subinterval=i + 1)

    # ---- analysis -----------------------------------------------------------------------
    def predict(self, x0: ArrayLike, cycles: int, delay0: float = 0.0) -> np.ndarray:
        """Discrete closed loop of the design model from ``x0``: states at ``t_k`` (cycles+1, 6).

        ``x[k+1] = Φ x[k] + Γ u[k]``, ``u[k] = clip(-K [x[k]; x_7[k]])``, ``x_7[k+1] = u_n[k]``
        (the same law and clipping as :meth:`update`).
        """
        x = np.asarray(x0, dtype=float).copy()
        out = [x.copy()]
        delay = float(delay0)
        for _ in range(int(cycles)):
            u = self.levels(x, delay)
            x = self.Phi @ x + self.Gamma @ u
            delay = float(u[-1])
            out.append(x.copy())
        return np.array(out)

    def describe(self) -> dict[str, Any]:
        return {
            **super().describe(),
            "alpha0_rad": self.alpha0,
            "lag_compensation_rad": self.phase_lag,
            "sweep_amplitude_rad": self.sweep_amplitude,
            "Q_diag": np.diag(self.Q).tolist(),
            "force_limit_N": self.force_limit,
            "closed_loop_pole_moduli": sorted(float(abs(p)) for p in self.lqr.poles),
        }
