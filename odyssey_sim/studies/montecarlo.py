"""Monte Carlo robustness study over parameter uncertainty, and the design-time prediction.

The question (paper §3, issue 6 item 3): a *linear* design is supposed to make robustness
"tangible" — Martin & Hewer's stability radius of the closed-loop matrix ``G = Φ - Γ K``
tells how large an unstructured ``ΔG`` the loop tolerates. Here every controller is designed
**once, on the nominal parameters**, and run in MuJoCo on plants drawn from
:class:`UncertaintyModel`; the design-time figures are then compared with what the runs find.

Uncertainty model (:class:`UncertaintyModel`; every range is a guess, tagged [G])
---------------------------------------------------------------------------------
Multiplicative factors ``f`` on the nominal :class:`~odyssey_sim.vehicles.params.VehicleParams`
(``p_i -> f_i p_i``), drawn independently:

=======================  ==================  ===========  ==========================================
factor                   fields scaled       range        distribution / reasoning
=======================  ==================  ===========  ==========================================
``x_udot``               X_udot              1 ± 0.25     uniform. [G] Lamb k-factors of an
``z_wdot``               Z_wdot              1 ± 0.25     equivalent spheroid + fin strip theory:
``m_qdot``               M_qdot              1 ± 0.25     ±25 % is the usual spread of such
``added_mass_cross``     Z_qdot and M_wdot   1 ± 0.25     estimates against tests. One common
                                                          factor keeps ``M_A`` symmetric.
``x_u``, ``z_w``,        linear damping      1 ± 0.40     uniform. [G] describing-function
``m_q``                                                   "hover floor" and drag coefficients are
``damping_cross``        Z_q and M_w         1 ± 0.40     the least known numbers (±40 %).
``x_uu``, ``z_ww``,      quadratic drag      1 ± 0.40
``m_qq``
``bg``                   BG                  1 ± 0.20     uniform. [G] ballast / payload changes.
=======================  ==================  ===========  ==========================================

and two absolute values: ``thrust_gain`` uniform on [0.8, 1.2] ([G] propeller wear, inflow,
calibration; like the force lag it acts on every actuator, the ideal body-force pair used by
``direct-lqr`` included, see :mod:`odyssey_sim.plant.mjcf`), and the
force-lag time constant ``thrust_time_constant`` **log-uniform** on [0.03, 0.15] s ([G] around
the nominal 0.068 s from the paper's 0.1-0.2 s rise times; it is a scale parameter spanning a
factor of 5, so log-uniform gives each octave equal weight; the nominal value is the range's
near-geometric mean). Out-of-plane fields (sway, roll, yaw) are not perturbed: the scenarios
are in the vertical plane.

Sampling (:meth:`UncertaintyModel.sample`): ``numpy.random.default_rng(seed)``; per sample the
13 factors in :data:`FACTOR_NAMES` order, then ``thrust_gain``, then ``log τ``. If the draw makes
:class:`VehicleParams` raise :class:`ValueError` (e.g. a damping factor ≤ 0 flips the Fossen
sign, or ``M_RB + M_A`` stops being positive definite) the draw is **rejected and redrawn**
from the same stream (up to ``max_attempts`` per sample, then :class:`InputError`); the
number of rejections is kept in :attr:`ParameterSample.rejected`. With the default ranges no
draw can be invalid (all factors stay > 0, ``M3`` stays diagonally dominant), so rejection only
happens for widened ranges. The same seed gives the same samples.

Design-time prediction (:func:`split_zoh_prediction`, :func:`direct_lqr_prediction`)
------------------------------------------------------------------------------------
*split-zoh*: nominal ``G = Φ_a - Γ_a K`` (7×7, augmented with the delay state ``x_7 = u_n``),
``r = min_{|z|=1} σ_min(zI - G)`` (:func:`odyssey_sim.linear.robustness.stability_radius`). For each
sample the perturbed design model ``Φ_p, Γ_p`` is built by the controller's own code path
(``SplitZOH(params=p)``, same cycle, n, design model), the delivered-thrust gain ``g`` scales
the plant rows of ``Γ_p`` (the delay row ``e_n^T`` holds the *commanded* level and does not
change), and the **nominal** ``K`` is applied::

    G_p = [[Φ_p, 0], [0, 0]] - [[g Γ_p], [e_n^T]] K,      ΔG = G_p - G.

Martin & Hewer guarantee ``G_p`` Schur stable whenever ``‖ΔG‖₂ < r``. The 2-norm mixes
units (m, rad, m/s, rad/s, N), so the raw ``r`` is dominated by the badly scaled delay-state
column (``r ≈ 2.5e-4``). In scaled coordinates ``x̃ = S x``, ``S = diag(1/s_i)`` with the
typical magnitudes :data:`DEFAULT_SCALE` (0.3 m, 0.3 m, 5°, 0.1 m/s, 0.1 m/s, 0.05 rad/s,
100 N), ``G̃ = S G S⁻¹`` and ``ΔG̃ = S ΔG S⁻¹``; the guarantee ``‖ΔG̃‖₂ < r(G̃)`` is equally
valid (similarity keeps eigenvalues) and is the meaningful one: it measures perturbations
relative to the sizes the states actually take. The thrust lag is *not* in the design model
(the paper neglects jet dynamics), so no ``G_p`` sees ``τ``: that part of the uncertainty is
unmodelled dynamics, visible only in the Monte Carlo.

*direct-lqr*: nominal continuous loop margins (:func:`odyssey_sim.linear.robustness.loop_margins` of
``(A, B, K)``) and, per sample, whether ``A_p - g B_p K`` is Hurwitz (``g`` the thrust gain;
the lag is again outside the design model).

Measured (``odyssey-sim robustness --samples 40 --seed 0``: 40 samples x 3 controllers, default
scenario, 30 s runs, 2 cores, 133 s wall; the same numbers on a rerun)
---------------------------------------------------------------------------------------------
===================  ==========  ========  ======================================================
controller           acceptable  diverged  settling median [p10, p90] (s): X / Z / theta
===================  ==========  ========  ======================================================
direct-lqr           100 %       0 %       5.0 [4.8, 5.1] / 4.5 [4.3, 7.2] / 6.1 [5.6, 6.7]
nonlinear-thruster   52 %        0 %       17.4 [5.0, 29.5] / 15.7 [4.5, 29.1] / 29.5 [17.0, 29.9]
split-zoh            78 %        0 %       10.9 [9.8, 25.2] / 8.7 [6.4, 19.4] / 19.1 [13.3, 28.6]
===================  ==========  ========  ======================================================

split-zoh: ``r = 2.46e-4`` raw, ``r̃ = 0.116`` scaled; the minimising point is ``z = 1``
(θ* ≈ 0). ``‖ΔG‖₂`` raw median 0.19 (0.05-0.34), so 0 % of the samples lie in the raw ball;
scaled median 0.24 (0.05-0.45), 10 % inside the scaled ball. Yet 100 % of the ``G_p`` are
Schur stable (max |eig| ≤ 0.85) and 100 % of the MuJoCo runs stay bounded: the unstructured
ball is very conservative for these structured, real parameter changes (one at a time, BG
-20 % alone gives ``‖ΔG̃‖ = 0.37`` and the thrust gain ±20 % alone 0.25, both > r̃, with no
instability). The 22 % of split-zoh runs that are *not* acceptable (a state still outside its
band at 30 s) are explained by the one uncertainty the design model does not contain, the
force lag: Spearman ρ = 0.90 between τ and the worst settling time; every sample with
τ < 0.10 s (26) is acceptable, only 5 of the 14 with τ ≥ 0.10 s are. direct-lqr: phase margins
80° / 72°, disk margins ±18.9 / ±13.8 dB, ``A_p - B_p K`` Hurwitz in 100 % (max Re ≤ -0.41
rad/s), 100 % acceptable (its ideal force pair has the same gain and lag as the thrusters,
but no azimuth to slew: the lag costs it little).

Conclusion: the design-time figures predict stability correctly but say nothing useful about
its size — the raw radius is meaningless (unit-dependent), the scaled one is a valid but
~2x conservative bound that covers only 10 % of plausible plants — and nothing at all about
the failures the Monte Carlo finds, which come from unmodelled lag (performance, not
stability). "Tangible" holds for the nominal loop (one number, cheap to compute); it does not
replace the Monte Carlo.

Entry points: :func:`run_monte_carlo` (returns :class:`MonteCarloResult`) and the
``odyssey-sim robustness`` subcommand (:func:`add_subcommand`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral
from typing import Any

import numpy as np

from odyssey_sim.errors import InputError
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

__all__ = [
    "DEFAULT_CONTROLLERS",
    "DEFAULT_SCALE",
    "FACTOR_FIELDS",
    "FACTOR_NAMES",
    "ControllerSummary",
    "DirectLQRPrediction",
    "MonteCarloJob",
    "MonteCarloResult",
    "ParameterSample",
    "SplitZOHPrediction",
    "UncertaintyModel",
    "add_subcommand",
    "destabilizing_perturbation",
    "direct_lqr_prediction",
    "nominal_sample",
    "run_job",
    "run_monte_carlo",
    "scaled",
    "split_zoh_prediction",
    "split_zoh_sensitivity",
    "summarize",
]

#: Multiplicative factors and the VehicleParams fields each one scales.
FACTOR_FIELDS: dict[str, tuple[str, ...]] = {
    "x_udot": ("x_udot",),
    "z_wdot": ("z_wdot",),
    "m_qdot": ("m_qdot",),
    "added_mass_cross": ("z_qdot", "m_wdot"),
    "x_u": ("x_u",),
    "z_w": ("z_w",),
    "m_q": ("m_q",),
    "damping_cross": ("z_q", "m_w"),
    "x_uu": ("x_uu",),
    "z_ww": ("z_ww",),
    "m_qq": ("m_qq",),
    "bg": ("bg",),
}
FACTOR_NAMES: tuple[str, ...] = tuple(FACTOR_FIELDS)
_ADDED_MASS = ("x_udot", "z_wdot", "m_qdot", "added_mass_cross")
_DAMPING = ("x_u", "z_w", "m_q", "damping_cross", "x_uu", "z_ww", "m_qq")

#: Typical magnitudes s_i of [X, Z, theta, Xdot, Zdot, thetadot, x_7] (m, m, rad, m/s, m/s,
#: rad/s, N) for the scaled radius: the default offset (0.3 m, 5 deg), velocities seen in the
#: nominal runs (~0.1 m/s, ~0.05 rad/s) and half the 200 N thrust limit for the delay state.
DEFAULT_SCALE: tuple[float, ...] = (0.3, 0.3, math.radians(5.0), 0.1, 0.1, 0.05, 100.0)
DEFAULT_CONTROLLERS: tuple[str, ...] = ("direct-lqr", "nonlinear-thruster", "split-zoh")
POSE_STATES: tuple[str, ...] = ("X", "Z", "theta")


# ---- uncertainty model ---------------------------------------------------------------------------
def _nonneg(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} must be a real number, got {value!r}")
    x = float(value)
    if not math.isfinite(x) or x < 0:
        raise InputError(f"{name} must be finite and >= 0, got {value!r}")
    return x


def _interval(value: object, name: str, *, positive: bool) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a (low, high) pair, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi) or (positive and lo <= 0):
        raise InputError(f"{name} must be finite with 0 < low <= high, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class ParameterSample:
    """One perturbed plant: factors on the nominal parameters plus two absolute values.

    ``factors`` are ``(name, f)`` pairs in :data:`FACTOR_NAMES` order (dimensionless);
    ``thrust_gain`` (dimensionless) and ``thrust_time_constant`` (s) replace the nominal values.
    ``rejected`` counts the invalid draws redrawn before this one was accepted.
    """

    index: int
    factors: tuple[tuple[str, float], ...]
    thrust_gain: float
    thrust_time_constant: float
    rejected: int = 0

    def factor(self, name: str) -> float:
        return dict(self.factors)[name]

    def changes(self, nominal: VehicleParams = DEFAULT_PARAMS) -> dict[str, float]:
        """The ``VehicleParams`` field values of this sample (SI units)."""
        out: dict[str, float] = {}
        for name, f in self.factors:
            for fld in FACTOR_FIELDS[name]:
                out[fld] = getattr(nominal, fld) * f
        out["thrust_gain"] = self.thrust_gain
        out["thrust_time_constant"] = self.thrust_time_constant
        return out

    def params(self, nominal: VehicleParams = DEFAULT_PARAMS) -> VehicleParams:
        """``nominal.replace(**changes)`` (raises ValueError if invalid)."""
        return nominal.replace(**self.changes(nominal))

    def as_dict(self, nominal: VehicleParams = DEFAULT_PARAMS) -> dict[str, Any]:
        return {
            "index": self.index,
            "factors": dict(self.factors),
            "thrust_gain": self.thrust_gain,
            "thrust_time_constant_s": self.thrust_time_constant,
            "rejected_draws": self.rejected,
            "params": self.changes(nominal),
        }


def nominal_sample(nominal: VehicleParams = DEFAULT_PARAMS, index: int = -1) -> ParameterSample:
    """The zero perturbation: all factors 1, nominal gain and lag (``params() == nominal``)."""
    return ParameterSample(
        index,
        tuple((n, 1.0) for n in FACTOR_NAMES),
        nominal.thrust_gain,
        nominal.thrust_time_constant,
    )


@dataclass(frozen=True)
class UncertaintyModel:
    """Ranges of the parameter uncertainty (see the module docstring for the reasoning).

    Attributes
    ----------
    added_mass_rel : half-width of the uniform factor on X_udot, Z_wdot, M_qdot and the fin
        cross pair (Z_qdot, M_wdot together). Default 0.25 [G].
    damping_rel : half-width of the uniform factor on each linear (X_u, Z_w, M_q, the cross
        pair Z_q/M_w together) and quadratic (X_uu, Z_ww, M_qq) damping term. Default 0.40 [G].
    bg_rel : half-width of the uniform factor on BG. Default 0.20 [G].
    thrust_gain_range : uniform range of the delivered/commanded thrust gain. (0.8, 1.2) [G].
    thrust_time_constant_range : log-uniform range of the force-lag time constant (s).
        (0.03, 0.15) [G].
    max_attempts : draws per sample before giving up on invalid combinations.
    nominal : the nominal parameters the factors apply to.
    """

    added_mass_rel: float = 0.25
    damping_rel: float = 0.40
    bg_rel: float = 0.20
    thrust_gain_range: tuple[float, float] = (0.8, 1.2)
    thrust_time_constant_range: tuple[float, float] = (0.03, 0.15)
    max_attempts: int = 100
    nominal: VehicleParams = field(default=DEFAULT_PARAMS, repr=False)

    def __post_init__(self) -> None:
        for name in ("added_mass_rel", "damping_rel", "bg_rel"):
            object.__setattr__(self, name, _nonneg(getattr(self, name), name))
        for name in ("thrust_gain_range", "thrust_time_constant_range"):
            object.__setattr__(self, name, _interval(getattr(self, name), name, positive=True))
        if (
            isinstance(self.max_attempts, bool)
            or not isinstance(self.max_attempts, Integral)
            or self.max_attempts < 1
        ):
            raise InputError(f"max_attempts must be an integer >= 1, got {self.max_attempts!r}")
        if not isinstance(self.nominal, VehicleParams):
            raise InputError(f"nominal must be VehicleParams, got {self.nominal!r}")

    def factor_range(self, name: str) -> tuple[float, float]:
        """``(low, high)`` of the uniform factor ``name``."""
        rel = (
            self.added_mass_rel
            if name in _ADDED_MASS
            else self.damping_rel
            if name in _DAMPING
            else self.bg_rel
        )
        return 1.0 - rel, 1.0 + rel

    def _draw(self, rng: np.random.Generator) -> tuple[tuple[tuple[str, float], ...], float, float]:
        factors = tuple(
            (name, float(rng.uniform(*self.factor_range(name)))) for name in FACTOR_NAMES
        )
        gain = float(rng.uniform(*self.thrust_gain_range))
        lo, hi = self.thrust_time_constant_range
        tau = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        return factors, gain, tau

    def sample(self, n: int, seed: int) -> list[ParameterSample]:
        """``n`` valid samples from ``default_rng(seed)`` (invalid draws redrawn, counted)."""
        n = _count(n, "n_samples")
        seed = _seed(seed)
        rng = np.random.default_rng(seed)
        out = []
        for i in range(n):
            for attempt in range(self.max_attempts):
                factors, gain, tau = self._draw(rng)
                s = ParameterSample(i, factors, gain, tau, attempt)
                try:
                    s.params(self.nominal)
                except ValueError:
                    continue
                out.append(s)
                break
            else:
                raise InputError(
                    f"no valid parameter combination in {self.max_attempts} draws for sample "
                    f"{i}: the uncertainty ranges are too wide"
                )
        return out

    def describe(self) -> dict[str, Any]:
        return {
            "factors": {
                name: {"fields": list(FACTOR_FIELDS[name]), "range": list(self.factor_range(name))}
                for name in FACTOR_NAMES
            },
            "factor_distribution": "uniform",
            "thrust_gain": {"range": list(self.thrust_gain_range), "distribution": "uniform"},
            "thrust_time_constant_s": {
                "range": list(self.thrust_time_constant_range),
                "distribution": "log-uniform",
            },
            "invalid_draws": f"rejected and redrawn (up to {self.max_attempts} per sample)",
            "tag": "[G] guesses, see odyssey_sim/studies/montecarlo.py",
        }


def _count(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or int(value) < 1:
        raise InputError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _seed(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or int(value) < 0:
        raise InputError(f"seed must be an integer >= 0, got {value!r}")
    return int(value)


# ---- runs ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MonteCarloJob:
    """One closed-loop run (picklable): a registry controller name, designed on nominal
    parameters in the worker, against the plant ``DEFAULT_PARAMS.replace(**changes)``."""

    controller: str
    sample_index: int
    changes: tuple[tuple[str, float], ...]
    scenario: str
    duration: float
    seed: int


def run_job(job: MonteCarloJob) -> dict[str, Any]:
    """Metrics of one Monte Carlo run (runs in a worker process)."""
    from controllers.registry import make_controller
    from odyssey_sim.closed_loop.runner import run_closed_loop

    ctrl = make_controller(job.controller)  # nominal design
    plant = DEFAULT_PARAMS.replace(**dict(job.changes))
    return run_closed_loop(
        ctrl, job.scenario, params=plant, duration=job.duration, seed=job.seed
    ).metrics


def _percentile(values: Sequence[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


@dataclass(frozen=True)
class ControllerSummary:
    """Monte Carlo statistics of one controller.

    ``settling`` per pose state: ``n_settled`` and the median, 10th and 90th percentile (s)
    over the runs in which that state settled (``None`` if none did). The worst sample ranks
    runs by (diverged, number of unsettled states, largest settling time, final error norm in
    scaled units ``|X|/0.3 m, |Z|/0.3 m, |θ|/5°``), lowest index on ties.
    """

    controller: str
    n_runs: int
    fraction_acceptable: float
    fraction_diverged: float
    settling: dict[str, dict[str, float | int | None]]
    worst_index: int
    worst_metrics: dict[str, Any]
    factor_rank_correlation: dict[str, float | None]


def _severity(m: Mapping[str, Any]) -> tuple[float, ...]:
    ts = m["settling_time_s"]
    unsettled = sum(ts[s] is None for s in POSE_STATES)
    settled = [ts[s] for s in POSE_STATES if ts[s] is not None]
    fe = m["final_error"]
    scale = {"X": DEFAULT_SCALE[0], "Z": DEFAULT_SCALE[1], "theta": DEFAULT_SCALE[2]}
    err = math.sqrt(
        sum((fe[s] / scale[s]) ** 2 if fe[s] is not None else math.inf for s in POSE_STATES)
    )
    return (float(bool(m["diverged"])), float(unsettled), max(settled, default=0.0), err)


def _worst_settling(m: Mapping[str, Any], duration: float) -> float:
    """Largest settling time (s), an unsettled or diverged run counted as ``duration``."""
    if m["diverged"]:
        return duration
    ts = m["settling_time_s"]
    return max(duration if ts[s] is None else float(ts[s]) for s in POSE_STATES)


def summarize(
    controller: str,
    metrics: Sequence[Mapping[str, Any]],
    samples: Sequence[ParameterSample],
    duration: float,
) -> ControllerSummary:
    """Statistics of one controller's runs (``metrics[i]`` ran on ``samples[i]``).

    ``factor_rank_correlation``: Spearman rank correlation between each uncertain parameter
    (the 12 factors, ``thrust_gain``, ``thrust_time_constant``) and the run's worst settling
    time (:func:`_worst_settling`); ``None`` if either is constant.
    """
    from scipy.stats import spearmanr

    from odyssey_sim.closed_loop.metrics import acceptable

    n = len(metrics)
    settling: dict[str, dict[str, float | int | None]] = {}
    for s in POSE_STATES:
        vals = [
            float(m["settling_time_s"][s])
            for m in metrics
            if not m["diverged"] and m["settling_time_s"][s] is not None
        ]
        settling[s] = {
            "n_settled": len(vals),
            "median": _percentile(vals, 50),
            "p10": _percentile(vals, 10),
            "p90": _percentile(vals, 90),
        }
    worst = min(range(n), key=lambda i: tuple(-v for v in _severity(metrics[i])) + (i,))
    worst_t = np.array([_worst_settling(m, duration) for m in metrics])
    corr: dict[str, float | None] = {}
    columns = {name: [smp.factor(name) for smp in samples] for name in FACTOR_NAMES}
    columns["thrust_gain"] = [smp.thrust_gain for smp in samples]
    columns["thrust_time_constant"] = [smp.thrust_time_constant for smp in samples]
    for name, col in columns.items():
        if n < 3 or np.ptp(col) == 0 or np.ptp(worst_t) == 0:
            corr[name] = None
        else:
            corr[name] = float(spearmanr(col, worst_t).statistic)
    return ControllerSummary(
        controller,
        n,
        sum(acceptable(m) for m in metrics) / n,
        sum(bool(m["diverged"]) for m in metrics) / n,
        settling,
        samples[worst].index,
        dict(metrics[worst]),
        corr,
    )


# ---- design-time prediction -------------------------------------------------------------------
def scaled(G: np.ndarray, scale: Sequence[float]) -> np.ndarray:
    """``S G S⁻¹`` with ``S = diag(1 / scale)``: ``G`` in the coordinates ``x̃_i = x_i / s_i``."""
    s = np.asarray(scale, dtype=float)
    return G * s[None, :] / s[:, None]


def destabilizing_perturbation(G: np.ndarray, grid: int = 4096) -> tuple[np.ndarray, float]:
    """The smallest destabilizing ``ΔG`` (complex, rank one) of a Schur-stable ``G``.

    At the angle ``θ*`` minimising ``σ_min(e^{jθ} I - G)`` (dense grid of ``grid`` points on
    ``[0, 2π)``, refined by a bounded scalar search), with the SVD
    ``e^{jθ*} I - G = U Σ V^H``, ``ΔG = σ_min u_min v_min^H`` has ``‖ΔG‖₂ = σ_min = r(G)`` and
    ``(e^{jθ*} I - G - ΔG) v_min = 0``: ``e^{jθ*}`` is an eigenvalue of ``G + ΔG``.
    Returns ``(ΔG, θ*)`` (θ* in rad per sample).
    """
    from scipy.optimize import minimize_scalar

    from odyssey_sim.linear.robustness import sigma_min_on_circle

    G = np.asarray(G, dtype=float)
    th = np.linspace(0.0, 2.0 * math.pi, grid, endpoint=False)
    f = sigma_min_on_circle(G, th)
    i = int(np.argmin(f))
    h = 2.0 * math.pi / grid
    eye = np.eye(G.shape[0])
    res = minimize_scalar(
        lambda x: float(np.linalg.svd(np.exp(1j * x) * eye - G, compute_uv=False)[-1]),
        bounds=(th[i] - h, th[i] + h),
        method="bounded",
        options={"xatol": 1e-12},
    )
    theta = float(res.x) if res.fun < f[i] else float(th[i])
    U, sv, Vh = np.linalg.svd(np.exp(1j * theta) * eye - G)
    dG = sv[-1] * np.outer(U[:, -1], Vh[-1])  # σ u v^H, v^H = Vh[-1]
    return dG, theta


def _spectral_radius(M: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@dataclass(frozen=True)
class SplitZOHPrediction:
    """Design-time robustness of the nominal split-ZOH loop and its perturbed design models.

    Per sample (arrays in sample order): ``dG_norm`` = ‖G_p − G‖₂ (mixed units),
    ``dG_norm_scaled`` = ‖S(G_p − G)S⁻¹‖₂, ``spectral_radius`` = max |eig(G_p)|.
    ``radius`` / ``radius_scaled`` are r(G) and r(S G S⁻¹); ``scale`` the s_i used.
    ``theta_star`` / ``theta_star_scaled`` (rad per cycle) locate the smallest destabilizing
    perturbation on the unit circle (frequency θ*/Δt rad/s).
    """

    cycle_s: float
    radius: float
    radius_scaled: float
    theta_star: float
    theta_star_scaled: float
    nominal_spectral_radius: float
    scale: tuple[float, ...]
    dG_norm: np.ndarray
    dG_norm_scaled: np.ndarray
    spectral_radius: np.ndarray

    @property
    def inside_ball(self) -> np.ndarray:
        return self.dG_norm < self.radius

    @property
    def inside_ball_scaled(self) -> np.ndarray:
        return self.dG_norm_scaled < self.radius_scaled

    @property
    def schur_stable(self) -> np.ndarray:
        return self.spectral_radius < 1.0


def perturbed_split_zoh_loop(ctrl: Any, params: VehicleParams) -> np.ndarray:
    """``G_p = Φ_a,p - Γ_a,p K`` with the nominal controller's ``K`` and design options and
    the design model of ``params`` (thrust gain on the plant rows of ``Γ``, see module doc)."""
    from controllers.split_zoh import SplitZOH

    p_ctrl = SplitZOH(
        cycle=ctrl.cycle,
        n=ctrl.n,
        Q=ctrl.Q,
        a=ctrl.a,
        b=ctrl.b,
        design=ctrl.design_model,
        phase=ctrl.phase,
        sweep_amplitude=ctrl.sweep_amplitude,
        params=params,
        force_limit=ctrl.force_limit,
    )
    Phi_a = p_ctrl.augmented.Phi
    Gam_a = p_ctrl.augmented.Gamma.copy()
    Gam_a[:-1] *= params.thrust_gain
    return Phi_a - Gam_a @ ctrl.K


def split_zoh_prediction(
    samples: Sequence[ParameterSample],
    *,
    scale: Sequence[float] = DEFAULT_SCALE,
    nominal: VehicleParams = DEFAULT_PARAMS,
    **options: Any,
) -> SplitZOHPrediction:
    """Stability radius (raw and scaled) of the nominal split-ZOH loop and, per sample, the
    size of ``ΔG = G_p - G`` and whether ``G_p`` is Schur stable (``options`` go to the
    controller, default: the registry's default design)."""
    from controllers.registry import make_controller
    from odyssey_sim.linear.robustness import stability_radius

    ctrl = make_controller("split-zoh", params=nominal, **options)
    G = ctrl.augmented.Phi - ctrl.augmented.Gamma @ ctrl.K
    sc = tuple(float(s) for s in scale)
    if len(sc) != G.shape[0] or not all(math.isfinite(s) and s > 0 for s in sc):
        raise InputError(f"scale must be {G.shape[0]} finite numbers > 0, got {scale!r}")
    Gs = scaled(G, sc)
    dn, dns, rho = [], [], []
    for smp in samples:
        Gp = perturbed_split_zoh_loop(ctrl, smp.params(nominal))
        dG = Gp - G
        dn.append(float(np.linalg.norm(dG, 2)))
        dns.append(float(np.linalg.norm(scaled(dG, sc), 2)))
        rho.append(_spectral_radius(Gp))
    return SplitZOHPrediction(
        cycle_s=ctrl.cycle,
        radius=stability_radius(G),
        radius_scaled=stability_radius(Gs),
        theta_star=destabilizing_perturbation(G)[1],
        theta_star_scaled=destabilizing_perturbation(Gs)[1],
        nominal_spectral_radius=_spectral_radius(G),
        scale=sc,
        dG_norm=np.array(dn),
        dG_norm_scaled=np.array(dns),
        spectral_radius=np.array(rho),
    )


def split_zoh_sensitivity(
    uncertainty: UncertaintyModel | None = None,
    *,
    scale: Sequence[float] = DEFAULT_SCALE,
    **options: Any,
) -> dict[str, dict[str, dict[str, float]]]:
    """One parameter at a time at each end of its range (others nominal): the scaled
    ``‖S ΔG S⁻¹‖₂`` (and the raw ``‖ΔG‖₂``) and ``max |eig(G_p)|`` of the split-ZOH loop.

    Shows which uncertainty alone already leaves the guaranteed ball. ``thrust_time_constant``
    is absent: the design model has no lag, so its ``ΔG`` is identically 0.
    Returns ``{name: {"low" | "high": {"value", "dG_norm", "dG_norm_scaled",
    "spectral_radius"}}}`` where ``value`` is the factor (or the gain).
    """
    from controllers.registry import make_controller

    unc = UncertaintyModel() if uncertainty is None else uncertainty
    nominal = unc.nominal
    ctrl = make_controller("split-zoh", params=nominal, **options)
    G = ctrl.augmented.Phi - ctrl.augmented.Gamma @ ctrl.K
    ends: dict[str, tuple[float, float]] = {n: unc.factor_range(n) for n in FACTOR_NAMES}
    ends["thrust_gain"] = unc.thrust_gain_range
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name, (lo, hi) in ends.items():
        out[name] = {}
        for label, value in (("low", lo), ("high", hi)):
            if name == "thrust_gain":
                params = nominal.replace(thrust_gain=value)
            else:
                params = nominal.replace(
                    **{f: getattr(nominal, f) * value for f in FACTOR_FIELDS[name]}
                )
            dG = perturbed_split_zoh_loop(ctrl, params) - G
            out[name][label] = {
                "value": float(value),
                "dG_norm": float(np.linalg.norm(dG, 2)),
                "dG_norm_scaled": float(np.linalg.norm(scaled(dG, scale), 2)),
                "spectral_radius": _spectral_radius(G + dG),
            }
    return out


@dataclass(frozen=True)
class DirectLQRPrediction:
    """Nominal continuous margins of the direct LQR and, per sample, the largest real part of
    eig(A_p − B_p K) (rad/s; Hurwitz iff < 0)."""

    margins: Any  # odyssey_sim.linear.robustness.LoopMargins
    nominal_max_real: float
    max_real: np.ndarray

    @property
    def hurwitz(self) -> np.ndarray:
        return self.max_real < 0.0


def direct_lqr_prediction(
    samples: Sequence[ParameterSample], *, nominal: VehicleParams = DEFAULT_PARAMS
) -> DirectLQRPrediction:
    """Loop margins of ``(A, B, K)`` at the plant input and Hurwitz test of each sample."""
    from controllers.registry import make_controller
    from odyssey_sim.linear.model import hover_linear_model
    from odyssey_sim.linear.robustness import loop_margins

    ctrl = make_controller("direct-lqr", params=nominal)
    model = hover_linear_model(nominal)
    K = ctrl.K
    out = []
    for smp in samples:
        mp = hover_linear_model(smp.params(nominal))
        # the delivered-force gain scales the ideal actuator as it does the thrusters
        out.append(float(np.max(np.linalg.eigvals(mp.A - smp.thrust_gain * mp.B @ K).real)))
    return DirectLQRPrediction(
        margins=loop_margins(model.A, model.B, K),
        nominal_max_real=float(np.max(np.linalg.eigvals(model.A - model.B @ K).real)),
        max_real=np.array(out),
    )


# ---- the study ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class MonteCarloResult:
    """Everything one study found. ``metrics[c][i]`` is controller ``c`` on ``samples[i]``."""

    controllers: tuple[str, ...]
    n_samples: int
    seed: int
    scenario: str
    duration: float
    uncertainty: UncertaintyModel
    samples: tuple[ParameterSample, ...]
    metrics: dict[str, list[dict[str, Any]]]
    summaries: dict[str, ControllerSummary]
    split_zoh: SplitZOHPrediction | None
    direct_lqr: DirectLQRPrediction | None
    split_zoh_sensitivity: dict[str, Any] | None = None

    def acceptable(self, controller: str) -> np.ndarray:
        from odyssey_sim.closed_loop.metrics import acceptable

        return np.array([acceptable(m) for m in self.metrics[controller]])

    def diverged(self, controller: str) -> np.ndarray:
        return np.array([bool(m["diverged"]) for m in self.metrics[controller]])

    def comparison(self) -> dict[str, Any]:
        """Design-time prediction vs Monte Carlo, as fractions of the samples."""
        out: dict[str, Any] = {}
        if self.split_zoh is not None:
            p = self.split_zoh
            entry: dict[str, Any] = {
                "radius_raw": p.radius,
                "radius_scaled": p.radius_scaled,
                "theta_star_rad": p.theta_star,
                "theta_star_scaled_rad": p.theta_star_scaled,
                "nominal_spectral_radius": p.nominal_spectral_radius,
                "scale": list(p.scale),
                "dG_norm_raw": _spread(p.dG_norm),
                "dG_norm_scaled": _spread(p.dG_norm_scaled),
                "spectral_radius_Gp": _spread(p.spectral_radius),
                "fraction_inside_ball_raw": float(np.mean(p.inside_ball)),
                "fraction_inside_ball_scaled": float(np.mean(p.inside_ball_scaled)),
                "fraction_Gp_schur_stable": float(np.mean(p.schur_stable)),
            }
            if "split-zoh" in self.metrics:
                ok, div = self.acceptable("split-zoh"), self.diverged("split-zoh")
                entry["fraction_mc_acceptable"] = float(np.mean(ok))
                entry["fraction_mc_not_diverged"] = float(np.mean(~div))
                entry["confusion_schur_vs_acceptable"] = _confusion(p.schur_stable, ok)
                entry["confusion_schur_vs_not_diverged"] = _confusion(p.schur_stable, ~div)
            out["split-zoh"] = entry
        if self.direct_lqr is not None:
            d = self.direct_lqr
            m = d.margins
            entry = {
                "phase_margin_deg": _floats(m.phase_margin_deg),
                "gain_margin": _floats(m.gain_margin),
                "disk_margin": _floats(m.disk_margin),
                "disk_gain_margin_db": _floats(m.disk_gain_margin_db),
                "disk_phase_margin_deg": _floats(m.disk_phase_margin_deg),
                "sensitivity_peak": _float(m.sensitivity_peak),
                "bandwidth_rad_s": _float(m.bandwidth),
                "nominal_max_real_eig": d.nominal_max_real,
                "max_real_eig_perturbed": _spread(d.max_real),
                "fraction_hurwitz": float(np.mean(d.hurwitz)),
            }
            if "direct-lqr" in self.metrics:
                ok, div = self.acceptable("direct-lqr"), self.diverged("direct-lqr")
                entry["fraction_mc_acceptable"] = float(np.mean(ok))
                entry["fraction_mc_not_diverged"] = float(np.mean(~div))
                entry["confusion_hurwitz_vs_acceptable"] = _confusion(d.hurwitz, ok)
            out["direct-lqr"] = entry
        return out

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (no NaN/inf: non-finite numbers become ``None``)."""
        payload = {
            "controllers": list(self.controllers),
            "n_samples": self.n_samples,
            "seed": self.seed,
            "scenario": self.scenario,
            "duration_s": self.duration,
            "uncertainty": self.uncertainty.describe(),
            "samples": [s.as_dict(self.uncertainty.nominal) for s in self.samples],
            "summary": {c: dataclasses.asdict(s) for c, s in self.summaries.items()},
            "prediction_vs_monte_carlo": self.comparison(),
            "split_zoh_one_at_a_time": self.split_zoh_sensitivity,
            "metrics": self.metrics,
        }
        return _clean(payload)


def _float(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _floats(a: Any) -> list[float | None]:
    return [_float(v) for v in np.asarray(a, dtype=float).ravel()]


def _spread(a: np.ndarray) -> dict[str, float]:
    return {
        "min": float(np.min(a)),
        "median": float(np.median(a)),
        "max": float(np.max(a)),
    }


def _confusion(pred: np.ndarray, actual: np.ndarray) -> dict[str, int]:
    pred, actual = np.asarray(pred, bool), np.asarray(actual, bool)
    return {
        "pred_true_actual_true": int(np.sum(pred & actual)),
        "pred_true_actual_false": int(np.sum(pred & ~actual)),
        "pred_false_actual_true": int(np.sum(~pred & actual)),
        "pred_false_actual_false": int(np.sum(~pred & ~actual)),
    }


def _clean(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return _float(obj)
    return obj


def _validate_controllers(controllers: object) -> tuple[str, ...]:
    from controllers.registry import list_controllers

    if isinstance(controllers, str) or not isinstance(controllers, Sequence) or not controllers:
        raise InputError(f"controllers must be a non-empty list of names, got {controllers!r}")
    known = list_controllers()
    for name in controllers:
        if name not in known:
            raise InputError(f"unknown controller {name!r}; known controllers: {', '.join(known)}")
    if len(set(controllers)) != len(controllers):
        raise InputError(f"controllers must not repeat, got {list(controllers)!r}")
    return tuple(controllers)


def run_monte_carlo(
    controllers: Sequence[str],
    n_samples: int,
    seed: int,
    scenario: str = "default",
    duration: float = 30.0,
    workers: int | None = None,
    progress: bool = True,
    uncertainty: UncertaintyModel | None = None,
) -> MonteCarloResult:
    """Run every controller (designed once, on nominal parameters) on ``n_samples`` perturbed
    plants drawn by ``uncertainty.sample(n_samples, seed)``, all runs spread over ``workers``
    processes (:func:`odyssey_sim.studies.parallel.parallel_map`; default all cores), then summarise
    and compute the design-time prediction for ``split-zoh`` and ``direct-lqr`` (over the same
    samples, whichever of them is in ``controllers``).

    ``seed`` also seeds the scenario's sensor noise (the same noise in every run). ``duration``
    in s. All input is checked (:class:`InputError`) before any run starts. The result is the
    same for any ``workers`` (jobs are deterministic, results come back in order).
    """
    from odyssey_sim.closed_loop.scenarios import get_scenario
    from odyssey_sim.studies.parallel import parallel_map

    names = _validate_controllers(controllers)
    n = _count(n_samples, "n_samples")
    seed = _seed(seed)
    if isinstance(scenario, bool) or not isinstance(scenario, str):
        raise InputError(f"scenario must be a scenario name, got {scenario!r}")
    get_scenario(scenario)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)):
        raise InputError(f"duration must be a number of seconds, got {duration!r}")
    duration = float(duration)
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be a finite number of seconds > 0, got {duration!r}")
    if workers is not None:
        workers = _count(workers, "workers")
    unc = UncertaintyModel() if uncertainty is None else uncertainty
    if not isinstance(unc, UncertaintyModel):
        raise InputError(f"uncertainty must be an UncertaintyModel, got {unc!r}")
    if unc.nominal != DEFAULT_PARAMS:
        raise InputError("run_monte_carlo perturbs DEFAULT_PARAMS; uncertainty.nominal differs")

    samples = unc.sample(n, seed)
    jobs = [
        MonteCarloJob(
            name, s.index, tuple(s.changes(unc.nominal).items()), scenario, duration, seed
        )
        for name in names
        for s in samples
    ]
    runs = parallel_map(run_job, jobs, workers=workers, label="robustness", progress=progress)
    metrics = {name: runs[k * n : (k + 1) * n] for k, name in enumerate(names)}
    summaries = {name: summarize(name, metrics[name], samples, duration) for name in names}
    return MonteCarloResult(
        controllers=names,
        n_samples=n,
        seed=seed,
        scenario=scenario,
        duration=duration,
        uncertainty=unc,
        samples=tuple(samples),
        metrics=metrics,
        summaries=summaries,
        split_zoh=split_zoh_prediction(samples) if "split-zoh" in names else None,
        direct_lqr=direct_lqr_prediction(samples) if "direct-lqr" in names else None,
        split_zoh_sensitivity=split_zoh_sensitivity(unc) if "split-zoh" in names else None,
    )


# ---- report ------------------------------------------------------------------------------------
def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


def format_summary(result: MonteCarloResult) -> str:
    """The text summary printed by ``odyssey-sim robustness``."""
    lines = [
        f"Monte Carlo: {result.n_samples} samples x {len(result.controllers)} controllers, "
        f"scenario {result.scenario!r}, {result.duration:g} s, seed {result.seed}",
        "settling time (s) over settled runs: median [p10, p90] (n settled)",
        f"{'controller':<20} {'ok':>6} {'div':>6}  "
        + "  ".join(f"{'Ts_' + s:<24}" for s in POSE_STATES)
        + "  worst",
    ]
    lines.append("-" * len(lines[-1]))
    for name in result.controllers:
        s = result.summaries[name]
        cells = []
        for st in POSE_STATES:
            d = s.settling[st]
            cells.append(
                f"{_fmt(d['median'], '.1f')} [{_fmt(d['p10'], '.1f')}, {_fmt(d['p90'], '.1f')}]"
                f" ({d['n_settled']})"
            )
        lines.append(
            f"{name:<20} {s.fraction_acceptable:>6.0%} {s.fraction_diverged:>6.0%}  "
            + "  ".join(f"{c:<24}" for c in cells)
            + f"  #{s.worst_index}"
        )
    for name in result.controllers:
        s = result.summaries[name]
        smp = result.samples[s.worst_index]
        facts = ", ".join(f"{k}={v:.2f}" for k, v in smp.factors)
        lines.append(
            f"worst {name}: sample #{smp.index}: {facts}, thrust_gain={smp.thrust_gain:.3f}, "
            f"tau={smp.thrust_time_constant:.3f} s"
        )
    comp = result.comparison()
    if "split-zoh" in comp:
        c = comp["split-zoh"]
        lines += [
            "split-zoh design-time prediction (G = Phi_a - Gamma_a K, 7x7 with delay state):",
            f"  stability radius raw r = {c['radius_raw']:.3e}, scaled r~ = "
            f"{c['radius_scaled']:.3f} (S = diag(1/s), s = "
            + ", ".join(f"{v:.3g}" for v in c["scale"])
            + ")",
            f"  ||dG|| raw median {c['dG_norm_raw']['median']:.3e} "
            f"[{c['dG_norm_raw']['min']:.3e}, {c['dG_norm_raw']['max']:.3e}], scaled median "
            f"{c['dG_norm_scaled']['median']:.3f} "
            f"[{c['dG_norm_scaled']['min']:.3f}, {c['dG_norm_scaled']['max']:.3f}]",
            f"  inside guaranteed ball: raw {c['fraction_inside_ball_raw']:.0%}, scaled "
            f"{c['fraction_inside_ball_scaled']:.0%};  G_p Schur stable "
            f"{c['fraction_Gp_schur_stable']:.0%} (max|eig| up to "
            f"{c['spectral_radius_Gp']['max']:.3f})",
        ]
        if "fraction_mc_acceptable" in c:
            lines.append(
                f"  MuJoCo: acceptable {c['fraction_mc_acceptable']:.0%}, not diverged "
                f"{c['fraction_mc_not_diverged']:.0%}"
            )
        if result.split_zoh_sensitivity is not None:
            worst = sorted(
                (
                    (max(v["low"]["dG_norm_scaled"], v["high"]["dG_norm_scaled"]), k)
                    for k, v in result.split_zoh_sensitivity.items()
                ),
                reverse=True,
            )
            lines.append(
                "  one at a time, largest scaled ||dG|| at a range end: "
                + ", ".join(f"{k} {v:.3f}" for v, k in worst[:5])
            )
    if "direct-lqr" in comp:
        c = comp["direct-lqr"]
        pm = ", ".join(_fmt(v, ".1f") for v in c["phase_margin_deg"])
        dgm = ", ".join(_fmt(v, ".1f") for v in c["disk_gain_margin_db"])
        lines += [
            "direct-lqr design-time margins (continuous, loop at a time, u_U / u_V):",
            f"  phase margin {pm} deg, disk gain margin +-{dgm} dB, ||S||inf "
            f"{_fmt(c['sensitivity_peak'], '.3f')}; A_p - B_p K Hurwitz "
            f"{c['fraction_hurwitz']:.0%} (max Re eig up to "
            f"{c['max_real_eig_perturbed']['max']:.3f} rad/s)",
        ]
        if "fraction_mc_acceptable" in c:
            lines.append(
                f"  MuJoCo: acceptable {c['fraction_mc_acceptable']:.0%}, not diverged "
                f"{c['fraction_mc_not_diverged']:.0%}"
            )
    return "\n".join(lines)


# ---- command line ------------------------------------------------------------------------------
def _cmd_robustness(args: argparse.Namespace) -> int:
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    _validate_controllers(names)
    if args.samples < 1:
        raise InputError(f"--samples must be >= 1, got {args.samples!r}")
    if args.seed < 0:
        raise InputError(f"--seed must be >= 0, got {args.seed!r}")
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise InputError(f"--duration must be a number of seconds > 0, got {args.duration!r}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers!r}")
    from odyssey_sim.io.outputs import check_writable, write_json_atomic

    target = check_writable(args.json, "--json") if args.json else None
    result = run_monte_carlo(
        names,
        args.samples,
        args.seed,
        scenario=args.scenario,
        duration=args.duration,
        workers=args.workers,
        progress=True,
    )
    print(format_summary(result))
    if target is not None:
        write_json_atomic(target, result.to_json())
        print(f"results written to {target}")
    return 0


def add_subcommand(sub: Any) -> None:
    """Register ``odyssey-sim robustness`` (see :mod:`odyssey_sim.cli.app`)."""
    p = sub.add_parser(
        "robustness",
        help="Monte Carlo over parameter uncertainty vs the design-time robustness figures",
        description="Run each controller (designed on nominal parameters) on plants with "
        "perturbed added masses, damping, BG, thrust gain and force lag, in parallel over the "
        "cores; print the fraction of acceptable / diverged runs, the settling-time spread, "
        "the worst sample, and compare with split-zoh's stability radius and direct-lqr's "
        "loop margins. Exit 0 (diverged samples are a finding, not an error).",
    )
    p.add_argument(
        "--controllers",
        default=",".join(DEFAULT_CONTROLLERS),
        help="comma-separated controller names (default: all three)",
    )
    p.add_argument("--samples", type=int, default=40, help="parameter samples (default 40)")
    p.add_argument("--seed", type=int, default=0, help="sampling seed (default 0)")
    p.add_argument("--duration", type=float, default=30.0, help="run length (s, default 30)")
    p.add_argument("--scenario", default="default", help="scenario name (default: default)")
    p.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    p.add_argument("--json", metavar="PATH", help="write the full result as JSON (atomically)")
    p.set_defaults(handler=_cmd_robustness)
