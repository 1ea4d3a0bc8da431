"""LQR design (continuous and discrete) and the thrust-change penalty of eq. 8.

Both regulators are thin, validating wrappers of python-control's routes without slycot
(:func:`control.lqr` and :func:`control.dlqr`: scipy's Riccati solvers, called directly so that
a design does not import python-control, ~1.2 s; no Riccati solver is written here). They minimise

.. math::

    J = \\int_0^\\infty (x^T Q x + u^T R u + 2 x^T N u) \\, dt
    \\quad\\text{or}\\quad
    J = \\sum_{k=0}^\\infty x_k^T Q x_k + u_k^T R u_k + 2 x_k^T N u_k

(paper eq. 7) with ``u = -K x``, and return an :class:`LQRResult`.

:func:`thrust_change_penalty` builds the paper's eq. 8 cost for any number n of split-ZOH
channels, with the delay state ``x_{p+1}[k+1] = u_n[k]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from sys import modules as _loaded_modules
from typing import TYPE_CHECKING, Literal

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from odyssey_sim.errors import InputError
from odyssey_sim.validation import finite_matrix

if TYPE_CHECKING:
    import control

FloatArray = NDArray[np.float64]

#: Relative tolerance for the symmetry and semidefiniteness checks of Q and R.
WEIGHT_TOL = 1e-10


@dataclass(frozen=True)
class LQRResult:
    """An LQR design ``u = -K x``.

    Attributes
    ----------
    K : (m, p) state-feedback gain.
    S : (p, p) stabilising Riccati solution; the optimal cost from ``x0`` is ``x0ᵀ S x0``.
    poles : (p,) closed-loop eigenvalues, eig(A - B K) (rad/s if continuous; z-plane if
        discrete).
    closed_loop : (p, p) closed-loop matrix ``A - B K`` (or ``Φ - Γ K``).
    dt : None for a continuous design, else the sample time (s) if known (``nan`` if the
        discrete design was given bare matrices).
    """

    K: FloatArray
    S: FloatArray
    poles: NDArray[np.complex128]
    closed_loop: FloatArray
    dt: float | None


@dataclass(frozen=True)
class AugmentedDesign:
    """A discrete plant augmented with the delay state and the eq. 8 weights.

    ``x_aug = [x; x_{p+1}]`` with ``x_aug[k+1] = Phi x_aug[k] + Gamma u[k]`` and per-step
    cost ``x_augᵀ Q x_aug + uᵀ R u + 2 x_augᵀ N u``.
    """

    Phi: FloatArray
    Gamma: FloatArray
    Q: FloatArray
    R: FloatArray
    N: FloatArray
    form: str


# ---- validation ---------------------------------------------------------------------------------
def _symmetric(M: FloatArray, name: str, size: int) -> FloatArray:
    if M.shape != (size, size):
        raise InputError(f"{name} must be {size}x{size}, got shape {M.shape}")
    scale = max(1.0, float(np.abs(M).max()))
    if np.abs(M - M.T).max() > WEIGHT_TOL * scale:
        raise InputError(f"{name} must be symmetric")
    return 0.5 * (M + M.T)


def _validate(
    A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, N: ArrayLike | None, a_name: str
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    b_name = "Gamma" if a_name == "Phi" else "B"
    A_ = finite_matrix(A, a_name)
    if A_.shape[0] != A_.shape[1] or A_.shape[0] == 0:
        raise InputError(f"{a_name} must be square and non-empty, got shape {A_.shape}")
    p = A_.shape[0]
    B_ = finite_matrix(B, b_name)
    if B_.shape[0] != p:
        raise InputError(f"{b_name} must have {p} rows (the size of {a_name}), got {B_.shape}")
    m = B_.shape[1]
    Q_ = _symmetric(finite_matrix(Q, "Q"), "Q", p)
    R_ = _symmetric(finite_matrix(R, "R"), "R", m)
    q_min = np.linalg.eigvalsh(Q_).min()
    if q_min < -WEIGHT_TOL * max(1.0, np.abs(Q_).max()):
        raise InputError(f"Q must be positive semidefinite, smallest eigenvalue {q_min:.3g}")
    r_min = np.linalg.eigvalsh(R_).min()
    # relative to R's own scale: a 6000 t ship's R ~ 1/(MN)^2 is as definite as Odyssey's
    if r_min <= WEIGHT_TOL * np.abs(R_).max():
        raise InputError(f"R must be positive definite, smallest eigenvalue {r_min:.3g}")
    N_ = np.zeros((p, m)) if N is None else finite_matrix(N, "N")
    if N_.shape != (p, m):
        raise InputError(f"N must be {p}x{m}, got shape {N_.shape}")
    return A_, B_, Q_, R_, N_


def _unpack(args: tuple, discrete: bool) -> tuple[tuple, float | None]:
    """``(A, B, Q, R[, N])`` or ``(sys, Q, R[, N])`` → ``((A, B, Q, R, N), dt)``."""
    # python-control is imported only where a caller already has (its import costs ~1.2 s: it
    # pulls in matplotlib.pyplot and scipy.signal); without it no argument is a StateSpace
    control = _loaded_modules.get("control")
    if args and control is not None and isinstance(args[0], control.StateSpace):
        sys = args[0]
        if discrete and not sys.isdtime():
            raise InputError("dlqr needs a discrete-time StateSpace (sys.dt > 0)")
        if not discrete and not sys.isctime(strict=True):
            raise InputError("lqr needs a continuous-time StateSpace (sys.dt == 0)")
        rest = args[1:]
        if len(rest) not in (2, 3):
            raise InputError("call as lqr(sys, Q, R[, N]) / dlqr(sys, Q, R[, N])")
        N = rest[2] if len(rest) == 3 else None
        dt = None if not discrete else (float(sys.dt) if sys.dt is not True else float("nan"))
        return (sys.A, sys.B, rest[0], rest[1], N), dt
    if len(args) not in (4, 5):
        raise InputError("call as lqr(A, B, Q, R[, N]) or lqr(sys, Q, R[, N])")
    N = args[4] if len(args) == 5 else None
    return (args[0], args[1], args[2], args[3], N), (float("nan") if discrete else None)


# ---- regulators ----------------------------------------------------------------------
#: A closed-loop pole closer than this to the stability boundary (relative: ``|z| >= 1 - m``,
#: ``Re(s) >= -m max(1, |A|_max)``) means the regulator did not stabilise it: the sign of a
#: mode that no input reaches, which a Riccati solver leaves in place.
_STABILITY_MARGIN = 1e-9


def _care_input_scaled(
    A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, N: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The continuous Riccati solution and gain with the inputs scaled to unit ``R`` diagonal
    (``u = T u~``, ``T = diag(R)^-1/2``): the same optimum, better conditioned when the inputs
    differ by orders of magnitude (a ship's forces in MN next to its moments in MN m). Tried
    only when the unscaled solve fails, so a design that solved before keeps its bits."""
    t = np.diag(1.0 / np.sqrt(np.diag(R)))
    b_s, r_s, n_s = B @ t, t @ R @ t, N @ t
    S = scipy.linalg.solve_continuous_are(A, b_s, Q, r_s, s=n_s)
    K = t @ np.linalg.solve(r_s, b_s.T @ S + n_s.T)
    return S, K


def lqr(*args: ArrayLike | control.StateSpace, N: ArrayLike | None = None) -> LQRResult:
    """Continuous LQR: ``lqr(A, B, Q, R[, N])`` or ``lqr(sys, Q, R[, N])``.

    Minimises ``∫ xᵀQx + uᵀRu + 2xᵀNu dt`` for ``ẋ = A x + B u`` with ``u = -K x``, via
    :func:`control.lqr`. ``Q`` (p×p) symmetric PSD, ``R`` (m×m) symmetric PD, ``N`` (p×m).

    Raises
    ------
    ValueError (:class:`~odyssey_sim.errors.InputError`)
        Non-square ``A``, row mismatch, NaN/inf, ``Q`` not PSD, ``R`` not PD, wrong ``N`` shape,
        or a discrete-time ``sys``.
    """
    (A, B, Q, R, N_), dt = _unpack(args + (() if N is None else (N,)), discrete=False)
    A, B, Q, R, N_ = _validate(A, B, Q, R, N_, "A")
    # control.lqr's route without slycot (control.mateqn.care with a cross weight), called
    # directly so that a design does not import python-control: the same solver and the same
    # operations, so the same bits.
    try:
        E_ = np.eye(A.shape[0])
        try:
            S = scipy.linalg.solve_continuous_are(A, B, Q, R, s=N_, e=E_)
            K = np.linalg.solve(R, B.T @ S @ E_ + N_.T)
        except (ValueError, np.linalg.LinAlgError):
            S, K = _care_input_scaled(A, B, Q, R, N_)
        E, _ = scipy.linalg.eig(A - B @ K, E_)
    except Exception as exc:  # scipy raises LinAlgError / ValueError variants
        raise InputError(
            f"LQR has no stabilising solution for these (A, B, Q, R, N): {exc}"
        ) from exc
    K = np.asarray(K, dtype=float)
    E = np.asarray(E)
    # A Riccati solver can return a "solution" for a model that is not stabilisable (a mode
    # on the imaginary axis that no input reaches); its gain leaves that mode where it is.
    if np.max(E.real) >= -_STABILITY_MARGIN * max(1.0, float(np.abs(A).max())):
        raise InputError(
            "LQR has no stabilising solution for these (A, B, Q, R, N): the closed loop keeps "
            f"a pole at Re = {np.max(E.real):.3g} (the model is not stabilisable)"
        )
    return LQRResult(K, np.asarray(S, dtype=float), E, A - B @ K, dt)


def dlqr(*args: ArrayLike | control.StateSpace, N: ArrayLike | None = None) -> LQRResult:
    """Discrete LQR: ``dlqr(Phi, Gamma, Q, R[, N])`` or ``dlqr(sys, Q, R[, N])``.

    Minimises ``Σ_k x_kᵀQx_k + u_kᵀRu_k + 2x_kᵀNu_k`` (eq. 7) for
    ``x[k+1] = Φ x[k] + Γ u[k]`` with ``u = -K x``, by :func:`control.dlqr`'s own route
    (:func:`scipy.linalg.solve_discrete_are`, then ``K = (R + ΓᵀSΓ)⁻¹(ΓᵀSΦ + Nᵀ)``).

    Raises
    ------
    ValueError (:class:`~odyssey_sim.errors.InputError`)
        As :func:`lqr`, or a continuous-time ``sys``.
    """
    (A, B, Q, R, N_), dt = _unpack(args + (() if N is None else (N,)), discrete=True)
    A, B, Q, R, N_ = _validate(A, B, Q, R, N_, "Phi")
    # control.dlqr's scipy path, called directly (its own re-validation costs ~0.4 ms, a
    # third of the design chain): the same solver and the same operations, so the same bits.
    try:
        S = scipy.linalg.solve_discrete_are(A, B, Q, R, s=N_)
        K = scipy.linalg.solve(B.T @ S @ B + R, B.T @ S @ A + N_.T)
    except Exception as exc:
        raise InputError(
            f"DLQR has no stabilising solution for these (Phi, Gamma, Q, R, N): {exc}"
        ) from exc
    Acl = A - B @ K
    poles = scipy.linalg.eigvals(Acl)
    # as in lqr: a mode on the unit circle that no input reaches stays there
    radius = float(np.max(np.abs(poles)))
    if radius >= 1.0 - _STABILITY_MARGIN:
        raise InputError(
            "DLQR has no stabilising solution for these (Phi, Gamma, Q, R, N): the closed loop "
            f"keeps a pole at |z| = {radius:.12g} (the model is not stabilisable)"
        )
    return LQRResult(K, S, poles, Acl, dt)


# ---- eq. 8: thrust-change penalty -------------------------------------------------------------
def thrust_change_weights(
    n: int, a: float, b: float, form: Literal["literal", "printed"] = "literal"
) -> tuple[FloatArray, float, FloatArray]:
    """``(R, q_delay, n_row)`` of the eq. 8 cost for n channels.

    ``R`` (n×n) is the input weight, ``q_delay`` the weight on the delay state and ``n_row``
    (n,) the delay state's row of the cross weight N (``-b`` at channel 1). See
    :func:`thrust_change_penalty` for the expansion.
    """
    if int(n) != n or n < 1:
        raise InputError(f"n (number of input channels) must be an integer >= 1, got {n!r}")
    n = int(n)
    a, b = float(a), float(b)
    if not np.isfinite(a) or a <= 0:
        raise InputError(f"a (thrust-level weight) must be a finite number > 0, got {a!r}")
    if not np.isfinite(b) or b < 0:
        raise InputError(f"b (thrust-change weight) must be a finite number >= 0, got {b!r}")
    if form not in ("literal", "printed"):
        raise InputError(f"form must be 'literal' or 'printed', got {form!r}")
    # differences (u_i - u_{i+1}), i = 1..n-1, and (x_{p+1} - u_1): each u_i counted per term
    diag = np.full(n, 2.0 * b)
    diag[-1] = b  # u_n: only in (u_{n-1} - u_n)^2 (n = 1: u_1 only in (x_{p+1} - u_1)^2)
    if form == "printed":
        diag[-1] += b  # printed: a + 2b at (n, n), no weight on the delay state
    R = a * np.eye(n) + np.diag(diag)
    if n > 1:
        off = -b * np.ones(n - 1)
        R += np.diag(off, 1) + np.diag(off, -1)
    if not np.all(np.isfinite(R)):
        raise InputError(f"a = {a!r}, b = {b!r} overflow the input weight R (too large)")
    n_row = np.zeros(n)
    n_row[0] = -b
    q_delay = b if form == "literal" else 0.0
    return R, q_delay, n_row


def thrust_change_penalty(
    Phi: ArrayLike,
    Gamma: ArrayLike,
    Q: ArrayLike,
    a: float,
    b: float,
    form: Literal["literal", "printed"] = "literal",
) -> AugmentedDesign:
    """Augment ``(Φ, Γ)`` with the delay state and build the eq. 8 weights, for any n ≥ 1.

    The delay state ``x_{p+1}[k+1] = u_n[k]`` holds the last channel of the previous cycle:

    .. math::

        Φ_a = \\begin{bmatrix} Φ & 0 \\\\ 0 & 0 \\end{bmatrix}, \\quad
        Γ_a = \\begin{bmatrix} Γ \\\\ e_n^T \\end{bmatrix} .

    Per-step cost (eq. 8, literally):

    .. math::

        J_k = x^T Q x + a \\sum_{i=1}^n u_i^2
              + b \\Big[\\sum_{i=1}^{n-1} (u_i - u_{i+1})^2 + (x_{p+1} - u_1)^2\\Big] .

    Expanding: ``u_1`` appears in ``(u_1-u_2)²`` and ``(x_{p+1}-u_1)²`` (coefficient 2b), each
    middle ``u_i`` in two differences (2b), ``u_n`` only in ``(u_{n-1}-u_n)²`` (b); every
    product ``u_i u_{i+1}`` has coefficient -2b; ``x_{p+1}²`` has b; ``x_{p+1} u_1`` has -2b.
    Hence, with ``x_a = [x; x_{p+1}]``, ``J_k = x_aᵀ Q_a x_a + uᵀ R u + 2 x_aᵀ N u`` where

    * ``R = a I + b T``, ``T`` tridiagonal with -1 off the diagonal and ``2, ..., 2, 1`` on it
      (n = 1: ``R = a + b``, the only term being ``(x_{p+1} - u_1)²``);
    * ``Q_a = blkdiag(Q, b)``;
    * ``N`` zero except ``N[p, 0] = -b`` (delay-state row, channel 1).

    ``form="literal"`` (the default) returns exactly these. ``form="printed"`` returns the
    paper's printed matrices: ``a + 2b`` at ``R[n, n]`` and no weight on the delay state. Since
    ``x_{p+1}[k+1] = u_n[k]``, ``Σ_k b x_{p+1}[k]² = b x_{p+1}[0]² + Σ_k b u_n[k]²``: over an
    infinite horizon the literal cost equals the printed one plus the constant
    ``b x_{p+1}(0)²``, so both give the same optimal gain (and Riccati solutions differing by
    ``b`` in the delay-state corner). The printed per-step cost is not a sum of squares (its
    joint weight ``[[Q_a, N], [Nᵀ, R]]`` is indefinite for b > 0); only its infinite sum is
    meaningful.

    Parameters
    ----------
    Phi, Gamma : (p, p) and (p, n) discrete plant, e.g. from
        :func:`odyssey_sim.linear.discretize.split_zoh`.
    Q : (p, p) state weight. a : > 0, weight on each thrust level (1/N²). b : ≥ 0, weight on
    thrust changes (1/N²).
    form : "literal" (default) or "printed".
    """
    Phi_ = finite_matrix(Phi, "Phi")
    p = Phi_.shape[0]
    if Phi_.shape != (p, p) or p == 0:
        raise InputError(f"Phi must be square and non-empty, got shape {Phi_.shape}")
    G = finite_matrix(Gamma, "Gamma")
    if G.shape[0] != p:
        raise InputError(f"Gamma must have {p} rows (the size of Phi), got shape {G.shape}")
    n = G.shape[1]
    Q_ = _symmetric(finite_matrix(Q, "Q"), "Q", p)
    R, q_delay, n_row = thrust_change_weights(n, a, b, form)
    Phi_a = np.zeros((p + 1, p + 1))
    Phi_a[:p, :p] = Phi_
    Gam_a = np.vstack([G, np.eye(n)[-1]])
    Q_a = np.zeros((p + 1, p + 1))
    Q_a[:p, :p] = Q_
    Q_a[p, p] = q_delay
    N = np.zeros((p + 1, n))
    N[p] = n_row
    return AugmentedDesign(Phi_a, Gam_a, Q_a, R, N, form)


def stage_cost(x: ArrayLike, u: ArrayLike, Q: ArrayLike, R: ArrayLike, N: ArrayLike) -> float:
    """``xᵀ Q x + uᵀ R u + 2 xᵀ N u`` for one step."""
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    return float(x @ np.asarray(Q) @ x + u @ np.asarray(R) @ u + 2.0 * x @ np.asarray(N) @ u)
