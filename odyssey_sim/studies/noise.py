"""Noise and disturbance rejection: predicted from the design, then measured on the MuJoCo plant.

Prediction (no simulation). The closed loop of the design model, the controller's gain and the
estimator is a linear stochastic system sampled at the filter / design instants ``t_k``
(period ``h``), driven by white noises: the body-force disturbance ``w`` (N, body ``x`` and
``z`` at the CG, std ``σ_w`` per axis, held per control sample) and the measurement noise
``v``. Its joint state ``ξ`` has the stationary covariance ``Σ`` of the discrete Lyapunov
equation ``Σ = A_cl Σ A_clᵀ + B_cl W B_clᵀ`` (:func:`scipy.linalg.solve_discrete_lyapunov`);
the predicted standard deviations of ``X, Z, θ`` at the instants are ``sqrt(diag Σ)`` there.

* ``truth`` estimator: the controller sees ``x + n``, ``n`` the scenario's state noise
  (``Scenario.noise_std``), drawn at every controller call (only the cycle-start ones are used
  by a lifted design). ``ξ = [z; d]`` (design state and the eq. 8 delay state ``d``).
* ``kalman``: ``ξ = [s; ŝ⁻; d]`` with the clone-augmented true state ``s``, the filter's prior
  ``ŝ⁻`` and its stationary gain (:func:`odyssey_sim.linear.estimator.steady_state_gain`),
  every channel of the navigation suite delivering once per instant (split-ZOH at
  ``Δt = 1 s``: every rate divides 1 Hz; the USBL fix of ``t_{k-1}`` arrives before ``t_k``).

Lifted designs (split-ZOH, ``u[k]`` the ``n`` levels, ``u = -K [ẑ; d]``, the lag state of a
lag-aware design tracked by the controller itself) and, with ``truth``, continuous controllers
with a plain gain (direct LQR, ``u = -K x̂`` at the control period) are predicted; other
combinations (a periodic filter at 500 Hz) raise :class:`InputError`.

Also from the design: the disturbance-to-position sensitivity (steady offset of ``X``, ``Z`` per
N of a constant body force, m/N, from the closed loop's DC gain) and the closed-loop bandwidth,
defined as the natural frequency ``|ln z| / h`` (rad/s) of the slowest closed-loop pole of the
design loop (``truth``, noise-free).

Measurement: long runs from hover (zero initial offset, :func:`hover_start`) on the MuJoCo plant
built by the run builder (:func:`~odyssey_sim.closed_loop.build.build_run`, thrust lag on, as in
every study), a fresh seeded disturbance ``w`` held over every controller call
(:meth:`~odyssey_sim.plant.simulator.Simulator.set_body_wrench`), the first
:data:`TRANSIENT_S` s dropped; sample standard deviation of the true ``X, Z, θ`` at the
instants. The model neglects what the plant has and the design does not (the 68 ms thrust lag
unless the design includes it, the quadratic drag, the drive's transient): the measured/
predicted ratio shows how much that matters.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from odyssey_sim.closed_loop.build import BuiltRun, RunOptions, build_run
from odyssey_sim.closed_loop.estimation import (
    DEFAULT_DISTURBANCE_STD,
    ESTIMATORS,
    disturbance_input,
    filter_model,
    lifted_model_of,
)
from odyssey_sim.closed_loop.scenarios import Scenario, get_scenario
from odyssey_sim.closed_loop.sensors import CHANNEL_STATES, NAV_SUITE, SensorSuite
from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller
from odyssey_sim.linear.discretize import split_zoh, zoh
from odyssey_sim.linear.estimator import (
    clone_map,
    filter_matrices,
    measurement_matrix,
    steady_state_gain,
)
from odyssey_sim.linear.model import control_point, hover_linear_model
from odyssey_sim.registry import make_controller
from odyssey_sim.validation import choice, integer, real_number

#: Start-up transient dropped from the measured series (s).
TRANSIENT_S = 30.0
DEFAULT_DURATION_S = 600.0
DOFS: tuple[str, ...] = ("X", "Z", "theta")


@dataclass
class NoiseResult:
    """Predicted and measured standard deviations (m, m, rad) and the design figures."""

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

    @property
    def ratio(self) -> dict[str, float]:
        return {d: self.measured_std[d] / self.predicted_std[d] for d in DOFS}

    def to_json(self) -> dict[str, object]:
        return {
            "controller": self.controller,
            "estimator": self.estimator,
            "scenario": self.scenario,
            "duration_s": self.duration_s,
            "disturbance_std_N": self.disturbance_std_N,
            "predicted_std": self.predicted_std,
            "measured_std": self.measured_std,
            "ratio_measured_to_predicted": self.ratio,
            "bandwidth_rad_s": self.bandwidth_rad_s,
            "sensitivity_m_per_N": self.sensitivity_m_per_N,
            "samples": self.samples,
            "period_s": self.period_s,
        }


# ---- prediction --------------------------------------------------------------------------------
def _design_loop(controller: Controller, period: float):
    """``(Φ, Γ, Gw, K_z, K_d, q, lifted)`` of the controller's design loop at its instants."""
    vehicle = controller.vehicle
    lifted = lifted_model_of(controller)
    if lifted is not None:
        Phi, Gamma, widths = lifted
        unit = vehicle.azimuth_units[0]
        A = hover_linear_model(vehicle, point=unit.axis_point).A
        _, Gw6 = split_zoh(A, [disturbance_input(vehicle)] * len(widths), widths)
        q = Phi.shape[0]
        Gw = np.vstack([Gw6, np.zeros((q - 6, Gw6.shape[1]))])
        K = np.asarray(controller.K)
        return Phi, Gamma, Gw, K[:, :q], K[:, q:], q, True
    K = getattr(controller, "K", None)
    if K is None or np.asarray(K).shape != (2, 6):
        raise InputError(
            f"noise: no linear prediction for controller {controller.name!r} (needs a lifted "
            "design or a plain 2x6 force gain)",
            "controller",
        )
    m = hover_linear_model(vehicle, point=control_point(vehicle))
    Phi, Gamma = zoh(m.A, m.B, period)
    _, Gw = zoh(m.A, disturbance_input(vehicle), period)
    return Phi, Gamma, Gw, np.asarray(K, dtype=float), np.zeros((2, 0)), 6, False


def _dc_and_bandwidth(Acl: np.ndarray, Bw: np.ndarray, h: float, per_w: int, n_w: int):
    """DC gain of X, Z per N of a constant force (all held values equal) and the slowest
    pole's natural frequency (rad/s)."""
    # a constant force (Fx, Fz): every held pair of w equal
    E = np.zeros((Bw.shape[1], 2))
    for i in range(n_w):
        E[per_w * i, 0] = E[per_w * i + 1, 1] = 1.0
    dc = np.linalg.solve(np.eye(Acl.shape[0]) - Acl, Bw @ E)
    z = np.linalg.eigvals(Acl)
    z = z[np.abs(z) > 1e-12]
    bw = float(np.min(np.abs(np.log(z.astype(complex))))) / h
    return {"X": float(dc[0, 0]), "Z": float(dc[1, 1])}, bw


def predict(
    controller: Controller,
    estimator: str,
    scenario: Scenario,
    disturbance_std: float,
    suite: SensorSuite = NAV_SUITE,
    period: float | None = None,
) -> tuple[dict[str, float], float, dict[str, float], float]:
    """``(predicted_std, bandwidth_rad_s, sensitivity_m_per_N, h)`` (module docstring)."""
    h = controller.update_period if period is None else period
    Phi, Gamma, Gw, Kz, Kd, q, lifted = _design_loop(controller, h)
    if lifted:
        h = float(controller.cycle_s)
    nd = Kd.shape[1]
    m = Gamma.shape[1]
    r = Gw.shape[1]
    ed = np.zeros((nd, m))
    if nd:
        ed[0, -1] = 1.0  # d[k+1] = u_n[k]
    # ---- design loop (noise-free truth): bandwidth and sensitivity ----
    A0 = np.block([[Phi - Gamma @ Kz, -Gamma @ Kd], [-ed @ Kz, -ed @ Kd]])
    B0 = np.vstack([Gw, np.zeros((nd, r))])
    sens, bw = _dc_and_bandwidth(A0, B0, h, 2, r // 2)
    W = disturbance_std**2 * np.eye(r)
    if estimator == "truth":
        # u = -Kz (z + S n) - Kd d, n the scenario's state noise on the paper state
        S = np.zeros((q, 6))
        S[:6, :6] = np.eye(6)
        Nn = np.diag(np.asarray(scenario.noise_std, dtype=float) ** 2)
        Bn = np.vstack([-Gamma @ Kz @ S, -ed @ Kz @ S])
        Sigma = solve_discrete_lyapunov(A0, B0 @ W @ B0.T + Bn @ Nn @ Bn.T)
        std = np.sqrt(np.maximum(np.diag(Sigma)[:3], 0.0))
        return dict(zip(DOFS, map(float, std), strict=True)), bw, sens, h
    if not lifted:
        raise InputError(
            "noise: the kalman prediction needs a lifted (cyclic) design; at a continuous "
            "controller's rate the USBL makes the filter periodic",
            "estimator",
        )
    fmodel, _ = filter_model(controller, h)
    std_ch = {n: suite.channel(n).std for n in CHANNEL_STATES}
    L, _ = steady_state_gain(fmodel, disturbance_std, std_ch)
    F, G, _ = filter_matrices(fmodel, disturbance_std)
    FT = F @ clone_map(q)
    H, R = measurement_matrix(q, tuple(CHANNEL_STATES), std_ch)
    ns = q + 2
    Ez = np.zeros((q, ns))
    Ez[:, :q] = np.eye(q)
    # the controller uses the filter's paper state and its own (exact) lag state
    Kx = np.zeros((m, ns))
    Kx[:, :6] = Kz[:, :6]
    Kf = np.zeros((m, ns))
    Kf[:, 6:q] = Kz[:, 6:q]
    Gws = np.vstack([Gw, np.zeros((2, r))])
    I = np.eye(ns)
    # ŝ⁺ = (I - L H) ŝ⁻ + L H s + L v ; u = -Kx ŝ⁺ - Kf s - Kd d
    Us = -Kx @ L @ H - Kf  # u from s
    Uh = -Kx @ (I - L @ H)  # u from ŝ⁻
    Ud = -Kd
    Uv = -Kx @ L
    Acl = np.block(
        [
            [FT + G @ Us, G @ Uh, G @ Ud],
            [FT @ L @ H + G @ Us, FT @ (I - L @ H) + G @ Uh, G @ Ud],
            [ed @ Us, ed @ Uh, ed @ Ud],
        ]
    )
    Bw_ = np.vstack([Gws, np.zeros((ns, r)), np.zeros((nd, r))])
    Bv = np.vstack([G @ Uv, FT @ L + G @ Uv, ed @ Uv])
    Sigma = solve_discrete_lyapunov(Acl, Bw_ @ W @ Bw_.T + Bv @ R @ Bv.T)
    std = np.sqrt(np.maximum(np.diag(Sigma)[:3], 0.0))
    return dict(zip(DOFS, map(float, std), strict=True)), bw, sens, h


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
    """``(measured_std, series (N, 3) of X, Z, θ at the instants, period h)``.

    The run is built by :func:`~odyssey_sim.closed_loop.build.build_run` on
    :func:`hover_start` of ``scenario`` (plant, start state, sensor noise and estimator seeded
    by ``seed``, as ``odyssey-sim run`` builds them); after every controller command a fresh
    disturbance ``w ~ N(0, σ_w² I)`` (N, body ``x`` and ``z``) is drawn and held, and the true
    ``X, Z, θ`` is sampled at the first call at or after each instant ``t_k = k h``.
    """
    rng = np.random.default_rng([int(seed), 11])
    lifted = lifted_model_of(controller) is not None
    rows: list[tuple[float, float, float, float]] = []
    next_sample = [0.0]
    h_box: list[float] = []

    def disturb(loop) -> None:  # after each controller command (ClosedLoop.on_command)
        sim = loop.sim
        if sim.time + 0.5 * sim.dt >= next_sample[0]:
            x = sim.paper_state()
            rows.append((sim.time, x[0], x[1], x[2]))
            next_sample[0] += h_box[0]
        w = disturbance_std * rng.standard_normal(2)
        sim.set_body_wrench((float(w[0]), 0.0, float(w[1])))

    built = measurement_run(controller, estimator, scenario, duration, seed, disturb)
    loop = built.loop
    h_box.append(float(controller.cycle_s) if lifted else loop.period)
    loop.start()
    loop.advance(built.n_steps)
    arr = np.array(rows)
    keep = arr[arr[:, 0] >= TRANSIENT_S, 1:]
    std = keep.std(axis=0, ddof=1)
    return dict(zip(DOFS, map(float, std), strict=True)), keep, h_box[0]


def noise_study(
    controller: str | Controller = "split-zoh",
    estimator: str = "truth",
    *,
    scenario: str | Scenario = "noisy",
    duration: float = DEFAULT_DURATION_S,
    disturbance_std: float = DEFAULT_DISTURBANCE_STD,
    seed: int = 0,
    options: dict[str, object] | None = None,
) -> NoiseResult:
    """Predict, then measure (module docstring). ``controller`` a name (built with ``options``)
    or a controller; ``duration`` (s) of the measured run, > :data:`TRANSIENT_S` + 10 s."""
    choice(estimator, "estimator", ESTIMATORS)
    sc = get_scenario(scenario) if isinstance(scenario, str) else scenario
    duration = real_number(duration, "duration", low=TRANSIENT_S + 10.0, high=1e5)
    disturbance_std = real_number(disturbance_std, "disturbance_std", low=0.0, high=1e4)
    seed = integer(seed, "seed", low=0)
    c = (
        make_controller(controller, **(options or {}))
        if isinstance(controller, str)
        else controller
    )
    pred, bw, sens, h = predict(c, estimator, sc, disturbance_std)
    meas, series, _ = measure(c, estimator, sc, disturbance_std, duration, seed)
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
    )
