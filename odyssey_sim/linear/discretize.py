"""Exact discretization for sequential linearization (Hover, §3 eq. 4-5 and §4 eq. 6).

The paper fixes a periodic azimuth trajectory so the plant becomes ``xdot = A x + B(t) u``,
splits each physical cycle ``Δt`` into ``n`` sub-intervals ``[t_{i-1}, t_i)`` (``t_0 = 0``,
``t_n = Δt``, widths ``w_i = t_i - t_{i-1}``), and makes each sub-interval's thrust level its
own input channel. Over one cycle

.. math::

    x[k+1] = e^{A Δt} x[k] + \\sum_{i=1}^{n} Γ_i u_i[k],
    \\qquad Γ_i = \\int_{t_{i-1}}^{t_i} e^{A (Δt - s)} b_i(s) \\, ds ,

where ``b_i(s)`` is the input matrix in force during sub-interval ``i``.

* :func:`split_zoh` — ``b_i`` constant (the paper's eq. 5):
  ``Γ_i = e^{A (Δt - t_i)} ∫_0^{w_i} e^{A s} ds B_i``. The printed eq. 5 writes the factor as
  ``e^{A (n-i) Δt}``; for even widths the correct factor is ``e^{A (n-i) Δt / n}`` (the ``/n``
  is missing in print; ``tests/test_discretize.py`` shows the printed form disagrees with ODE
  integration).
* :func:`rotating_zoh_constant_rate` — the thrust keeps turning *within* each sub-interval,
  ``b(α) = B_c cos α + B_s sin α`` with ``α(t) = α_0 + ω t``: exact by a Van Loan block
  exponential of ``A`` augmented with a harmonic oscillator.
* :func:`rotating_zoh` — any azimuth trajectory ``α(t)`` (e.g. the hard-limited sweep
  ``α(t) = ᾱ cos(2π t/Δt)`` of §4) by adaptive quadrature.
* :func:`fixed_direction_inputs` — the paper's quarter-axis approximation (eq. 6) in general:
  each sub-interval uses the fixed direction ``α`` at one chosen point of it, giving the
  ``Bs`` for :func:`split_zoh`.

Times are in seconds, angles in radians, measured from the start of the cycle (the sampling
instant ``t_k``, which coincides with the start of the first sub-interval).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from odyssey_sim.errors import InputError
from odyssey_sim.validation import finite_matrix

FloatArray = NDArray[np.float64]

#: Relative tolerance used to check that ``sum(widths)`` equals a given ``dt``.
WIDTH_SUM_RTOL = 1e-9


# ---- validation helpers ---------------------------------------------------------------------
def _square(A: ArrayLike, name: str = "A") -> FloatArray:
    arr = finite_matrix(A, name)
    if arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
        raise InputError(f"{name} must be square and non-empty, got shape {arr.shape}")
    return arr


def _input_matrix(B: ArrayLike, p: int, name: str) -> FloatArray:
    arr = finite_matrix(B, name)
    if arr.shape[0] != p:
        raise InputError(f"{name} must have {p} rows (the size of A), got shape {arr.shape}")
    if arr.shape[1] < 1:
        raise InputError(f"{name} must have at least one column, got shape {arr.shape}")
    return arr


def _positive_scalar(value: float, name: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    return x


def _widths(widths: ArrayLike, dt: float | None, n: int | None = None) -> FloatArray:
    """Validated sub-interval widths (s): 1-D, finite, > 0, summing to ``dt`` if given."""
    try:
        w = np.asarray(widths, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"widths must be a sequence of numbers, got {widths!r}") from None
    if w.size < 1:
        raise InputError("widths must hold at least one sub-interval width (n >= 1)")
    if not np.all(np.isfinite(w)):
        raise InputError("widths contains NaN or inf entries")
    if np.any(w <= 0.0):
        raise InputError(f"widths must all be > 0 s, got {w.tolist()}")
    if n is not None and w.size != n:
        raise InputError(f"widths has {w.size} entries but there are {n} input matrices in Bs")
    if dt is not None:
        dt = _positive_scalar(dt, "dt")
        if abs(w.sum() - dt) > WIDTH_SUM_RTOL * dt:
            raise InputError(f"widths sum to {w.sum()!r} s but must sum to the cycle dt = {dt!r} s")
    return w


def even_widths(dt: float, n: int) -> FloatArray:
    """``n`` equal sub-interval widths ``dt / n`` (s) of a cycle ``dt`` (s)."""
    dt = _positive_scalar(dt, "dt")
    if int(n) != n or n < 1:
        raise InputError(f"n (number of sub-intervals) must be an integer >= 1, got {n!r}")
    return np.full(int(n), dt / int(n))


# ---- plain zero-order hold ----------------------------------------------------------------------
def zoh(A: ArrayLike, B: ArrayLike, dt: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretization ``(Φ, Γ)`` of ``xdot = A x + B u`` at step ``dt`` (s).

    ``Φ = e^{A dt}``, ``Γ = ∫_0^{dt} e^{A s} ds B`` (paper eq. 4), computed by python-control's
    :func:`control.sample_system` with ``method='zoh'``.
    """
    A = _square(A)
    B = _input_matrix(B, A.shape[0], "B")
    dt = _positive_scalar(dt, "dt")
    p, m = B.shape
    import control  # on use only: importing it costs ~1.2 s

    sysc = control.ss(A, B, np.eye(p), np.zeros((p, m)))
    sysd = control.sample_system(sysc, dt, method="zoh")
    return np.asarray(sysd.A, dtype=float), np.asarray(sysd.B, dtype=float)


# ---- split zero-order hold (eq. 5, corrected) ---------------------------------------------------
def _van_loan_hold(A: FloatArray, B: FloatArray, w: float) -> tuple[FloatArray, FloatArray]:
    """``(e^{A w}, ∫_0^w e^{A s} ds B)`` from one block exponential ``expm([[A, B], [0, 0]] w)``."""
    p, m = B.shape
    M = np.zeros((p + m, p + m))
    M[:p, :p] = A
    M[:p, p:] = B
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported by split_zoh
        E = expm(M * w)
    return E[:p, :p], E[:p, p:]


def split_zoh(
    A: ArrayLike, Bs: Sequence[ArrayLike], widths: ArrayLike, dt: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """Exact split-ZOH discretization of one cycle (the paper's eq. 5, corrected).

    Input matrix ``Bs[i]`` (p × m_i) is in force during sub-interval ``i`` of width
    ``widths[i]`` (s); the sub-intervals follow one another from the sampling instant, and
    their widths sum to the cycle ``Δt``. The channels of ``u[k]`` are the stacked inputs
    ``[u_1; ...; u_n]`` (Σ m_i entries), each held over its own sub-interval only. A zero
    matrix in ``Bs`` means "thrust off" during that sub-interval.

    .. math::

        Φ = e^{A Δt}, \\qquad
        Γ = [Γ_1 \\; \\cdots \\; Γ_n], \\qquad
        Γ_i = e^{A (Δt - t_i)} \\int_0^{w_i} e^{A s} \\, ds \\; B_i,
        \\quad t_i = \\sum_{j \\le i} w_j .

    Each ``(e^{A w_i}, ∫_0^{w_i} e^{As} ds B_i)`` comes from one Van Loan block exponential
    ``expm([[A, B_i], [0, 0]] w_i)``; the propagation factors ``e^{A (Δt - t_i)}`` are products
    of the later sub-intervals' ``e^{A w_j}``, and ``Φ`` is the product of all of them (equal to
    ``expm(A Δt)`` to rounding). No approximation beyond the hold itself; for even widths the
    factor is ``e^{A (n-i) Δt / n}`` (the printed eq. 5's ``e^{A (n-1) Δt}`` lacks the ``/n``).

    Parameters
    ----------
    A : (p, p) continuous-time state matrix (1/s).
    Bs : sequence of n ≥ 1 input matrices, each (p, m_i) with m_i ≥ 1.
    widths : (n,) sub-interval widths (s), all > 0.
    dt : optional cycle time Δt (s); if given, ``sum(widths)`` must equal it (rel. 1e-9).

    Returns
    -------
    Phi : (p, p) ndarray, ``e^{A Δt}``.
    Gamma : (p, Σ m_i) ndarray, so that ``x[k+1] = Phi x[k] + Gamma u[k]``.

    Raises
    ------
    ValueError
        Non-square or non-finite ``A``; empty ``Bs`` (n < 1); a ``Bs[i]`` with the wrong number
        of rows, no columns or non-finite entries; widths not > 0, not n of them, or not
        summing to ``dt``.
    """
    A = _square(A)
    p = A.shape[0]
    if isinstance(Bs, np.ndarray) and Bs.ndim == 2:
        raise InputError("Bs must be a sequence of input matrices (use [B] for n = 1)")
    try:
        Bs_list = list(Bs)
    except TypeError:
        raise InputError(f"Bs must be a sequence of input matrices, got {Bs!r}") from None
    if len(Bs_list) < 1:
        raise InputError("Bs must hold at least one input matrix (n >= 1), got none")
    mats = [_input_matrix(B, p, f"Bs[{i}]") for i, B in enumerate(Bs_list)]
    w = _widths(widths, dt, n=len(mats))
    holds = [_van_loan_hold(A, B, wi) for B, wi in zip(mats, w, strict=True)]
    after, Gamma = chain_subintervals(holds)
    if not (np.all(np.isfinite(after)) and np.all(np.isfinite(Gamma))):
        raise InputError(
            "A times the cycle time is too large: e^(A dt) overflows (non-finite Phi/Gamma)"
        )
    return after, Gamma


def chain_subintervals(
    maps: Sequence[tuple[FloatArray, FloatArray]],
) -> tuple[FloatArray, FloatArray]:
    """One cycle from its sub-interval maps ``z ↦ F_i z + G_i u_i`` (in time order):
    ``Φ = F_n ⋯ F_1`` and ``Γ = [F_n ⋯ F_2 G_1, …, F_n G_{n-1}, G_n]``.

    The products are built from the back; overflow gives non-finite entries (the callers
    check), not a warning.
    """
    q = maps[0][0].shape[0]
    blocks: list[FloatArray] = [np.empty((q, 0))] * len(maps)
    after = np.eye(q)  # F_n ... F_{i+1}
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(len(maps) - 1, -1, -1):
            F_i, G_i = maps[i]
            blocks[i] = after @ G_i
            after = after @ F_i
    return after, np.hstack(blocks)


# ---- thrust direction rotating within the sub-intervals ---------------------------------------
def _direction_columns(Bc: ArrayLike, Bs_: ArrayLike, p: int) -> tuple[FloatArray, FloatArray]:
    bc = _input_matrix(Bc, p, "Bc")
    bs = _input_matrix(Bs_, p, "Bs")
    if bc.shape != bs.shape:
        raise InputError(f"Bc and Bs must have the same shape, got {bc.shape} and {bs.shape}")
    return bc, bs


def rotating_zoh_constant_rate(
    A: ArrayLike,
    Bc: ArrayLike,
    Bs: ArrayLike,
    widths: ArrayLike,
    alpha0: float = 0.0,
    rate: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Exact discretization with the thrust direction turning at a constant rate.

    Channel ``i`` is a thrust level ``u_i`` held over sub-interval ``i``; the direction turns
    continuously, ``α(t) = α_0 + ω t`` with ``ω = rate`` (rad/s, default ``2π/Δt``: one turn
    per cycle), and the input matrix is ``b(α) = B_c cos α + B_s sin α`` (for the vehicle,
    ``b(α) = M⁻¹ T [cos α, sin α]ᵀ``).

    .. math::

        Γ_i = \\int_{t_{i-1}}^{t_i} e^{A (Δt - s)} b(α(s)) \\, ds .

    Method (exact): with ``ζ = u_i [cos α, sin α]ᵀ``, ``ζ̇ = Ω ζ`` with
    ``Ω = [[0, -ω], [ω, 0]]``, and ``ẋ = A x + [B_c  B_s] ζ``. So
    ``E = expm([[A, [B_c B_s]], [0, Ω]] w_i)`` gives ``x(t_i)`` from ``ζ(t_{i-1})``: the
    top-right block times ``[cos α(t_{i-1}), sin α(t_{i-1})]ᵀ``, then propagated by
    ``e^{A (Δt - t_i)}`` as in :func:`split_zoh`.

    Parameters
    ----------
    A : (p, p) continuous state matrix. Bc, Bs : (p, q) columns multiplying cos α and sin α
    (q = 1 for one thruster; q > 1 means q thrusters sharing the same azimuth).
    widths : (n,) sub-interval widths (s), > 0; Δt = sum(widths).
    alpha0 : azimuth at the sampling instant (rad). rate : dα/dt (rad/s), default 2π/Δt.

    Returns
    -------
    Phi : (p, p), ``e^{A Δt}``. Gamma : (p, n q).
    """
    A = _square(A)
    p = A.shape[0]
    bc, bs = _direction_columns(Bc, Bs, p)
    w = _widths(widths, None)
    dt = float(w.sum())
    omega = 2.0 * math.pi / dt if rate is None else float(rate)
    if not math.isfinite(omega) or not math.isfinite(float(alpha0)):
        raise InputError(f"rate and alpha0 must be finite, got {rate!r}, {alpha0!r}")
    q = bc.shape[1]
    # state [x (p); ζ_c (q); ζ_s (q)]: each column pair of (Bc, Bs) has its own oscillator copy
    M = np.zeros((p + 2 * q, p + 2 * q))
    M[:p, :p] = A
    M[:p, p : p + q] = bc
    M[:p, p + q :] = bs
    M[p : p + q, p + q :] = -omega * np.eye(q)
    M[p + q :, p : p + q] = omega * np.eye(q)
    starts = np.concatenate(([0.0], np.cumsum(w)[:-1]))
    local = []
    for t0, wi in zip(starts, w, strict=True):
        E = expm(M * wi)
        a0 = float(alpha0) + omega * t0
        local.append((E[:p, :p], E[:p, p : p + q] * math.cos(a0) + E[:p, p + q :] * math.sin(a0)))
    return chain_subintervals(local)


def rotating_zoh(
    A: ArrayLike,
    Bc: ArrayLike,
    Bs: ArrayLike,
    widths: ArrayLike,
    alpha: Callable[[float], float],
    epsrel: float = 1e-11,
    epsabs: float = 1e-13,
) -> tuple[FloatArray, FloatArray]:
    """Discretization for any periodic azimuth trajectory ``α(t)``, by adaptive quadrature.

    .. math::

        Γ_i = e^{A (Δt - t_i)} \\int_{t_{i-1}}^{t_i} e^{A (t_i - s)}
              \\left(B_c \\cos α(s) + B_s \\sin α(s)\\right) ds ,

    integrated with :func:`scipy.integrate.quad_vec` (Gauss-Kronrod 21, max-norm error
    control) to ``epsabs + epsrel·|Γ_i|`` per sub-interval; with the defaults the result agrees
    with the exact constant-rate formula to ~1e-11 relative. Use it for e.g. the hard-limited
    sweep of §4, ``α(t) = ᾱ cos(2π t/Δt)``. ``alpha`` is called with ``t`` in ``[0, Δt]``
    (s from the sampling instant) and returns radians. Raises ValueError if the quadrature
    reports that the tolerance was not met.

    Returns
    -------
    Phi : (p, p), ``e^{A Δt}``. Gamma : (p, n q).
    """
    A = _square(A)
    p = A.shape[0]
    bc, bs = _direction_columns(Bc, Bs, p)
    w = _widths(widths, None)
    if not callable(alpha):
        raise InputError("alpha must be a callable alpha(t) -> angle (rad)")
    from scipy.integrate import quad_vec  # on use only: importing it costs ~0.3 s

    ends = np.cumsum(w)
    starts = ends - w
    blocks = []
    for t0, t1 in zip(starts, ends, strict=True):

        def integrand(s: float, t1: float = t1) -> FloatArray:
            a = float(alpha(s))
            return expm(A * (t1 - s)) @ (bc * math.cos(a) + bs * math.sin(a))

        val, err, info = quad_vec(
            integrand, t0, t1, epsabs=epsabs, epsrel=epsrel, norm="max", full_output=True
        )
        if not info.success:
            raise InputError(f"quadrature did not reach the tolerance on [{t0}, {t1}] s: {err}")
        blocks.append(expm(A * (ends[-1] - t1)) @ val)
    return expm(A * ends[-1]), np.hstack(blocks)


def constant_rate_azimuth(dt: float, alpha0: float = 0.0) -> Callable[[float], float]:
    """``α(t) = α_0 + 2π t / Δt`` (rad): one turn per cycle ``dt`` (s)."""
    dt = _positive_scalar(dt, "dt")
    return lambda t: alpha0 + 2.0 * math.pi * t / dt


def sweep_azimuth(dt: float, alpha_max: float) -> Callable[[float], float]:
    """The hard-limited sweep of §4, ``α(t) = ᾱ cos(2π t / Δt)`` (rad), ``|α| ≤ ᾱ``."""
    dt = _positive_scalar(dt, "dt")
    return lambda t: alpha_max * math.cos(2.0 * math.pi * t / dt)


def fixed_direction_inputs(
    Bc: ArrayLike,
    Bs: ArrayLike,
    widths: ArrayLike,
    alpha: Callable[[float], float] | None = None,
    at: float = 0.0,
) -> list[FloatArray]:
    """Input matrices for :func:`split_zoh` with the direction frozen in each sub-interval.

    Sub-interval ``i`` uses ``B_i = B_c cos α(τ_i) + B_s sin α(τ_i)`` with
    ``τ_i = t_{i-1} + at · w_i`` (``at = 0``: start of the sub-interval, the default;
    ``0.5``: midpoint). ``alpha`` defaults to one turn per cycle from 0,
    ``α(t) = 2π t/Δt``. With n = 4 even widths and the defaults this is the paper's
    quarter-axis model (eq. 6): directions ``+x, +z, -x, -z`` for ``u_1 ... u_4``.
    """
    w = _widths(widths, None)
    bc = finite_matrix(Bc, "Bc")
    bs = finite_matrix(Bs, "Bs")
    if bc.shape != bs.shape:
        raise InputError(f"Bc and Bs must have the same shape, got {bc.shape} and {bs.shape}")
    at = float(at)
    if not 0.0 <= at <= 1.0:
        raise InputError(f"at must be a fraction of the sub-interval in [0, 1], got {at!r}")
    if alpha is None:
        alpha = constant_rate_azimuth(float(w.sum()))
    starts = np.concatenate(([0.0], np.cumsum(w)[:-1]))
    out = []
    for t0, wi in zip(starts, w, strict=True):
        a = float(alpha(t0 + at * wi))
        out.append(bc * math.cos(a) + bs * math.sin(a))
    return out
