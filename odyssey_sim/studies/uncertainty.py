"""Parameter uncertainty of the Monte Carlo study: the model, its samples and the sampler.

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
``x_u``, ``z_w``,        linear damping      1 ± 0.40     uniform. [G] the Stokes-layer skin
``m_q``                  (skin friction)                  friction and the drag coefficients are
``fin_drag``             fin C_D             1 ± 0.40     the least known numbers (±40 %).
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
12 factors in :data:`FACTOR_NAMES` order, then ``thrust_gain``, then ``log τ``. If the draw makes
:class:`VehicleParams` raise :class:`ValueError` (e.g. a damping factor ≤ 0 flips the Fossen
sign, or ``M_RB + M_A`` stops being positive definite) the draw is **rejected and redrawn**
from the same stream (up to ``max_attempts`` per sample, then :class:`InputError`); the
number of rejections is kept in :attr:`ParameterSample.rejected`. With the default ranges no
draw can be invalid (all factors stay > 0, ``M3`` stays diagonally dominant), so rejection only
happens for widened ranges. The same seed gives the same samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from odyssey_sim.errors import InputError
from odyssey_sim.validation import finite_vector, integer, real_number
from odyssey_sim.vehicles.catalog import default_parameters, vehicle_names
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

__all__ = [
    "FACTOR_FIELDS",
    "FACTOR_NAMES",
    "ParameterSample",
    "UncertaintyModel",
    "check_count",
    "check_seed",
    "check_vehicle",
    "nominal_sample",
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
    "fin_drag": ("fin_drag_coefficient",),
    "x_uu": ("x_uu",),
    "z_ww": ("z_ww",),
    "m_qq": ("m_qq",),
    "bg": ("bg",),
}
FACTOR_NAMES: tuple[str, ...] = tuple(FACTOR_FIELDS)
_ADDED_MASS = ("x_udot", "z_wdot", "m_qdot", "added_mass_cross")
_DAMPING = ("x_u", "z_w", "m_q", "fin_drag", "x_uu", "z_ww", "m_qq")


def check_count(value: object, name: str) -> int:
    """An integer ``>= 1`` (number of samples, workers)."""
    return integer(value, name, low=1)


def check_vehicle(vehicle: object) -> str:
    """A registered vehicle built from :class:`VehicleParams`, the parameters this uncertainty
    model perturbs (Odyssey IV and its twin-assembly variant; not CSAD)."""
    names = vehicle_names()
    fits = [n for n in names if isinstance(default_parameters(n), VehicleParams)]
    if not isinstance(vehicle, str) or vehicle not in fits:
        why = "is not built from them" if vehicle in names else "is not a registered vehicle"
        raise InputError(
            f"vehicle must be one of {', '.join(fits)} (the uncertainty model perturbs Odyssey "
            f"IV's parameters); {vehicle!r} {why}",
            "vehicle",
        )
    return vehicle


def check_seed(value: object) -> int:
    """A sampling seed: an integer ``>= 0``."""
    return integer(value, "seed", low=0)


def _positive_interval(value: object, name: str) -> tuple[float, float]:
    lo, hi = finite_vector(value, name, 2)
    if not 0 < lo <= hi:
        raise InputError(
            f"{name} must be a (low, high) pair with 0 < low <= high, got {value!r}", name
        )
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
            object.__setattr__(self, name, real_number(getattr(self, name), name, low=0.0))
        for name in ("thrust_gain_range", "thrust_time_constant_range"):
            object.__setattr__(self, name, _positive_interval(getattr(self, name), name))
        object.__setattr__(self, "max_attempts", check_count(self.max_attempts, "max_attempts"))
        if not isinstance(self.nominal, VehicleParams):
            raise InputError(f"nominal must be VehicleParams, got {self.nominal!r}", "nominal")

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
        n = check_count(n, "n_samples")
        seed = check_seed(seed)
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
            "tag": "[G] guesses, see odyssey_sim/studies/uncertainty.py",
        }
