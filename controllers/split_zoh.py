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
``α(t) = ᾱ cos(2π (t - t_k) / Δt)``; the controller is then called every physics step
(``update_period = None``) to stream the angle reference ``ᾱ cos(·)`` with the rate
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
level of the previous cycle, after clipping each level to ``±F_max``, ``F_max =
params.max_vectored_thrust``).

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
from numbers import Integral
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from controllers.base import Controller, Measurement, PlantCommand
from controllers.direct_lqr import positive_number, weight_matrix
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
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

#: Fig. 4 state weight: Q_X = Q_Z = 1e4, Q_theta = 1e5, velocities 1e-4.
FIG4_Q: tuple[float, ...] = (1e4, 1e4, 1e5, 1e-4, 1e-4, 1e-4)
DESIGNS = ("exact", "quarter")
#: Most sub-intervals per cycle: a 1 s cycle at the 2 ms physics step holds 500 steps.
MAX_SUBINTERVALS = 1000
PHASES = ("centered", "start")


def _validate_n(n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, (Integral, float)):
        raise InputError(f"n (sub-intervals per cycle) must be an integer >= 1, got {n!r}")
    if isinstance(n, float) and not (math.isfinite(n) and n.is_integer()):
        raise InputError(f"n (sub-intervals per cycle) must be an integer >= 1, got {n!r}")
    if int(n) < 1:
        raise InputError(f"n (sub-intervals per cycle) must be an integer >= 1, got {n!r}")
    if int(n) > MAX_SUBINTERVALS:
        raise InputError(
            f"n (sub-intervals per cycle) must be <= {MAX_SUBINTERVALS}, got {n!r} (each "
            "sub-interval is at least one physics step)"
        )
    return int(n)


def cycle_model(
    cycle: float,
    n: int,
    *,
    design: str = "exact",
    phase: str = "centered",
    sweep_amplitude: float | None = None,
    params: VehicleParams = DEFAULT_PARAMS,
) -> tuple[np.ndarray, np.ndarray]:
    """``(Φ, Γ)`` (6×6, 6×n) of one cycle for the chosen design model (see module docstring)."""
    if design not in DESIGNS:
        raise InputError(f"design must be one of {DESIGNS}, got {design!r}")
    if phase not in PHASES:
        raise InputError(f"phase must be one of {PHASES}, got {phase!r}")
    model = hover_linear_model(params)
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
    params : vehicle parameters of the design model.
    force_limit : clip of each level (N), default ``params.max_vectored_thrust``.
    lag_compensation : **not in the paper** (default off). The thrusters' first-order force lag
        ``tau`` (``params.thrust_time_constant``) delays each level by about ``tau``, while the
        thrust direction keeps turning at ``omega``: the force arrives ``omega tau`` (24° at
        Δt = 1 s) past the direction the design assumed. With compensation the assembly is
        phase-locked ``omega tau`` *behind* the design's azimuth, so the lagged force points
        where the design expects it (a delay approximation of the lag; constant spin only).
    """

    name = "split-zoh"

    def __init__(
        self,
        *,
        cycle: float = 1.0,
        n: int = 4,
        Q: ArrayLike = FIG4_Q,
        a: float = 1e-4,
        b: float = 1e-2,
        design: str = "exact",
        phase: str = "centered",
        sweep_amplitude: float | None = None,
        penalty_form: str = "literal",
        params: VehicleParams = DEFAULT_PARAMS,
        force_limit: float | None = None,
        lag_compensation: bool = False,
    ) -> None:
        self.cycle = positive_number(cycle, "cycle")
        if not isinstance(lag_compensation, bool):
            raise InputError(f"lag_compensation must be True or False, got {lag_compensation!r}")
        if lag_compensation and sweep_amplitude is not None:
            raise InputError("lag_compensation applies to the constant spin, not to the sweep")
        self.n = _validate_n(n)
        self.Q = weight_matrix(Q, 6, "Q")
        self.a = positive_number(a, "a")
        self.b = positive_number(b, "b", allow_zero=True)
        if sweep_amplitude is not None:
            sweep_amplitude = positive_number(sweep_amplitude, "sweep_amplitude")
            if sweep_amplitude > math.pi:
                raise InputError(f"sweep_amplitude must be <= pi rad, got {sweep_amplitude!r}")
        self.sweep_amplitude = sweep_amplitude
        self.design_model, self.phase = design, phase
        self.params = params
        limit = params.max_vectored_thrust if force_limit is None else force_limit
        self.force_limit = positive_number(limit, "force_limit")
        self.omega = 2.0 * math.pi / self.cycle
        self.lag_compensation = lag_compensation
        #: Azimuth lag of the drive's lock behind the design azimuth (rad), ``omega tau``.
        self.phase_lag = self.omega * params.thrust_time_constant if lag_compensation else 0.0
        self.alpha0 = -math.pi / self.n if phase == "centered" else 0.0
        if sweep_amplitude is not None:
            self.alpha0 = sweep_amplitude
        self.Phi, self.Gamma = cycle_model(
            self.cycle,
            self.n,
            design=design,
            phase=phase,
            sweep_amplitude=sweep_amplitude,
            params=params,
        )
        self.augmented: AugmentedDesign = thrust_change_penalty(
            self.Phi, self.Gamma, self.Q, self.a, self.b, form=penalty_form
        )
        aug = self.augmented
        self.lqr: LQRResult = dlqr(aug.Phi, aug.Gamma, aug.Q, aug.R, aug.N)
        self.K = self.lqr.K
        self.update_period = None if sweep_amplitude is not None else self.cycle / self.n
        # the sweep starts each cycle at rest (alpha_dot = 0 at t_k); the spin at omega
        self.steady_assembly_rate = 0.0 if sweep_amplitude is not None else self.omega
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
        self._reset_state(float(measurement.t), float(measurement.assembly_angle))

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
            return PlantCommand(
                vectored_thrust=float(self._u[i]),
                assembly_angle=self.alpha_lock + self.omega * tau,
                assembly_rate=self.omega,
                subinterval=i + 1,
            )
        k = math.floor(tau / self.cycle + 1e-9)
        if k != self._cycle_index:
            self._cycle_index = k
            self._new_cycle(measurement)
        phase_t = tau - k * self.cycle
        i = min(int(phase_t / (self.cycle / self.n) + 1e-9), self.n - 1)
        arg = self.omega * phase_t
        amp = self.sweep_amplitude
        return PlantCommand(
            vectored_thrust=float(self._u[i]),
            assembly_angle=self.alpha_lock - amp + amp * math.cos(arg),
            assembly_rate=-amp * self.omega * math.sin(arg),
            subinterval=i + 1,
        )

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
            "name": self.name,
            "update_period": self.update_period,
            "cycle_s": self.cycle,
            "n": self.n,
            "a": self.a,
            "b": self.b,
            "design": self.design_model,
            "phase": self.phase,
            "alpha0_rad": self.alpha0,
            "lag_compensation_rad": self.phase_lag,
            "sweep_amplitude_rad": self.sweep_amplitude,
            "Q_diag": np.diag(self.Q).tolist(),
            "force_limit_N": self.force_limit,
            "closed_loop_pole_moduli": sorted(float(abs(p)) for p in self.lqr.poles),
        }
