"""Design-time robustness predictions for the Monte Carlo study (linear algebra, no MuJoCo).

The question (paper §3): a *linear* design is supposed to make robustness "tangible" — Martin
& Hewer's stability radius of the closed-loop matrix ``G = Φ - Γ K`` tells how large an
unstructured ``ΔG`` the loop tolerates. This module computes those design-time figures for
the nominal design and for each perturbed plant of
:class:`~odyssey_sim.studies.uncertainty.UncertaintyModel`; :mod:`odyssey_sim.studies.montecarlo`
compares them with what the MuJoCo runs find. Measured results: ``docs/findings.md``.

*split-zoh* (:func:`split_zoh_prediction`): nominal ``G = Φ_a - Γ_a K`` (7×7, augmented with
the delay state ``x_7 = u_n``), ``r = min_{|z|=1} σ_min(zI - G)``
(:func:`odyssey_sim.linear.robustness.stability_radius`). For each sample the perturbed design
model ``Φ_p, Γ_p`` is built by the controller's own code path (:func:`redesign_split_zoh`:
same cycle, n, design model, on the sample's parameters), the delivered-thrust gain ``g``
scales the plant rows of ``Γ_p`` (the delay row ``e_n^T`` holds the *commanded* level and does
not change), and the **nominal** ``K`` is applied::

    G_p = [[Φ_p, 0], [0, 0]] - [[g Γ_p], [e_n^T]] K,      ΔG = G_p - G.

Martin & Hewer guarantee ``G_p`` Schur stable whenever ``‖ΔG‖₂ < r``. The 2-norm mixes units
(m, rad, m/s, rad/s, N), so the raw ``r`` is dominated by the badly scaled delay-state column.
In scaled coordinates ``x̃ = S x``, ``S = diag(1/s_i)`` with the typical magnitudes
:data:`DEFAULT_SCALE`, ``G̃ = S G S⁻¹`` and ``ΔG̃ = S ΔG S⁻¹`` (:func:`scaled`); the guarantee
``‖ΔG̃‖₂ < r(G̃)`` is equally valid (similarity keeps eigenvalues) and is the meaningful one: it
measures perturbations relative to the sizes the states actually take. The thrust lag is *not*
in the design model (the paper neglects jet dynamics), so no ``G_p`` sees ``τ``: that part of
the uncertainty is unmodelled dynamics, visible only in the Monte Carlo.

*direct-lqr* (:func:`direct_lqr_prediction`): nominal continuous loop margins
(:func:`odyssey_sim.linear.robustness.loop_margins` of ``(A, B, K)``) and, per sample, whether
``A_p - g B_p K`` is Hurwitz (``g`` the thrust gain; the lag is again outside the design model).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import minimize_scalar

from odyssey_sim.errors import InputError
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.linear.robustness import (
    LoopMargins,
    loop_margins,
    sigma_min_on_circle,
    stability_radius,
)
from odyssey_sim.registry import make_controller
from odyssey_sim.studies.uncertainty import (
    FACTOR_FIELDS,
    FACTOR_NAMES,
    ParameterSample,
    UncertaintyModel,
)
from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, get_vehicle, rebuild
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams
from odyssey_sim.vehicles.spec import VehicleSpec

if TYPE_CHECKING:  # annotations only: the package never imports a controller
    from odyssey_sim.controllers.split_zoh import SplitZOH

__all__ = [
    "DEFAULT_SCALE",
    "FORCE_STATE_SCALE",
    "default_scale",
    "DirectLQRPrediction",
    "SplitZOHPrediction",
    "destabilizing_perturbation",
    "direct_lqr_prediction",
    "perturbed_split_zoh_loop",
    "redesign_split_zoh",
    "scaled",
    "split_zoh_prediction",
    "split_zoh_sensitivity",
]

#: Typical magnitudes s_i of [X, Z, theta, Xdot, Zdot, thetadot, x_7] (m, m, rad, m/s, m/s,
#: rad/s, N) for the scaled radius: the default offset (0.3 m, 5 deg), velocities seen in the
#: nominal runs (~0.1 m/s, ~0.05 rad/s) and half the 200 N thrust limit for the delay state.
DEFAULT_SCALE: tuple[float, ...] = (0.3, 0.3, math.radians(5.0), 0.1, 0.1, 0.05, 100.0)
#: Scale of every design state past the six of the pose (N): a unit's delay state, a force lag.
FORCE_STATE_SCALE = 100.0


def default_scale(states: int) -> tuple[float, ...]:
    """:data:`DEFAULT_SCALE`'s six pose magnitudes and :data:`FORCE_STATE_SCALE` for every
    further state (one delay state per azimuth unit, the force lag of a lag-aware design)."""
    return DEFAULT_SCALE[:6] + (FORCE_STATE_SCALE,) * (states - 6)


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


def _nominal_loop(ctrl: SplitZOH) -> np.ndarray:
    """``G = Φ_a - Γ_a K`` of a split-ZOH design (7×7 with one unit's delay state)."""
    return ctrl.augmented.Phi - ctrl.augmented.Gamma @ ctrl.K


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


def vehicle_of(params: VehicleParams, vehicle: str = DEFAULT_VEHICLE) -> VehicleSpec:
    """The study's vehicle (default Odyssey IV, the paper's) built from ``params``."""
    return rebuild(get_vehicle(vehicle), params)


def redesign_split_zoh(ctrl: SplitZOH, params: VehicleParams) -> SplitZOH:
    """The split-ZOH design with ``ctrl``'s options (its config) on the plant ``params``."""
    return ctrl.redesigned(rebuild(ctrl.vehicle, params))


def perturbed_split_zoh_loop(ctrl: SplitZOH, params: VehicleParams) -> np.ndarray:
    """``G_p = Φ_a,p - Γ_a,p K`` with the nominal controller's ``K`` and design options and
    the design model of ``params`` (thrust gain on the plant rows of ``Γ``, see module doc)."""
    p_ctrl = redesign_split_zoh(ctrl, params)
    Phi_a = p_ctrl.augmented.Phi
    Gam_a = p_ctrl.augmented.Gamma.copy()
    # the model's rows (pose, and a lag-aware design's force state) see the delivered thrust;
    # the delay states after them (one per unit) store the commanded level
    Gam_a[: p_ctrl.Phi.shape[0]] *= params.thrust_gain
    return Phi_a - Gam_a @ ctrl.K


def split_zoh_prediction(
    samples: Sequence[ParameterSample],
    *,
    scale: Sequence[float] | None = None,
    nominal: VehicleParams = DEFAULT_PARAMS,
    vehicle: str = DEFAULT_VEHICLE,
    **options: Any,
) -> SplitZOHPrediction:
    """Stability radius (raw and scaled) of the nominal split-ZOH loop and, per sample, the
    size of ``ΔG = G_p - G`` and whether ``G_p`` is Schur stable (``options`` go to the
    controller, default: the registry's default design; ``scale`` default
    :func:`default_scale` of the loop's size)."""
    ctrl = make_controller("split-zoh", vehicle=vehicle_of(nominal, vehicle), **options)
    G = _nominal_loop(ctrl)
    sc = tuple(float(s) for s in (default_scale(G.shape[0]) if scale is None else scale))
    if len(sc) != G.shape[0] or not all(math.isfinite(s) and s > 0 for s in sc):
        raise InputError(f"scale must be {G.shape[0]} finite numbers > 0, got {scale!r}", "scale")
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
    scale: Sequence[float] | None = None,
    vehicle: str = DEFAULT_VEHICLE,
    **options: Any,
) -> dict[str, dict[str, dict[str, float]]]:
    """One parameter at a time at each end of its range (others nominal): the scaled
    ``‖S ΔG S⁻¹‖₂`` (and the raw ``‖ΔG‖₂``) and ``max |eig(G_p)|`` of the split-ZOH loop.

    Shows which uncertainty alone already leaves the guaranteed ball. ``thrust_time_constant``
    is absent: the design model has no lag, so its ``ΔG`` is identically 0.
    Returns ``{name: {"low" | "high": {"value", "dG_norm", "dG_norm_scaled",
    "spectral_radius"}}}`` where ``value`` is the factor (or the gain).
    """
    unc = UncertaintyModel() if uncertainty is None else uncertainty
    nominal = unc.nominal
    ctrl = make_controller("split-zoh", vehicle=vehicle_of(nominal, vehicle), **options)
    G = _nominal_loop(ctrl)
    scale = default_scale(G.shape[0]) if scale is None else scale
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

    margins: LoopMargins
    nominal_max_real: float
    max_real: np.ndarray

    @property
    def hurwitz(self) -> np.ndarray:
        return self.max_real < 0.0


def direct_lqr_prediction(
    samples: Sequence[ParameterSample],
    *,
    nominal: VehicleParams = DEFAULT_PARAMS,
    vehicle: str = DEFAULT_VEHICLE,
) -> DirectLQRPrediction:
    """Loop margins of ``(A, B, K)`` at the plant input and Hurwitz test of each sample."""
    ctrl = make_controller("direct-lqr", vehicle=vehicle_of(nominal, vehicle))
    model = hover_linear_model(ctrl.vehicle)
    K = ctrl.K
    out = []
    for smp in samples:
        mp = hover_linear_model(vehicle_of(smp.params(nominal), vehicle))
        # the delivered-force gain scales the ideal actuator as it does the thrusters
        out.append(float(np.max(np.linalg.eigvals(mp.A - smp.thrust_gain * mp.B @ K).real)))
    return DirectLQRPrediction(
        margins=loop_margins(model.A, model.B, K),
        nominal_max_real=float(np.max(np.linalg.eigvals(model.A - model.B @ K).real)),
        max_real=np.array(out),
    )
