"""Direct continuous LQR on ideal body forces: the paper's dashed reference of Fig. 2.

Design (paper §2): the 3-DOF vessel model about hover, ``xdot = A x + B u`` with
``x = [X, Z, theta, Xdot, Zdot, thetadot]`` (m, m, rad, m/s, m/s, rad/s) and
``u = [u_U, u_V]`` (N, body-frame force at the assembly axis) from
:func:`odyssey_sim.linear.model.hover_linear_model`, and the continuous LQR
``u = -K x`` minimising ``∫ xᵀQx + uᵀRu dt`` (:func:`odyssey_sim.linear.design.lqr`).

The force is applied through the plant's *ideal* actuator (``PlantCommand.ideal_force``), i.e.
with no azimuth dynamics — exactly what the paper calls "the LQR implemented perfectly". The
command is clipped in magnitude, ``u <- u * min(1, F_max / |u|)`` with
``F_max = params.max_vectored_thrust`` (200 N, the vectored pair's total), so that the reference
never uses more force than the physical thrusters could give. The plant's 68 ms force lag acts on
it as on every actuator; the design neglects the lag, as the paper does.

Default weights (Bryson-style, ``Q_ii = 1 / x_i,max²``, ``R = I / u_max²``)
--------------------------------------------------------------------------
The paper gives only the closed-loop poles ("slow and fast closed-loop poles at about one and
3.6 rad/s"). A grid search over the four Bryson maxima (X, Z, theta, one common velocity
maximum; ``u_max = 200 N``), scored by ``ln²(|p|_min / 1) + ln²(|p|_max / 3.6)`` and
restricted to designs whose linear response from the default scenario (0.3 m, 0.3 m, 5°) peaks
at ``|u| <= 200 N`` (so the reference is not saturated — the paper's "implemented perfectly"),
gave ``X_max = 0.1 m``, ``Z_max = 10^-1.2 m = 0.063 m``, ``theta_max = 10^-1.75 rad = 1.0°``,
``v_max = 0.1`` (m/s and rad/s)::

    Q = diag(100, 251.2, 3162.3, 100, 100, 100),   R = diag(2.5e-5, 2.5e-5)

Closed-loop poles (rad/s, ``tests/test_controllers.py`` pins them): ``-3.72``,
``-2.53 ± 1.84j`` (|p| = 3.12), ``-1.10``, ``-0.59 ± 0.71j`` (|p| = 0.93): slow 0.93, fast 3.72.
Without the no-saturation restriction the search comes closer to (1, 3.6) but needs ~800 N
from the default offset: our plant's pitch authority is only the assembly's 0.1 m lever arm, so
a fast pitch pole costs a lot of force. The plant's transmission-zero pair
``-0.0355 ± 1.506j`` (from ``(u_U, u_V)`` to ``(X, Z)``) does not trap a closed-loop pole here,
because ``Q`` weights ``theta`` directly (the zeros are those of the position outputs only).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from controllers.base import Controller, Measurement, PlantCommand
from odyssey_sim.errors import InputError
from odyssey_sim.linear.design import LQRResult, lqr
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.vehicles.params import DEFAULT_PARAMS, VehicleParams

#: Default state weight (see the module docstring for how it was chosen).
DEFAULT_Q: tuple[float, ...] = (1e2, 10**2.4, 10**3.5, 1e2, 1e2, 1e2)
#: Default input weight, ``1 / (200 N)²`` on each of ``u_U``, ``u_V``.
DEFAULT_R: tuple[float, ...] = (2.5e-5, 2.5e-5)


def weight_matrix(value: ArrayLike, size: int, name: str) -> np.ndarray:
    """A ``size × size`` weight from a full matrix or a length-``size`` diagonal.

    Raises :class:`InputError` for a wrong shape or non-finite entries (definiteness is checked
    by :mod:`odyssey_sim.linear.design`).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric vector or matrix, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape == (size,):
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise InputError(
            f"{name} must be a {size}-vector (diagonal) or a {size}x{size} matrix, "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf entries")
    return arr


def positive_number(value: object, name: str, *, allow_zero: bool = False) -> float:
    """``float(value)`` if finite and > 0 (or >= 0), else :class:`InputError`."""
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(f"{name} must be a finite number {bound}, got {value!r}")
    return x


def design_force_lqr(
    Q: ArrayLike = DEFAULT_Q, R: ArrayLike = DEFAULT_R, params: VehicleParams = DEFAULT_PARAMS
) -> LQRResult:
    """Continuous LQR on the hover model: ``u = [u_U, u_V] = -K x`` (K is 2×6, N per state unit).

    Raises :class:`InputError` if ``Q`` is not PSD, ``R`` not PD, or either is non-finite.
    """
    model = hover_linear_model(params)
    return lqr(model.A, model.B, weight_matrix(Q, 6, "Q"), weight_matrix(R, 2, "R"))


class DirectLQR(Controller):
    """``u = sat(-K x)`` applied as an ideal body force at the assembly, every physics step.

    Parameters
    ----------
    Q : 6-vector (diagonal) or 6×6 state weight, default :data:`DEFAULT_Q`.
    R : 2-vector (diagonal) or 2×2 input weight (1/N²), default :data:`DEFAULT_R`.
    params : vehicle parameters of the design model (and the force limit).
    force_limit : magnitude limit of the commanded force (N), default
        ``params.max_vectored_thrust``.
    """

    name = "direct-lqr"
    update_period = None

    def __init__(
        self,
        *,
        Q: ArrayLike = DEFAULT_Q,
        R: ArrayLike = DEFAULT_R,
        params: VehicleParams = DEFAULT_PARAMS,
        force_limit: float | None = None,
    ) -> None:
        self.params = params
        self.design = design_force_lqr(Q, R, params)
        self.K = self.design.K
        self.Q = weight_matrix(Q, 6, "Q")
        self.R = weight_matrix(R, 2, "R")
        limit = params.max_vectored_thrust if force_limit is None else force_limit
        self.force_limit = positive_number(limit, "force_limit")

    def reset(self, measurement: Measurement) -> None:
        """Stateless: nothing to clear."""

    def force_command(self, state: np.ndarray) -> np.ndarray:
        """The unclipped LQR force ``-K x`` (N), ``x`` in the paper state order."""
        return -(self.K @ np.asarray(state, dtype=float))

    def update(self, measurement: Measurement) -> PlantCommand:
        u = self.force_command(measurement.state)
        mag = math.hypot(u[0], u[1])
        if mag > self.force_limit:
            u = u * (self.force_limit / mag)
        return PlantCommand(ideal_force=(float(u[0]), float(u[1])))

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "update_period": self.update_period,
            "cycle_s": None,
            "Q_diag": np.diag(self.Q).tolist(),
            "R_diag": np.diag(self.R).tolist(),
            "force_limit_N": self.force_limit,
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in self.design.poles],
        }
