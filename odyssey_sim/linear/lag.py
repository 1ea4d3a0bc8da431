"""The lifted cycle model with the thrusters' first-order force lag (paper §4: "modelled").

The split-ZOH design (:mod:`odyssey_sim.linear.discretize`) assumes the thrust level ``u_i``
acts the instant it is commanded. The plant's thrusters deliver a lagged force ``f``:

.. math::

    \\dot f = (u_i - f) / τ \\quad (t \\in \\text{sub-interval } i), \\qquad
    \\dot x = A x + b(α(t)) f, \\quad b(α) = B_c \\cos α + B_s \\sin α ,

with ``τ`` (s) the thrusters' time constant and the azimuth ``α(t) = α_0 + ω t`` turning at
the constant rate ``ω`` (rad/s). ``f`` (N) is a state carried across sub-intervals and across
cycles, so the lifted model over one cycle ``Δt`` is, for ``z = [x; f]`` (``p + 1`` states),

.. math::

    z[k+1] = Φ_z z[k] + Γ_z u[k], \\qquad u[k] = [u_1, \\dots, u_n]^T .

One unit's thrusters share one direction; with equal time constants and the equal split of the
unit's total command (:func:`odyssey_sim.interfaces.equal_split`), their summed force obeys the same
first-order lag, so one lag state per unit is exact.

Exact discretization (no quadrature)
------------------------------------
Inside a sub-interval ``f`` multiplies a turning direction, so the system is time varying.
Write ``ζ = f [\\cos α, \\sin α]^T`` and ``η = u_i [\\cos α, \\sin α]^T``. With
``Ω = [[0, -ω], [ω, 0]]``:

.. math::

    \\dot x = A x + [B_c \\; B_s] ζ, \\qquad
    \\dot ζ = (Ω - I/τ) ζ + η / τ, \\qquad
    \\dot η = Ω η ,

a time-invariant system, so one Van Loan block exponential ``E = expm(M w_i)`` of its matrix
``M`` maps ``(x, ζ, η)`` at the start of sub-interval ``i`` (width ``w_i``) to its end. The
start values are ``ζ = f [c_0, s_0]``, ``η = u_i [c_0, s_0]`` (``c_0 = \\cos α(t_{i-1})``...),
and ``f`` at the end is ``[c_1, s_1] ζ`` (``ζ`` stays parallel to ``[\\cos α, \\sin α]``). The
sub-interval maps ``z ↦ F_i z + G_i u_i`` are then chained exactly as in
:func:`~odyssey_sim.linear.discretize.split_zoh`. With ``ω = 0`` and a per-sub-interval fixed
direction this is the quarter-axis model with the lag (:func:`lagged_split_zoh`).

Times in s, angles in rad, forces in N; ``f`` in the state is the unit's total delivered thrust.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from odyssey_sim.errors import InputError
from odyssey_sim.linear.discretize import (
    _direction_columns,
    _square,
    _widths,
    chain_subintervals,
)
from odyssey_sim.validation import finite_matrix, positive_number

FloatArray = NDArray[np.float64]


def lagged_rotating_zoh(
    A: ArrayLike,
    Bc: ArrayLike,
    Bs: ArrayLike,
    widths: ArrayLike,
    tau: float,
    alpha0: float = 0.0,
    rate: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """``(Φ_z, Γ_z)`` of one cycle with the direction turning at ``rate`` and the force lagged.

    Parameters
    ----------
    A : (p, p) continuous state matrix (1/s). Bc, Bs : (p, 1) input columns multiplying
        ``cos α`` and ``sin α`` (one unit).
    widths : (n,) sub-interval widths (s), > 0; ``Δt = sum(widths)``.
    tau : the force lag's time constant (s, > 0).
    alpha0 : azimuth at the sampling instant (rad). rate : ``dα/dt`` (rad/s), default
        ``2π/Δt``.

    Returns
    -------
    Phi_z : (p+1, p+1) with the lag state last. Gamma_z : (p+1, n), one column per level.
    """
    A_ = _square(A)
    p = A_.shape[0]
    bc, bs = _direction_columns(Bc, Bs, p)
    if bc.shape[1] != 1:
        raise InputError(f"Bc and Bs must be single columns (one unit), got shape {bc.shape}")
    w = _widths(widths, None)
    tau = positive_number(tau, "tau")
    dt = float(w.sum())
    omega = 2.0 * math.pi / dt if rate is None else float(rate)
    if not (math.isfinite(omega) and math.isfinite(float(alpha0))):
        raise InputError(f"rate and alpha0 must be finite, got {rate!r}, {alpha0!r}")
    # augmented state [x (p); ζ (2); η (2)]
    M = np.zeros((p + 4, p + 4))
    M[:p, :p] = A_
    M[:p, p] = bc[:, 0]
    M[:p, p + 1] = bs[:, 0]
    rot = np.array([[0.0, -omega], [omega, 0.0]])
    M[p : p + 2, p : p + 2] = rot - np.eye(2) / tau
    M[p : p + 2, p + 2 :] = np.eye(2) / tau
    M[p + 2 :, p + 2 :] = rot
    starts = np.concatenate(([0.0], np.cumsum(w)[:-1]))
    maps = []
    for t0, wi in zip(starts, w, strict=True):
        E = expm(M * wi)
        a0, a1 = float(alpha0) + omega * t0, float(alpha0) + omega * (t0 + wi)
        d0 = np.array([math.cos(a0), math.sin(a0)])
        d1 = np.array([math.cos(a1), math.sin(a1)])
        F = np.zeros((p + 1, p + 1))
        F[:p, :p] = E[:p, :p]
        F[:p, p] = E[:p, p : p + 2] @ d0
        F[p, p] = d1 @ E[p : p + 2, p : p + 2] @ d0
        G = np.zeros((p + 1, 1))
        G[:p, 0] = E[:p, p + 2 :] @ d0
        G[p, 0] = d1 @ E[p : p + 2, p + 2 :] @ d0
        maps.append((F, G))
    return chain_subintervals(maps)


def lagged_split_zoh(
    A: ArrayLike, Bs: Sequence[ArrayLike], widths: ArrayLike, tau: float
) -> tuple[FloatArray, FloatArray]:
    """``(Φ_z, Γ_z)`` with a fixed direction per sub-interval (the quarter-axis model, eq. 6)
    and the force lag: ``ẋ = A x + B_i f``, ``ḟ = (u_i - f)/τ`` on sub-interval ``i``.

    ``Bs[i]`` is a (p, 1) column; each sub-interval is one Van Loan exponential of
    ``[[A, B_i, 0], [0, -1/τ, 1/τ], [0, 0, 0]]`` on ``[x; f; u_i]``.
    """
    A_ = _square(A)
    p = A_.shape[0]
    mats = [finite_matrix(B, f"Bs[{i}]") for i, B in enumerate(Bs)]
    if not mats or any(B.shape != (p, 1) for B in mats):
        raise InputError(f"Bs must be a non-empty sequence of ({p}, 1) columns")
    w = _widths(widths, None, n=len(mats))
    tau = positive_number(tau, "tau")
    maps = []
    for B, wi in zip(mats, w, strict=True):
        M = np.zeros((p + 2, p + 2))
        M[:p, :p] = A_
        M[:p, p] = B[:, 0]
        M[p, p] = -1.0 / tau
        M[p, p + 1] = 1.0 / tau
        E = expm(M * wi)
        maps.append((E[: p + 1, : p + 1], E[: p + 1, p + 1 :]))
    return chain_subintervals(maps)


def lag_state_update(Phi_z: ArrayLike, Gamma_z: ArrayLike) -> tuple[float, FloatArray]:
    """The lag state's own row: ``f[k+1] = a f[k] + g · u[k]`` (``a = e^{-Δt/τ}``).

    The force lag does not depend on the vehicle's motion, so the lag row of ``Φ_z`` has zeros
    in the ``x`` columns; a controller can therefore track ``f`` from its own commands.
    """
    P = np.asarray(Phi_z, dtype=float)
    G = np.asarray(Gamma_z, dtype=float)
    return float(P[-1, -1]), G[-1].copy()
