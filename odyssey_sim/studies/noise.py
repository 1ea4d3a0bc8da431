"""Noise and disturbance rejection: predicted from the design, then measured on the MuJoCo plant.

Every held DOF of the controller is predicted and measured (``X, Z, θ`` for the paper's
vehicle, ``X, Y, ψ`` for CSAD, ...), in the controller's ``held_dofs`` order.

Prediction (no simulation). The closed loop is a linear stochastic system driven by white
noises: the body-force disturbance ``w`` (N, body forces along the held translational DOFs at
the CG, std ``σ_w`` per axis, drawn afresh at every controller command and held) and the
measurement noise. Its stationary covariance ``Σ`` comes from a discrete Lyapunov equation
(:func:`scipy.linalg.solve_discrete_lyapunov`); the predicted standard deviations are
``sqrt(diag Σ)`` of the held DOFs at the sample instants ``t_k`` (period ``h``).

* ``truth`` estimator: the controller sees ``x + n``, ``n`` the scenario's state noise
  (``Scenario.noise_std``, on ``X, Z, θ`` and their rates; the other DOFs are seen exactly),
  drawn at every controller call (only the cycle-start ones are used by a lifted design).
  ``ξ = [z; d]`` (the design model's state and the eq. 8 delay state ``d``), on the design
  model at the design instants.
* ``kalman``: the multi-rate filter in the loop (:mod:`odyssey_sim.closed_loop.estimation`).
  The loop is periodic over ``T_p`` (1 s: the least common multiple of the cycle or call
  period and every sensor period) on the grid of filter events ``h_e`` (their greatest
  common divisor: 10 ms for split-ZOH, the 2 ms call period of a continuous controller).
  The plant is the filter's own model with the thrust lag (the true ``s``: state, lag, held
  disturbance, USBL clone), the filter's estimate ``ŝ`` and the controller's memory (its
  levels, delay and tracked lag state) form the joint state ``ξ = [s; ŝ; m]``; at each event
  ``ξ`` is updated by the filter's periodic steady-state gain (its covariance recursion run
  to convergence on the sensor schedule), cloned at a USBL trigger, commanded at a call (the
  disturbance redrawn), and propagated by the exact sub-step maps. The monodromy ``Φ_p`` and
  noise ``N_p`` of one period give ``Σ_0 = Φ_p Σ_0 Φ_pᵀ + N_p``; the std is the mean of the
  variances at the sample instants of the period. The same ``Σ`` gives the predicted
  estimation error ``x - x̂`` at the instants; the filter's own ``P`` (which also assumes the
  model-error moment) is reported beside it. The filter is the one every ``--estimator
  kalman`` run builds, designed for a held disturbance of ``DEFAULT_DISTURBANCE_STD`` (5 N)
  whatever the true ``σ_w`` (``0`` too: the sensor noise alone, as on ``noisy``), so off
  ``σ_w = 5 N`` it is mismatched and the prediction is that of the mismatched loop.

Lifted designs (split-ZOH, ``u[k]`` the ``n`` levels per unit, ``u = -K [ẑ; d]``, the lag
state of a lag-aware design tracked by the controller itself) and continuous controllers with
a plain gain (direct LQR, ``u = -K x̂`` on an ideal wrench) are predicted; other combinations
raise :class:`InputError`.

Also from the design: the disturbance-to-position sensitivity (steady offset of each held
translational DOF per N of a constant body force along it, m/N, from the design loop's DC
gain) and the closed-loop bandwidth, defined as the natural frequency ``|ln z| / h`` (rad/s)
of the slowest closed-loop pole of the design loop (``truth``, noise-free).

Measurement: long runs from hover (zero initial offset, :func:`hover_start`) on the MuJoCo plant
built by the run builder (:func:`~odyssey_sim.closed_loop.build.build_run`, thrust lag on, as in
every study), a fresh seeded disturbance ``w`` held over every controller call
(:meth:`~odyssey_sim.plant.simulator.Simulator.set_body_wrench`), the first
:data:`TRANSIENT_S` s dropped; sample standard deviation of the true held DOFs at the instants
(and, with ``kalman``, of the estimation error ``x̂ - x`` of ``X, Z, θ``). The model neglects
what the plant has and the linear model does not (the quadratic drag, the drive's transient;
with ``truth`` also the 68 ms thrust lag unless the design includes it): the measured/
predicted ratio shows how much that matters.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from odyssey_sim.closed_loop.build import BuiltRun, RunOptions, build_run
from odyssey_sim.closed_loop.estimation import (
    DEFAULT_DISTURBANCE_STD,
    ESTIMATORS,
    VERTICAL_PLANE,
    channel_angles,
    disturbance_input,
    lifted_model_of,
    plant_model,
)
from odyssey_sim.closed_loop.scenarios import Scenario, get_scenario
from odyssey_sim.closed_loop.sensors import CHANNEL_STATES, NAV_SUITE, SensorSuite
from odyssey_sim.errors import InputError
from odyssey_sim.held_state import held_state
from odyssey_sim.interfaces import Controller
from odyssey_sim.linear.discretize import split_zoh, zoh
from odyssey_sim.linear.estimator import MultiRateKalmanFilter, SubstepMaps, clone_map
from odyssey_sim.linear.model import control_point, hover_linear_model
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP
from odyssey_sim.registry import make_controller
from odyssey_sim.validation import choice, integer, real_number

#: Start-up transient dropped from the measured series (s).
TRANSIENT_S = 30.0
DEFAULT_DURATION_S = 600.0
#: The paper vehicle's held DOFs (the default controller's).
DOFS: tuple[str, ...] = VERTICAL_PLANE
#: Body-force axis (Fossen body x, y, z) of each translational DOF.
FORCE_AXIS: dict[str, int] = {"X": 0, "Y": 1, "Z": 2}
#: Rotational DOFs (rad) among the held ones; the others are in m.
ROTATIONS: tuple[str, ...] = ("phi", "theta", "psi")
#: The total actuator force (N) the default disturbance std (:data:`DEFAULT_DISTURBANCE_STD`,
#: 5 N) belongs to: Odyssey IV's 300 N; other vehicles scale it (:func:`default_disturbance`).
REFERENCE_THRUST_N = 300.0
#: A predicted std (m or rad) below this is "not excited" (:attr:`NoiseResult.ratio`).
UNEXCITED_STD = 1e-12
#: Most filter periods run to find its periodic steady-state covariance.
MAX_FILTER_PERIODS = 400


@dataclass
class NoiseResult:
    """Predicted and measured standard deviations (m or rad, per held DOF) and the design
    figures; ``estimation`` (``kalman`` only): the estimation error of ``X, Z, θ``."""

    controller: str
    estimator: str
    scenario: str
    disturbance_std_N: float
    duration_s: float
    predicted_std: dict[str, float]
    measured_std: dict[str, float]
    bandwidth_rad_s: float
    sensitivity_m_per_N: dict[str, float]
    samples: int
    period_s: float
    series: np.ndarray = field(repr=False, default_factory=lambda: np.zeros((0, 3)))
    vehicle: str = "odyssey4"
    dofs: tuple[str, ...] = DOFS
    estimation: dict[str, dict[str, float]] | None = None

    @property
    def ratio(self) -> dict[str, float]:
        """Measured / predicted std per DOF; NaN (JSON ``null``) for a DOF the noises do not
        excite (predicted below :data:`UNEXCITED_STD`: e.g. the Otter's yaw, which neither
        the surge disturbance nor the ``X`` noise reaches), whose ratio is one of roundoff."""
        return {
            d: (
                self.measured_std[d] / self.predicted_std[d]
                if self.predicted_std[d] > UNEXCITED_STD
                else float("nan")
            )
            for d in self.dofs
        }

    def to_json(self) -> dict[str, object]:
        out: dict[str, object] = {
            "controller": self.controller,
            "vehicle": self.vehicle,
            "estimator": self.estimator,
            "scenario": self.scenario,
            "dofs": list(self.dofs),
            "duration_s": self.duration_s,
            "disturbance_std_N": self.disturbance_std_N,
            "predicted_std": self.predicted_std,
            "measured_std": self.measured_std,
            "ratio_measured_to_predicted": {
                d: (None if math.isnan(v) else v) for d, v in self.ratio.items()
            },
            "bandwidth_rad_s": self.bandwidth_rad_s,
            "sensitivity_m_per_N": self.sensitivity_m_per_N,
            "samples": self.samples,
            "period_s": self.period_s,
        }
        if self.estimation is not None:
            out["estimation_error_std"] = self.estimation
        return out


@dataclass
class KalmanPrediction:
    """The periodic prediction with the filter in the loop (module docstring): std of the held
    DOFs, predicted estimation-error std and the filter's own std of ``X, Z, θ`` at the sample
    instants, the sample period ``h`` and the event grid ``h_e`` (s)."""

    std: dict[str, float]
    error_std: dict[str, float]
    filter_std: dict[str, float]
    h: float
    event_s: float


def default_disturbance(vehicle: Any) -> float:
    """The default disturbance std (N per axis): 1/60 of the vehicle's total actuator force
    (every thruster's limit summed, or the ideal wrench's force limit when it has no
    thruster) — 5 N on Odyssey IV and its twin, 0.15 N on the 1:90 CSAD model, 40 kN on the
    supply vessel. Why scaled: the loop must be probed in the same (linear) regime on every
    vehicle; 5 N on CSAD is more than half of its 9 N of thrust in all and drives it 0.4 m
    (docs/findings.md §11), on the 6000 t supply vessel it moves nothing the sensors see."""
    limits = [t.max_thrust for u in vehicle.azimuth_units for t in u.thrusters]
    limits += [t.max_thrust for t in vehicle.fixed_thrusters]
    total = float(sum(limits))
    if total <= 0.0 and vehicle.ideal_wrench is not None:
        total = float(vehicle.ideal_wrench.force_limit)
    return DEFAULT_DISTURBANCE_STD * total / REFERENCE_THRUST_N


# ---- prediction --------------------------------------------------------------------------------
def _disturbed(dofs: tuple[str, ...]) -> tuple[str, ...]:
    """The held DOFs the body-force disturbance acts along (the translational ones)."""
    return tuple(d for d in dofs if d in FORCE_AXIS)


def _design_loop(controller: Controller, period: float):
    """``(Φ, Γ, Gw, K_z, K_d, q, lifted, E_n)`` of the controller's design loop at its instants;
    ``E_n`` (q×6 or ``None``) is where the state noise enters the loop's state directly (the
    integral of a measured position, :func:`_vessel_loop`), besides through the gain."""
    vehicle = controller.vehicle
    dofs = tuple(getattr(controller, "held_dofs", vehicle.held_dofs))
    lifted = lifted_model_of(controller)
    if lifted is not None:
        Phi, Gamma, widths = lifted
        if dofs == VERTICAL_PLANE:
            unit = vehicle.azimuth_units[0]
            A = hover_linear_model(vehicle, point=unit.axis_point).A
            Bd = disturbance_input(vehicle)
        else:
            model = controller.model
            A = model.A
            Bd = model.force_input[:, [dofs.index(d) for d in _disturbed(dofs)]]
        _, Gw6 = split_zoh(A, [Bd] * len(widths), widths)
        q = Phi.shape[0]
        Gw = np.vstack([Gw6, np.zeros((q - Gw6.shape[0], Gw6.shape[1]))])
        K = np.asarray(controller.K)
        return Phi, Gamma, Gw, K[:, :q], K[:, q:], q, True, None
    K = getattr(controller, "K", None)
    vessel = _vessel_loop(controller, period)
    if vessel is not None:
        Phi, Gamma, Gw, G, E_n = vessel
        return Phi, Gamma, Gw, G, np.zeros((Gamma.shape[1], 0)), Phi.shape[0], False, E_n
    if K is None or np.asarray(K).shape != (2, 6) or dofs != VERTICAL_PLANE:
        raise InputError(
            f"noise: --controller {controller.name} has no linear prediction (it needs a "
            "lifted design, a vessel-loop LQR as dp-allocation's, or a plain 2x6 force gain on "
            "X, Z, theta)",
            "controller",
        )
    m = hover_linear_model(vehicle, point=control_point(vehicle))
    Phi, Gamma = zoh(m.A, m.B, period)
    _, Gw = zoh(m.A, disturbance_input(vehicle), period)
    return Phi, Gamma, Gw, np.asarray(K, dtype=float), np.zeros((2, 0)), 6, False, None


def _vessel_loop(
    controller: Controller, h: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None] | None:
    """``(Φ, Γ, Gw, G, E_n)`` of a continuous vessel-loop design on the held model sampled at
    its call period ``h``, else ``None``.

    The design: ``ẋ = A x + B_τ τ`` (``x = [q; q̇]``), ``τ = -U (K x + K_i z)`` (``U K``: the LQR
    gain on the wrench coordinates ``w``, ``τ = U w``, as ``dp-allocation`` designs it; ``K_i``
    its integral gain, absent without integral action). ``τ`` and the disturbance are held
    over each call (exact ZOH of ``A``); with integral action the state is ``[x; z]`` and the
    controller's own integrator ``z ← z + h Uᵀ q̃`` (Euler, after the command, on the *measured*
    position ``q̃ = q + n``: ``E_n`` carries that ``h n`` into ``z``). The prediction is the
    design's: the allocation is taken to deliver ``τ`` exactly (no saturation, no slew, the
    integral's anti-windup idle), which the measured run then tests."""
    model = getattr(controller, "model", None)
    basis = getattr(controller, "basis", None)
    K = getattr(controller, "K", None)
    if not getattr(controller, "continuous_time", False) or basis is None or K is None:
        return None
    A = getattr(model, "A", None)
    B_tau = getattr(model, "force_input", None)
    if A is None or B_tau is None:
        return None
    U = np.asarray(basis, dtype=float)
    A, B_tau = np.asarray(A, dtype=float), np.asarray(B_tau, dtype=float)
    G = U @ np.asarray(K, dtype=float)
    if G.shape != (B_tau.shape[1], A.shape[0]):
        return None
    dofs = tuple(controller.held_dofs)
    Phi, Gamma = zoh(A, B_tau, h)
    _, Gw = zoh(A, B_tau[:, [dofs.index(d) for d in _disturbed(dofs)]], h)
    if getattr(controller, "integral_time", None) is None:
        return Phi, Gamma, Gw, G, None
    d, n, r = len(dofs), A.shape[0], U.shape[1]
    Phi_a = np.zeros((n + r, n + r))
    Phi_a[:n, :n] = Phi
    Phi_a[n:, :d] = h * U.T  # z[k+1] = z[k] + h Uᵀ q[k]
    Phi_a[n:, n:] = np.eye(r)
    pad = np.zeros((r, Gamma.shape[1]))
    G_a = np.hstack([G, U @ np.asarray(controller.K_i, dtype=float)])
    E_n = np.zeros((n + r, 6))
    E_n[n:] = h * U.T @ _noise_map(dofs, n)[:d]
    return Phi_a, np.vstack([Gamma, pad]), np.vstack([Gw, pad[:, : Gw.shape[1]]]), G_a, E_n


def _dc_and_bandwidth(
    Acl: np.ndarray, Bw: np.ndarray, h: float, dofs: tuple[str, ...], n_w: int
) -> tuple[dict[str, float], float]:
    """DC gain of each disturbed DOF per N of a constant force along it (all held values
    equal) and the slowest pole's natural frequency (rad/s)."""
    forced = _disturbed(dofs)
    per_w = len(forced)
    E = np.zeros((Bw.shape[1], per_w))
    for i in range(n_w):
        for j in range(per_w):
            E[per_w * i + j, j] = 1.0
    dc = np.linalg.solve(np.eye(Acl.shape[0]) - Acl, Bw @ E)
    z = np.linalg.eigvals(Acl)
    z = z[np.abs(z) > 1e-12]
    bw = float(np.min(np.abs(np.log(z.astype(complex))))) / h
    return {d: float(dc[dofs.index(d), j]) for j, d in enumerate(forced)}, bw


def _noise_map(dofs: tuple[str, ...], q: int) -> np.ndarray:
    """``S`` (q×6): the scenario's paper-state noise on the held state ``[q; q̇]``."""
    S = np.zeros((q, 6))
    n = len(dofs)
    for i, d in enumerate(dofs):
        if d in VERTICAL_PLANE:
            j = VERTICAL_PLANE.index(d)
            S[i, j] = S[n + i, 3 + j] = 1.0
    return S


def _call_period(controller: Controller) -> float:
    from odyssey_sim.closed_loop.runner import update_period

    return float(update_period(controller, DEFAULT_TIMESTEP))


def predict(
    controller: Controller,
    estimator: str,
    scenario: Scenario,
    disturbance_std: float,
    suite: SensorSuite = NAV_SUITE,
    period: float | None = None,
) -> tuple[dict[str, float], float, dict[str, float], float]:
    """``(predicted_std, bandwidth_rad_s, sensitivity_m_per_N, h)`` (module docstring)."""
    pred, bw, sens, h, _ = _predict(controller, estimator, scenario, disturbance_std, suite, period)
    return pred, bw, sens, h


def _predict(
    controller: Controller,
    estimator: str,
    scenario: Scenario,
    disturbance_std: float,
    suite: SensorSuite = NAV_SUITE,
    period: float | None = None,
) -> tuple[dict[str, float], float, dict[str, float], float, KalmanPrediction | None]:
    dofs = tuple(getattr(controller, "held_dofs", controller.vehicle.held_dofs))
    nq = len(dofs)
    h = _call_period(controller) if period is None else period
    Phi, Gamma, Gw, Kz, Kd, q, lifted, E_n = _design_loop(controller, h)
    if lifted:
        h = float(controller.cycle_s)
    nd = Kd.shape[1]
    m = Gamma.shape[1]
    r = Gw.shape[1]
    ed = np.zeros((nd, m))
    if nd:  # d_j[k+1] = the last level of unit j in cycle k
        n = int(controller.n)
        for j in range(nd):
            ed[j, j * n + n - 1] = 1.0
    # ---- design loop (noise-free truth): bandwidth and sensitivity ----
    A0 = np.block([[Phi - Gamma @ Kz, -Gamma @ Kd], [-ed @ Kz, -ed @ Kd]])
    B0 = np.vstack([Gw, np.zeros((nd, r))])
    per_w = max(len(_disturbed(dofs)), 1)
    sens, bw = _dc_and_bandwidth(A0, B0, h, dofs, r // per_w)
    if estimator == "truth":
        # u = -Kz (z + S n) - Kd d, n the scenario's state noise on the paper state
        W = disturbance_std**2 * np.eye(r)
        S = _noise_map(dofs, q)
        Nn = np.diag(np.asarray(scenario.noise_std, dtype=float) ** 2)
        Bn = np.vstack([-Gamma @ Kz @ S + (0.0 if E_n is None else E_n), -ed @ Kz @ S])
        Sigma = solve_discrete_lyapunov(A0, B0 @ W @ B0.T + Bn @ Nn @ Bn.T)
        std = np.sqrt(np.maximum(np.diag(Sigma)[:nq], 0.0))
        return dict(zip(dofs, map(float, std), strict=True)), bw, sens, h, None
    kp = kalman_prediction(controller, disturbance_std, suite)
    return kp.std, bw, sens, h, kp


def _fraction(x: float) -> Fraction:
    return Fraction(x).limit_denominator(1_000_000)


def _gcd(values: list[Fraction]) -> Fraction:
    g = values[0]
    for v in values[1:]:
        g = Fraction(math.gcd(g.numerator * v.denominator, v.numerator * g.denominator)) / (
            g.denominator * v.denominator
        )
    return g


def _lcm(values: list[Fraction]) -> Fraction:
    out = values[0]
    for v in values[1:]:
        out = out * v / _gcd([out, v])
    return out


def _multiple(t: Fraction, of: Fraction) -> bool:
    return (t / of).denominator == 1


@dataclass
class _Law:
    """The controller's law in the joint loop: memory size, what it commands at a call and
    which levels are in force after call ``i``."""

    size: int
    call: Callable[[int], tuple[np.ndarray, np.ndarray]]  # call i -> (from ŝ[:6], from m)
    in_force: Callable[[int], np.ndarray]  # call i -> C (channels × size)
    calls_per_cycle: int


def _law(controller: Controller, n_channels: int) -> _Law:
    """The linear law ``m ← M_x x̂ + M_m m`` at call ``i`` and the levels ``C_i m`` it holds."""
    lifted = lifted_model_of(controller)
    if lifted is not None:
        Phi, Gamma, _ = lifted
        qd = Phi.shape[0]
        K = np.asarray(controller.K, dtype=float)
        Kz, Kd = K[:, :qd], K[:, qd:]
        n = int(controller.n)
        lev = Gamma.shape[1]
        k = len(controller.vehicle.azimuth_units)
        nf = lev - k * n
        if n_channels != k + nf:
            raise InputError("noise: the filter's channels do not match the design", "controller")
        nl = qd - 6
        size = lev + nl
        D = np.zeros((Kd.shape[1], lev))
        for j in range(Kd.shape[1]):
            D[j, j * n + n - 1] = 1.0
        a = float(getattr(controller.design, "lag_a", 0.0)) if nl else 0.0
        g = np.asarray(getattr(controller.design, "lag_g", np.zeros(0)), dtype=float)
        Mx0 = np.zeros((size, 6))
        Mx0[:lev] = -Kz[:, :6]
        Mm0 = np.zeros((size, size))
        Mm0[:lev, :lev] = -Kd @ D
        if nl:
            Mm0[:lev, lev:] = -Kz[:, 6:qd]
            # f ← a f + g · u_new[:n], u_new = Mx0 x + Mm0 m
            Mx0[lev:] = g[None, :n] @ Mx0[:n]
            Mm0[lev:] = g[None, :n] @ Mm0[:n]
            Mm0[lev:, lev:] += a
        keep = np.eye(size)

        def call(i: int) -> tuple[np.ndarray, np.ndarray]:
            return (Mx0, Mm0) if i == 0 else (np.zeros((size, 6)), keep)

        def in_force(i: int) -> np.ndarray:
            C = np.zeros((n_channels, size))
            for j in range(k):
                C[j, j * n + i] = 1.0
            for f in range(nf):
                C[k + f, k * n + f] = 1.0
            return C

        return _Law(size, call, in_force, n)
    K = getattr(controller, "K", None)
    if K is None or np.asarray(K).shape != (2, 6) or not controller.uses_ideal_wrench:
        raise InputError(
            f"noise: no kalman prediction for controller {controller.name!r} (needs a lifted "
            "design or a plain 2x6 ideal-force gain)",
            "controller",
        )
    K = np.asarray(K, dtype=float)
    C = np.eye(2)
    return _Law(2, lambda i: (-K, np.zeros((2, 2))), lambda i: C, 1)


def kalman_prediction(
    controller: Controller,
    disturbance_std: float,
    suite: SensorSuite = NAV_SUITE,
    filter_disturbance_std: float = DEFAULT_DISTURBANCE_STD,
) -> KalmanPrediction:
    """The stationary std with the multi-rate filter in the loop (module docstring).

    ``disturbance_std`` (N) is the true held disturbance; ``filter_disturbance_std`` (N) the
    one the filter is designed for: the run builder's filter (the measured runs', as every
    ``--estimator kalman`` run) assumes :data:`DEFAULT_DISTURBANCE_STD` whatever the true
    disturbance, so its gains come from that, and the joint loop redraws the true one."""
    dofs = tuple(getattr(controller, "held_dofs", controller.vehicle.held_dofs))
    pm, keys = plant_model(controller)  # the plant's lag on, as in the measured runs
    maps = SubstepMaps(pm)
    law = _law(controller, len(keys))
    q, nm = pm.q, law.size
    lifted = lifted_model_of(controller) is not None
    call = _fraction(controller.update_period if lifted else _call_period(controller))
    sample = _fraction(float(controller.cycle_s)) if lifted else call
    periods = {n: _fraction(1.0 / suite.channel(n).rate_hz) for n in CHANNEL_STATES}
    latency = _fraction(suite.usbl.latency_s)
    grid = [call, sample, *periods.values()] + ([latency] if latency else [])
    h_e = _gcd(grid)
    T_p = _lcm([sample, call, *periods.values()])
    n_events = int(T_p / h_e)
    if n_events > 200_000:
        raise InputError("noise: the sensor and control periods have no short common period")
    std = {n: suite.channel(n).std for n in CHANNEL_STATES}
    angles0 = dict(getattr(controller, "steady_unit_angles", {}))
    rates0 = dict(getattr(controller, "steady_unit_rates", {}))
    rates = np.array([float(rates0.get(k.name, 0.0)) if k.kind == "unit" else 0.0 for k in keys])
    w = float(h_e)
    Qf = maps.noise(w)
    events = []
    for j in range(n_events):
        t = j * h_e
        delivered = {n: _multiple(t, periods[n]) for n in CHANNEL_STATES}
        delivered["usbl"] = _multiple((t - latency) % T_p, periods["usbl"])  # the fix arrives
        chans = tuple(n for n in CHANNEL_STATES if delivered[n])
        angles = {
            k: float(angles0.get(k, 0.0)) + float(rates0.get(k, 0.0)) * float(t) for k in angles0
        }
        F, G = maps.transition(w, channel_angles(angles, keys), rates)
        i_call = int(t / call) % law.calls_per_cycle if _multiple(t, call) else None
        last_call = int(t / call) % law.calls_per_cycle
        events.append(
            {
                "channels": chans,
                "trigger": _multiple(t, periods["usbl"]),
                "call": i_call,
                "in_force": law.in_force(last_call),
                "F": F.copy(),
                "G": G.copy(),
                "sample": _multiple(t, sample),
            }
        )
    # ---- the filter's periodic steady-state covariance (its own recursion) ----
    P0 = np.eye(q) * 1e-4
    kf = MultiRateKalmanFilter(pm, std, filter_disturbance_std, np.zeros(q), P0)
    gains: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * n_events
    post_std: list[np.ndarray | None] = [None] * n_events
    previous = None
    for _ in range(MAX_FILTER_PERIODS):
        for j, ev in enumerate(events):
            gains[j] = kf.gain(ev["channels"]) if ev["channels"] else None
            post_std[j] = np.sqrt(np.maximum(np.diag(kf.P)[:3], 0.0))
            if ev["trigger"]:
                kf.clone()
            if ev["call"] is not None:
                kf.reset_disturbance()
            kf.P = ev["F"] @ kf.P @ ev["F"].T + Qf
        if previous is not None and np.allclose(kf.P, previous, rtol=1e-10, atol=1e-16):
            break
        previous = kf.P.copy()
    else:
        raise InputError("noise: the filter's covariance did not settle to a periodic one")
    # ---- the joint loop over one period: ξ = [s; ŝ; m] ----
    T = clone_map(pm)
    ds = pm.d_slice
    n_xi = 2 * q + nm
    S_, H_, M_ = slice(0, q), slice(q, 2 * q), slice(2 * q, n_xi)

    def ops(ev, j):
        """The event's operations ``(A, N)``: ξ ← A ξ + noise of covariance N."""
        out = []
        if gains[j] is not None:
            K, H, R = gains[j]
            A = np.eye(n_xi)
            A[H_, S_] = K @ H
            A[H_, H_] = np.eye(q) - K @ H
            B = np.zeros((n_xi, H.shape[0]))
            B[H_] = K
            out.append((A, B @ R @ B.T))
        if ev["trigger"]:
            A = np.eye(n_xi)
            A[S_, S_] = T
            A[H_, H_] = T
            out.append((A, None))
        if ev["call"] is not None:
            Mx, Mm = law.call(ev["call"])
            A = np.eye(n_xi)
            A[M_, H_] = 0.0
            A[M_, H_.start : H_.start + 6] = Mx
            A[M_, M_] = Mm
            # the new held disturbance: true d redrawn, the filter's mean reset
            A[q + ds.start : q + ds.stop] = 0.0
            A[ds.start : ds.stop] = 0.0
            N = np.zeros((n_xi, n_xi))
            N[ds, ds] = disturbance_std**2 * np.eye(pm.r)
            out.append((A, N))
        A = np.eye(n_xi)
        GC = ev["G"] @ ev["in_force"]
        A[S_, S_] = ev["F"]
        A[S_, M_] = GC
        A[H_, H_] = ev["F"]
        A[H_, M_] = GC
        out.append((A, None))
        return out

    steps = [ops(ev, j) for j, ev in enumerate(events)]
    Phi_p = np.eye(n_xi)
    N_p = np.zeros((n_xi, n_xi))
    for seq in steps:
        for A, N in seq:
            Phi_p = A @ Phi_p
            N_p = A @ N_p @ A.T + (0.0 if N is None else N)
    Sigma = solve_discrete_lyapunov(Phi_p, 0.5 * (N_p + N_p.T))
    nq = len(dofs)
    var = np.zeros(nq)
    err = np.zeros(3)
    fstd = np.zeros(3)
    count = 0
    E = np.zeros((3, n_xi))
    E[:, :3] = np.eye(3)
    E[:, q : q + 3] = -np.eye(3)
    for j, (ev, seq) in enumerate(zip(events, steps, strict=True)):
        updated = gains[j] is not None
        if ev["sample"]:
            count += 1
            var += np.diag(Sigma)[:nq]
            fstd += post_std[j] ** 2
            if not updated:
                err += np.diag(E @ Sigma @ E.T)
        for i, (A, N) in enumerate(seq):
            Sigma = A @ Sigma @ A.T + (0.0 if N is None else N)
            if i == 0 and updated and ev["sample"]:  # after the update at the sample instant
                err += np.diag(E @ Sigma @ E.T)
    names = VERTICAL_PLANE
    return KalmanPrediction(
        std=dict(zip(dofs, map(float, np.sqrt(var / count)), strict=True)),
        error_std=dict(zip(names, map(float, np.sqrt(err / count)), strict=True)),
        filter_std=dict(zip(names, map(float, np.sqrt(fstd / count)), strict=True)),
        h=float(sample),
        event_s=float(h_e),
    )


# ---- measurement -------------------------------------------------------------------------------
def hover_start(scenario: Scenario) -> Scenario:
    """``scenario`` started at hover (zero pose and velocity): the measured runs' start, so the
    statistics are the stationary ones, not the decay of an initial offset."""
    return scenario.replace(
        name=f"{scenario.name}@hover",
        initial_state=(0.0,) * 6,
        initial_pose=None,
        initial_velocity=None,
    )


def measurement_run(
    controller: Controller,
    estimator: str,
    scenario: Scenario,
    duration: float,
    seed: int = 0,
    on_command: Callable[[Any], None] | None = None,
) -> BuiltRun:
    """The measured run, built (not started): :func:`hover_start` of ``scenario``, ``duration``
    s, sensor noise and estimator seeded by ``seed``, ``on_command`` after every command."""
    options = RunOptions(
        scenario=hover_start(scenario), duration=duration, seed=seed, estimator=estimator
    )
    return build_run(controller, options, log=False, start_loop=False, on_command=on_command)


def measure(
    controller: Controller,
    estimator: str,
    scenario: Scenario,
    disturbance_std: float,
    duration: float,
    seed: int = 0,
) -> tuple[dict[str, float], np.ndarray, float]:
    """``(measured_std, series (N, d) of the held DOFs at the instants, period h)``
    (:func:`measure_all` without the estimation error)."""
    meas, series, h, _ = measure_all(
        controller, estimator, scenario, disturbance_std, duration, seed
    )
    return meas, series, h


def measure_all(
    controller: Controller,
    estimator: str,
    scenario: Scenario,
    disturbance_std: float,
    duration: float,
    seed: int = 0,
) -> tuple[dict[str, float], np.ndarray, float, dict[str, dict[str, float]] | None]:
    """``(measured_std, series, h, estimation)``.

    The run is built by :func:`~odyssey_sim.closed_loop.build.build_run` on
    :func:`hover_start` of ``scenario`` (plant, start state, sensor noise and estimator seeded
    by ``seed``, as ``odyssey-sim run`` builds them); after every controller command a fresh
    disturbance ``w ~ N(0, σ_w² I)`` (N, body forces along the held translational DOFs) is
    drawn and held, and the true held DOFs are sampled at the first call at or after each
    instant ``t_k = k h``. With ``kalman``, ``estimation`` holds the sample std of the
    estimation error ``x̂ - x`` of ``X, Z, θ`` at the instants (``measured``) and the filter's
    RMS std there (``filter``); else ``None``.
    """
    rng = np.random.default_rng([int(seed), 11])
    dofs = tuple(getattr(controller, "held_dofs", controller.vehicle.held_dofs))
    axes = [FORCE_AXIS[d] for d in _disturbed(dofs)]
    lifted = lifted_model_of(controller) is not None
    rows: list[np.ndarray] = []
    errors: list[np.ndarray] = []
    next_sample = [0.0]
    h_box: list[float] = []

    def disturb(loop) -> None:  # after each controller command (ClosedLoop.on_command)
        sim = loop.sim
        if sim.time + 0.5 * sim.dt >= next_sample[0]:
            x = held_state(sim.measurement(), dofs)
            rows.append(np.concatenate(([sim.time], x[: len(dofs)])))
            est = getattr(loop.estimator, "filter", None)
            if est is not None:
                e = est.state[:3] - sim.paper_state()[:3]
                errors.append(np.concatenate(([sim.time], e, est.state_std[:3])))
            next_sample[0] += h_box[0]
        w = disturbance_std * rng.standard_normal(len(axes))
        force = [0.0, 0.0, 0.0]
        for a, v in zip(axes, w, strict=True):
            force[a] = float(v)
        sim.set_body_wrench(tuple(force))

    built = measurement_run(controller, estimator, scenario, duration, seed, disturb)
    loop = built.loop
    h_box.append(float(controller.cycle_s) if lifted else loop.period)
    loop.start()
    loop.advance(built.n_steps)
    arr = np.array(rows)
    keep = arr[arr[:, 0] >= TRANSIENT_S, 1:]
    std = keep.std(axis=0, ddof=1)
    estimation = None
    if errors:
        e = np.array(errors)
        e = e[e[:, 0] >= TRANSIENT_S]
        estimation = {
            "measured": dict(
                zip(VERTICAL_PLANE, map(float, e[:, 1:4].std(axis=0, ddof=1)), strict=True)
            ),
            "filter": dict(
                zip(VERTICAL_PLANE, map(float, np.sqrt(np.mean(e[:, 4:7] ** 2, 0))), strict=True)
            ),
        }
    return dict(zip(dofs, map(float, std), strict=True)), keep, h_box[0], estimation


def noise_study(
    controller: str | Controller = "split-zoh",
    estimator: str = "truth",
    *,
    scenario: str | Scenario = "noisy",
    duration: float = DEFAULT_DURATION_S,
    disturbance_std: float | None = None,
    seed: int = 0,
    options: dict[str, object] | None = None,
    vehicle: object = None,
) -> NoiseResult:
    """Predict, then measure (module docstring). ``controller`` a name (built with ``options``
    and, when given, ``vehicle``: a registered name, ``module:function`` or VehicleSpec) or a
    controller; ``duration`` (s) of the measured run, > :data:`TRANSIENT_S` + 10 s;
    ``disturbance_std`` (N per axis) ``None``: :func:`default_disturbance` of its vehicle."""
    choice(estimator, "estimator", ESTIMATORS)
    sc = get_scenario(scenario) if isinstance(scenario, str) else scenario
    duration = real_number(duration, "duration", low=TRANSIENT_S + 10.0, high=1e5)
    if disturbance_std is not None:
        disturbance_std = real_number(disturbance_std, "disturbance_std", low=0.0, high=1e7)
    seed = integer(seed, "seed", low=0)
    if isinstance(controller, str):
        opts = dict(options or {})
        if vehicle is not None:
            opts["vehicle"] = vehicle
        c = make_controller(controller, **opts)
    else:
        c = controller
    if disturbance_std is None:
        disturbance_std = default_disturbance(c.vehicle)
    pred, bw, sens, h, kp = _predict(c, estimator, sc, disturbance_std)
    meas, series, _, est = measure_all(c, estimator, sc, disturbance_std, duration, seed)
    if est is not None and kp is not None:
        est["predicted"] = kp.error_std
        est["filter_predicted"] = kp.filter_std
    return NoiseResult(
        controller=c.name,
        estimator=estimator,
        scenario=sc.name,
        disturbance_std_N=disturbance_std,
        duration_s=duration,
        predicted_std=pred,
        measured_std=meas,
        bandwidth_rad_s=bw,
        sensitivity_m_per_N=sens,
        samples=int(series.shape[0]),
        period_s=h,
        series=series,
        vehicle=c.vehicle.name,
        dofs=tuple(pred),
        estimation=est,
    )
