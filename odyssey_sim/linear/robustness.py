"""Robustness of a closed loop: stability radius and classical loop margins.

* :func:`stability_radius` — Martin & Hewer's measure for a discrete closed-loop matrix
  ``G = Φ - Γ K`` (paper §3, ref. 15): the 2-norm of the smallest complex unstructured
  ``ΔG`` that makes ``G + ΔG`` unstable,
  ``r(G) = min_{|z| = 1} σ_min(z I - G)``.
* :func:`loop_margins` — gain / phase / disk margins at the plant input, loop-at-a-time for
  MIMO, the input sensitivity peak ``‖S‖∞`` and the closed-loop bandwidth, for the state
  feedback loop ``L = K (sI - A)⁻¹ B`` (continuous) or ``L = K (zI - Φ)⁻¹ Γ`` (discrete).

Frequencies are in rad/s; a discrete loop with sample time ``dt`` (s) is evaluated on
``z = e^{jω dt}``, ``0 ≤ ω ≤ π/dt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize_scalar

from odyssey_sim.errors import InputError

FloatArray = NDArray[np.float64]

#: Grid points per half circle for the stability-radius search (plus the eigenvalue angles).
RADIUS_GRID = 128
#: Number of best grid minima refined by a safeguarded Newton search.
RADIUS_CANDIDATES = 3
#: Newton steps (on the angle, rad) below this end the refinement. Newton on
#: ``λ_min(θ) = σ_min²`` converges quadratically (``λ_min`` is a parabola at a narrow dip), so
#: the last step taken is far below it; the radius error is of order ``σ'' · step²``.
RADIUS_THETA_TOL = 1e-10
#: Most Newton / bisection iterations per candidate.
RADIUS_MAX_ITER = 60


def _square(G: ArrayLike, name: str) -> NDArray:
    try:
        arr = np.asarray(G)
        arr = arr.astype(complex if np.iscomplexobj(arr) else float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a numeric matrix: {exc}") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
        raise InputError(f"{name} must be a square non-empty matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf entries")
    return arr


def sigma_min_on_circle(G: ArrayLike, theta: ArrayLike) -> FloatArray:
    """``σ_min(e^{jθ} I - G)`` for each angle ``θ`` (rad), vectorised."""
    G = _square(G, "G")
    th = np.atleast_1d(np.asarray(theta, dtype=float))
    M = np.exp(1j * th)[:, None, None] * np.eye(G.shape[0]) - G
    return np.linalg.svd(M, compute_uv=False)[:, -1]


def _slope_curvature(G: NDArray, theta: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(σ, λ', λ'')`` at each ``θ`` for ``λ(θ) = σ(θ)²``, ``σ = σ_min(e^{jθ}I - G)``.

    From one SVD ``M = zI - G = Σ σ_k u_k v_kᴴ`` (``σ = σ_0`` the smallest), with
    ``M' = j z I``, ``M'' = -z I``, ``a_k = u_kᴴ M' v``, ``b_k = uᴴ M' v_k`` (second-order
    perturbation of the Hermitian dilation ``[[0, M], [Mᴴ, 0]]``, eigenvalues ``±σ_k``)::

        σ'  = Re(a_0)
        σ'' = Re(uᴴ M'' v) + |a_0 - conj(b_0)|² / (4σ)
              + ½ Σ_{k>0} [ |a_k + conj(b_k)|² / (σ - σ_k) + |a_k - conj(b_k)|² / (σ + σ_k) ]

    and ``λ' = 2σσ'``, ``λ'' = 2(σ'² + σσ'')``. Every term is as accurate as the SVD.
    """
    z = np.exp(1j * theta)
    U, sv, Vh = np.linalg.svd(z[:, None, None] * np.eye(G.shape[0]) - G)
    W = U.conj().transpose(0, 2, 1) @ Vh.conj().transpose(0, 2, 1)  # W[k, l] = u_kᴴ v_l
    jz = (1j * z)[:, None]
    sig = sv[:, -1]
    a = jz * W[:, :, -1]  # a_k = u_kᴴ M' v
    b = jz * W[:, -1, :]  # b_k = uᴴ M' v_k
    d1s = a[:, -1].real
    plus = np.abs(a + b.conj()) ** 2
    minus = np.abs(a - b.conj()) ** 2
    others = sv[:, :-1]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d2s = (
            (-z * W[:, -1, -1]).real
            + minus[:, -1] / (4.0 * sig)
            + 0.5
            * np.sum(
                plus[:, :-1] / (sig[:, None] - others) + minus[:, :-1] / (sig[:, None] + others),
                axis=1,
            )
        )
        d2 = 2.0 * (d1s**2 + sig * d2s)
    return sig, 2.0 * sig * d1s, d2


def _newton_minimise(
    G: NDArray,
    x: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    symmetric: bool,
) -> FloatArray:
    """Smallest ``σ_min(e^{jθ}I - G)`` met by a safeguarded Newton search for a local minimum
    of ``λ(θ) = σ_min²`` in each ``[lo, hi]``, started at ``x`` (all candidates at once).

    The ends are evaluated first: where ``λ`` is monotone towards an end the minimum over the
    bracket is that end. Otherwise the bracket shrinks on the sign of ``λ'``
    (:func:`_slope_curvature`); a Newton step leaving it (or ``λ'' ≤ 0``, e.g. at a crossing
    of the two smallest singular values) is replaced by bisection. The value returned per
    candidate is the least SVD ``σ_min`` among the angles visited. ``symmetric`` (real
    ``G``): ``θ = 0`` and ``π`` are taken as exactly stationary.
    """
    nc = x.shape[0]
    sig, d1_all, d2_all = _slope_curvature(G, np.concatenate((x, lo, hi)))
    best = sig.reshape(3, nc).min(axis=0)
    d1, d1_lo, d1_hi = d1_all.reshape(3, nc)
    d2 = d2_all[:nc]
    if symmetric:  # real G: σ is even in θ, so θ = 0 and π are exactly stationary
        d1[(x == 0.0) | (x == math.pi)] = 0.0
    x, lo, hi = x.copy(), lo.copy(), hi.copy()
    active = ~(((d1_lo >= 0) & (d1 > 0)) | ((d1_hi <= 0) & (d1 < 0)))
    for _ in range(RADIUS_MAX_ITER):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        xa, g1, g2 = x[idx], d1[idx], d2[idx]
        # a stationary point that is not a minimum (e.g. θ = 0 between two symmetric dips):
        # go on in the half whose end slopes down into the bracket
        flat_max = (g1 == 0) & ~(g2 > 0)
        left = flat_max & (d1_lo[idx] < 0)
        la = np.where((g1 < 0) | (flat_max & ~left), xa, lo[idx])
        ha = np.where((g1 > 0) | left, xa, hi[idx])
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = xa - g1 / g2
        ok = np.isfinite(newton) & (g2 > 0) & (newton >= la) & (newton <= ha)
        xn = np.where((g1 == 0) & (g2 > 0), xa, np.where(ok, newton, 0.5 * (la + ha)))
        lo[idx], hi[idx] = la, ha
        moving = np.abs(xn - xa) > RADIUS_THETA_TOL
        active[idx[~moving]] = False
        idx, xn = idx[moving], xn[moving]
        if idx.size == 0:
            break
        sig, d1[idx], d2[idx] = _slope_curvature(G, xn)
        x[idx] = xn
        best[idx] = np.minimum(best[idx], sig)
    return best


def stability_radius(G: ArrayLike) -> float:
    """Complex unstructured stability radius of a discrete closed-loop matrix ``G``.

    .. math::

        r(G) = \\min_{θ \\in [0, 2π)} σ_{\\min}(e^{jθ} I - G),

    the 2-norm of the smallest ``ΔG`` (complex, unstructured) putting an eigenvalue of
    ``G + ΔG`` on the unit circle (Martin & Hewer 1987). Returns ``0.0`` if ``G`` is not
    Schur stable (``max |eig(G)| ≥ 1``).

    Method: σ_min on a grid of ``RADIUS_GRID`` angles per half circle plus the angles of the
    eigenvalues of ``G`` (where the narrow dips of lightly damped modes lie), one batched SVD;
    then a safeguarded Newton search on ``σ_min(θ)²`` (slope and curvature from the SVD, see
    :func:`_slope_curvature`) over ± one grid spacing around each of the
    ``RADIUS_CANDIDATES`` best local grid minima, all candidates in one batched SVD per step.
    The result is the least σ_min met. (The Gram matrix ``(zI - G)ᴴ(zI - G)`` would be cheaper
    per angle but its smallest eigenvalue carries a rounding of ``eps σ_max²``: ~1e-3
    relative for the vehicle's closed loop.) For real ``G`` the function is even
    in ``θ`` and only ``[0, π]`` is searched. For a normal ``G`` the result is ``1 - max |eig(G)|``.
    """
    G = _square(G, "G")
    eig = np.linalg.eigvals(G)
    if np.max(np.abs(eig)) >= 1.0:
        return 0.0
    real = not np.iscomplexobj(G)
    top = math.pi if real else 2.0 * math.pi
    n_grid = RADIUS_GRID if real else 2 * RADIUS_GRID
    base = np.linspace(0.0, top, n_grid + 1)
    ang = np.mod(np.angle(eig), 2.0 * math.pi)
    if real:
        ang = np.where(ang > math.pi, 2.0 * math.pi - ang, ang)
    theta = np.unique(np.concatenate((base, ang)))
    theta = theta[np.concatenate(([True], np.diff(theta) > 1e-12))]  # a pair's two roundings
    f = sigma_min_on_circle(G, theta)
    # local minima of the sampled function (ends included: θ = 0 and π are symmetric points)
    left = np.concatenate(([np.inf], f[:-1]))
    right = np.concatenate((f[1:], [np.inf]))
    if not real:  # periodic
        left[0], right[-1] = f[-2], f[1]
    idx = np.flatnonzero((f <= left) & (f <= right))
    idx = idx[np.argsort(f[idx], kind="stable")][:RADIUS_CANDIDATES]
    h = top / n_grid
    x0 = theta[idx]
    return float(_newton_minimise(G, x0, x0 - h, x0 + h, real).min())


# ---- loop margins -----------------------------------------------------------------------------
@dataclass(frozen=True)
class LoopMargins:
    """Margins of a state-feedback loop broken at the plant input.

    Per-channel arrays (length m) are loop-at-a-time: channel j's loop is broken while the
    other channels stay closed; for m = 1 this is the single loop ``K (sI - A)⁻¹ B``.

    Attributes
    ----------
    gain_margin : (m,) upward gain margin (factor; ``inf`` if the phase never crosses -180°).
    gain_margin_db : (m,) the same in dB.
    phase_margin_deg : (m,) phase margin (deg; ``inf`` if |L| never crosses 1).
    phase_crossover : (m,) frequency of the gain margin (rad/s; nan if none).
    gain_crossover : (m,) frequency of the phase margin (rad/s; nan if none).
    disk_margin : (m,) balanced (skew 0) disk margin of each loop-at-a-time channel,
        ``α = 1 / max_ω |(S - T)/2|`` (:func:`control.disk_margins`).
    disk_gain_margin_db : (m,) the gain variation the disk margin covers (dB, ±).
    disk_phase_margin_deg : (m,) the phase variation the disk margin covers (deg, ±).
    sensitivity_peak : ``‖S‖∞ = max_ω σ_max((I + L)⁻¹)`` of the full MIMO input sensitivity.
    sensitivity_peak_frequency : its frequency (rad/s).
    bandwidth : closed-loop bandwidth (rad/s): the lowest ω where ``σ_max(T(jω))`` falls
        below ``σ_max(T(0)) / √2`` (-3 dB), ``T = I - S`` the input complementary
        sensitivity; ``inf`` if it never does below the Nyquist frequency (discrete) or the
        frequency grid's top (continuous).
    dt : None for a continuous loop, else the sample time (s).
    """

    gain_margin: FloatArray
    gain_margin_db: FloatArray
    phase_margin_deg: FloatArray
    phase_crossover: FloatArray
    gain_crossover: FloatArray
    disk_margin: FloatArray
    disk_gain_margin_db: FloatArray
    disk_phase_margin_deg: FloatArray
    sensitivity_peak: float
    sensitivity_peak_frequency: float
    bandwidth: float
    dt: float | None


def _frequency_grid(A: FloatArray, dt: float | None, n: int = 2000) -> FloatArray:
    if dt is not None:
        nyq = math.pi / dt
        return np.concatenate((np.logspace(math.log10(nyq) - 5, math.log10(nyq), n),))
    lam = np.abs(np.linalg.eigvals(A))
    lam = lam[lam > 0]
    lo = 1e-4 * (lam.min() if lam.size else 1.0)
    hi = 1e3 * (lam.max() if lam.size else 1.0)
    return np.logspace(math.log10(lo), math.log10(hi), n)


def _complementary_response(
    Acl: FloatArray, B: FloatArray, K: FloatArray, w: FloatArray, dt: float | None
) -> NDArray:
    """``T(jω) = K (sI - A_cl)⁻¹ B`` (so ``S = I - T``), stacked over ω."""
    s = np.exp(1j * w * dt) if dt is not None else 1j * w
    M = s[:, None, None] * np.eye(Acl.shape[0]) - Acl
    return K @ np.linalg.solve(M, np.broadcast_to(B, (len(w),) + B.shape))


def _loop_value(A: FloatArray, B: FloatArray, K: FloatArray, w: float, dt: float | None) -> float:
    """Real part of the SISO ``L = K (sI - A)⁻¹ B`` at ``s = jω`` (or ``z = e^{jω dt}``) when
    that point is real (ω = 0 or z = -1); ``nan`` if ``sI - A`` is singular there."""
    s = complex(np.exp(1j * w * dt)) if dt is not None else 1j * w
    try:
        val = (K @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B))[0, 0]
    except np.linalg.LinAlgError:
        return math.nan
    return float(val.real) if abs(val.imag) <= 1e-12 * max(1.0, abs(val)) else math.nan


def loop_margins(
    A: ArrayLike, B: ArrayLike, K: ArrayLike, dt: float | None = None, omega: ArrayLike = None
) -> LoopMargins:
    """Classical margins of the state-feedback loop ``u = -K x`` broken at the plant input.

    Loop transfer (m×m): ``L(s) = K (sI - A)⁻¹ B`` (continuous, ``dt=None``) or
    ``L(z) = K (zI - A)⁻¹ B`` with ``A, B = Φ, Γ`` (discrete, sample time ``dt`` s).
    Channel ``j`` loop-at-a-time: ``L_j = K_j (sI - A + B_{¬j} K_{¬j})⁻¹ B_j``.
    Gain and phase margins come from :func:`control.stability_margins` and the balanced disk
    margins from :func:`control.disk_margins` (per SISO channel: python-control needs slycot,
    not installed, for the multivariable disk margin; the MIMO interaction is reported through
    the full ``‖S‖∞`` instead). ``‖S‖∞`` and the bandwidth use a log frequency grid (2000
    points up to Nyquist, or ``omega``), the peak refined by a bounded scalar search and the
    -3 dB crossing by root bracketing.
    """
    A_ = np.asarray(A, dtype=float)
    if A_.ndim != 2 or A_.shape[0] != A_.shape[1] or A_.shape[0] == 0:
        raise InputError(f"A must be a square non-empty matrix, got shape {A_.shape}")
    B_ = np.asarray(B, dtype=float)
    if B_.ndim != 2 or B_.shape[0] != A_.shape[0]:
        raise InputError(f"B must have {A_.shape[0]} rows (the size of A), got {B_.shape}")
    K_ = np.asarray(K, dtype=float)
    if K_.shape != (B_.shape[1], A_.shape[0]):
        raise InputError(f"K must be {B_.shape[1]}x{A_.shape[0]}, got shape {K_.shape}")
    for name, arr in (("A", A_), ("B", B_), ("K", K_)):
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} contains NaN or inf entries")
    if dt is not None and (not math.isfinite(dt) or dt <= 0):
        raise InputError(f"dt must be a finite number > 0 or None, got {dt!r}")
    m = B_.shape[1]
    w = _frequency_grid(A_, dt) if omega is None else np.asarray(omega, dtype=float)
    sys_dt = 0 if dt is None else dt
    import control  # on use only: importing it costs ~1.2 s

    gm, pm, wpc, wgc, dm, dgm, dpm = (np.empty(m) for _ in range(7))
    for j in range(m):
        others = [c for c in range(m) if c != j]
        Aj = A_ - B_[:, others] @ K_[others]
        Lj = control.ss(Aj, B_[:, [j]], K_[[j]], [[0.0]], sys_dt)
        g, p, _sm, w_pc, w_gc, _wms = control.stability_margins(Lj, returnall=False)
        # python-control misses a -180° crossing exactly at an end of the frequency range
        # (ω = 0, or z = -1 at Nyquist for a discrete loop), where a real L is real: check both
        ends = [0.0] if dt is None else [0.0, math.pi / dt]
        for w_end in ends:
            L_end = _loop_value(Aj, B_[:, [j]], K_[[j]], w_end, dt)
            if L_end < 0 and -1.0 / L_end < g:
                g, w_pc = -1.0 / L_end, w_end
        gm[j], pm[j] = g, p
        wpc[j], wgc[j] = w_pc, w_gc
        d, dg, dp = control.disk_margins(Lj, w, skew=0.0)
        dm[j], dgm[j], dpm[j] = d, dg, dp
    with np.errstate(divide="ignore"):
        gm_db = 20.0 * np.log10(gm)

    Acl = A_ - B_ @ K_
    eye = np.eye(m)

    def s_max(x: FloatArray) -> FloatArray:
        S = eye - _complementary_response(Acl, B_, K_, np.atleast_1d(x), dt)
        return np.linalg.svd(S, compute_uv=False)[:, 0]

    sv = s_max(w)
    i = int(np.argmax(sv))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, len(w) - 1)]
    peak, w_peak = float(sv[i]), float(w[i])
    if hi > lo:
        res = minimize_scalar(lambda x: -float(s_max(x)[0]), bounds=(lo, hi), method="bounded")
        if -res.fun > peak:
            peak, w_peak = float(-res.fun), float(res.x)

    T = _complementary_response(Acl, B_, K_, w, dt)
    t_sv = np.linalg.svd(T, compute_uv=False)[:, 0]
    t0 = np.linalg.svd(_complementary_response(Acl, B_, K_, np.array([0.0]), dt), compute_uv=False)[
        0, 0
    ]
    level = t0 / math.sqrt(2.0)
    below = np.flatnonzero(t_sv < level)
    bandwidth = math.inf
    if below.size:
        k = int(below[0])
        bandwidth = float(w[k])
        if k > 0:

            def gap(x: float) -> float:
                T_x = _complementary_response(Acl, B_, K_, np.array([x]), dt)
                return float(np.linalg.svd(T_x, compute_uv=False)[0, 0]) - level

            bandwidth = float(brentq(gap, w[k - 1], w[k], xtol=1e-12 * w[k]))
    return LoopMargins(gm, gm_db, pm, wpc, wgc, dm, dgm, dpm, peak, w_peak, bandwidth, dt)
