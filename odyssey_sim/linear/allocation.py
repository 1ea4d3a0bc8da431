"""Quasi-static thrust allocation: a body wrench ``τ`` on the held DOFs -> unit angles and thrusts.

Extended thrust (Fossen 2021 §11.2.3)
-------------------------------------
Unit ``j`` at angle ``α_j`` with total thrust ``f_j`` (N, signed, reversible propellers) gives
the generalized force ``f_j (t^c_j cos α_j + t^s_j sin α_j)``; with the *extended* variables
``f^c_j = f_j cos α_j``, ``f^s_j = f_j sin α_j`` and the fixed thrusters' levels ``f_f`` the
map is linear, ``τ = T_e z``, ``z = [f^c_1, f^s_1, ..., f^c_k, f^s_k, f_{f_1}, ...]``
(``T_e`` is d × (2k + m_f)). :func:`pseudo_inverse` returns the least-norm ``z = T_e^+ τ`` and
so each unit's ``f_j = |(f^c_j, f^s_j)|``, ``α_j = atan2(f^s_j, f^c_j)``: no limit is seen.

Constrained (Johansen, Fossen & Berge 2004, linearised about the current angles)
--------------------------------------------------------------------------------
Every control step ``dt``, about the current angles ``α⁰`` and thrusts ``f⁰``, with variables
``y = [f_1..f_k, Δα_1..Δα_k, f_{f_1}..]``::

    τ(α⁰ + Δα, f) ≈ Σ_j f_j t_j(α⁰_j) + f⁰_j t'_j(α⁰_j) Δα_j + Σ_f t_f f_f   =  L y

    minimise   ||S^{1/2} (L y - τ)||² + w_f Σ_i (f_i / f_max,i)² + w_a Σ_j (Δα_j - δ_j)²
    subject to -f_ast,j <= f_j <= f_max,j,  -f_ast,f <= f_f <= f_max,f,
               -ω_j dt <= Δα_j <= ω_j dt           (azimuth rate limit ω_j)
               α⁰_j + Δα_j outside every forbidden sector of unit j

``f_max`` is the ahead and ``f_ast`` the astern limit (the same for a symmetric thruster); the
thrust weight and the QP's normalisation use the larger of the two, ``max(f_max, f_ast)``.
The wrench error is a weighted slack (``S = s I``, large), so an unreachable ``τ`` gives the
best reachable one instead of an infeasible problem. ``δ_j`` is the turn towards the
pseudo-inverse direction (of ``α*`` and ``α* + π``, with the thrust's sign flipped, the one
reached first without crossing a forbidden sector): without it a unit at zero thrust has
``f⁰ t' = 0`` and would never turn (the singularity that Johansen et al. avoid with a
manipulability term). A forbidden sector ``[lo, hi]`` (rad, mod 2π) ahead of the current angle
is a bound on ``Δα``: at most the distance to ``lo`` going positive, to ``hi`` going negative.
Every constraint is a bound, so the problem is a bounded least-squares QP
(``H = Mᵀ M``, ``g = -Mᵀ v``, ``lb <= y <= ub``), solved by one of :data:`SOLVERS`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from odyssey_sim.errors import InputError

FloatArray = NDArray[np.float64]

#: QP back-ends: ``daqp`` (dual active set, the default: see ``benchmarks/bench_allocation.py``),
#: ``osqp`` (operator splitting) and ``scipy`` (:func:`scipy.optimize.lsq_linear`, BVLS).
SOLVERS = ("daqp", "osqp", "scipy")
TWO_PI = 2.0 * math.pi
#: Trust region of the linearised QP (rad per allocation step): the first-order model of a
#: unit's force direction, ``t(α⁰ + Δα) ≈ t(α⁰) + t'(α⁰) Δα``, errs by
#: ``|e^{iΔα} - 1 - iΔα| ≈ Δα²/2``, i.e. by ``Δα/2`` relative to the predicted change: 5 % at
#: 0.1 rad, 63 % at 1.26 rad (a 5x drive at 50 Hz). docs/findings.md gives the closed-loop sweep
#: that shows results do not change below it and degrade above.
TRUST_REGION_RAD = 0.1
#: Fraction of a unit's limit below which its least-norm force sets no turn target.
TURN_DEADBAND = 0.01


@dataclass(frozen=True)
class AllocationProblem:
    """The actuators as the allocation sees them.

    ``unit_cols[j]`` (d, 2): ``[t^c_j, t^s_j]``; ``fixed_cols`` (d, m_f); limits (N): the
    ahead ones ``unit_limits``, ``fixed_limits`` (the bound of a positive thrust) and the astern
    ones ``unit_astern_limits``, ``fixed_astern_limits`` (of a negative thrust, as positive
    numbers; ``None`` = the ahead ones); ``rate_limits`` (rad/s); ``sectors[j]`` the forbidden
    ``(lo, hi)`` angle sectors of unit j.
    """

    unit_cols: tuple[FloatArray, ...]
    fixed_cols: FloatArray
    unit_limits: FloatArray
    fixed_limits: FloatArray
    rate_limits: FloatArray
    sectors: tuple[tuple[tuple[float, float], ...], ...]
    #: Per unit, how far (rad) the delivered angle may run past the commanded one (the drive's
    #: servo lag); each forbidden sector is widened by it on both sides.
    sector_margins: FloatArray | None = None
    unit_astern_limits: FloatArray | None = None
    fixed_astern_limits: FloatArray | None = None

    @property
    def unit_astern(self) -> FloatArray:
        """Each unit's astern limit (N, >= 0): ``-unit_astern[j] <= f_j``."""
        return self.unit_limits if self.unit_astern_limits is None else self.unit_astern_limits

    @property
    def fixed_astern(self) -> FloatArray:
        """Each fixed thruster's astern limit (N, >= 0): ``-fixed_astern[i] <= f_f,i``."""
        return self.fixed_limits if self.fixed_astern_limits is None else self.fixed_astern_limits

    @property
    def unit_scale(self) -> FloatArray:
        """Each unit's larger limit (N), ``max(ahead, astern)``: its thrust's normalisation."""
        if self.unit_astern_limits is None:
            return self.unit_limits
        return np.maximum(self.unit_limits, self.unit_astern_limits)

    @property
    def fixed_scale(self) -> FloatArray:
        """Each fixed thruster's larger limit (N), ``max(ahead, astern)``."""
        if self.fixed_astern_limits is None:
            return self.fixed_limits
        return np.maximum(self.fixed_limits, self.fixed_astern_limits)

    def clip(self, levels: FloatArray) -> FloatArray:
        """``levels`` (units', then fixed thrusters', N) clipped to ``[-astern, ahead]``."""
        low = np.concatenate([self.unit_astern, self.fixed_astern])
        high = np.concatenate([self.unit_limits, self.fixed_limits])
        return np.clip(levels, -low, high)

    def widened_sectors(self, j: int) -> tuple[tuple[float, float], ...]:
        """Unit ``j``'s forbidden sectors, each widened by its :attr:`sector_margins` entry."""
        m = 0.0 if self.sector_margins is None else float(self.sector_margins[j])
        return tuple((lo - m, hi + m) for lo, hi in self.sectors[j])

    @property
    def extended(self) -> FloatArray:
        """``T_e`` (d × (2k + m_f))."""
        return np.hstack([*self.unit_cols, self.fixed_cols])

    @property
    def k(self) -> int:
        return len(self.unit_cols)


def pseudo_inverse(problem: AllocationProblem, tau: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(f, α*)``: each unit's thrust magnitude and angle, then the fixed levels, of
    ``z = T_e^+ τ`` (least-norm; no limits: :meth:`AllocationProblem.clip` bounds the
    levels). Returns ``(levels (k + m_f,), angles (k,))``."""
    z = np.linalg.pinv(problem.extended) @ np.asarray(tau, dtype=float)
    k = problem.k
    fc, fs = z[0 : 2 * k : 2], z[1 : 2 * k : 2]
    return np.concatenate([np.hypot(fc, fs), z[2 * k :]]), np.arctan2(fs, fc)


def in_sector(angle: float, sector: tuple[float, float]) -> bool:
    """Whether ``angle`` (rad) lies in ``[lo, hi]`` taken mod 2π."""
    lo, hi = sector
    return (angle - lo) % TWO_PI <= (hi - lo) % TWO_PI


def sector_bounds(
    angle: float, sectors: Sequence[tuple[float, float]], reach: float
) -> tuple[float, float]:
    """``(low, high)`` bounds of ``Δα`` within ``±reach`` that keep ``angle + Δα`` out of every
    sector (the sector edges ahead of and behind the current angle)."""
    low, high = -reach, reach
    for lo, hi in sectors:
        if in_sector(angle, (lo, hi)):
            # inside (it should not be): allow only the way out through the nearer edge
            to_hi, to_lo = (hi - angle) % TWO_PI, (angle - lo) % TWO_PI
            if to_hi <= to_lo:
                low = max(low, 0.0)
            else:
                high = min(high, 0.0)
            continue
        high = min(high, (lo - angle) % TWO_PI)
        low = max(low, -((angle - hi) % TWO_PI))
    return low, high


def _turn(
    current: float, target: float, sectors: Sequence[tuple[float, float]]
) -> tuple[float, float]:
    """``(δ, sign)``: the smallest unblocked turn from ``current`` to ``target`` or to
    ``target + π`` (thrust sign -1)."""
    best = (0.0, 1.0, math.inf)
    for offset, sign in ((0.0, 1.0), (math.pi, -1.0)):
        d = (target + offset - current + math.pi) % TWO_PI - math.pi
        for delta in (d, d - TWO_PI if d > 0 else d + TWO_PI):
            lo, hi = sector_bounds(current, sectors, abs(delta) + 1e-12)
            if lo - 1e-12 <= delta <= hi + 1e-12 and abs(delta) < best[2]:
                best = (delta, sign, abs(delta))
    return best[0], best[1]


@dataclass(frozen=True)
class QPWeights:
    """``S`` (wrench slack, per unit of ``(τ / τ_scale)²``), ``w_f`` (per unit of
    ``(f / f_max)²``, each thruster or unit relative to its own limit) and ``w_a`` (1/rad²) of
    the QP: every term is dimensionless, so the same weights hold on a 2 m lab model and on a
    6000 t ship. ``w_f = 0.1`` is ``1e-4`` of the slack weight (DP allocation's usual slack
    weight far above the thrust weight): the wrench is delivered to within 0.02 % of the reach
    (measured at demands of 7 % of it), and what is left to the thrust term is to resolve the
    null space (several units able to make the same wrench) by least relative thrust. Much
    weaker (``2.25e-3``, what the old absolute ``1e-3 / N²`` is on CSAD's 1.5 N units) and the
    null space is barely resolved: the twin's two assemblies then chatter through zero thrust
    (68 reversals in 30 s against 3, docs/findings.md §14); much stronger (``40``, the old
    weight on Odyssey IV's 200 N assembly) and 2-4 % of the wrench is not delivered.
    """

    slack: float = 1e3
    thrust: float = 0.1
    turn: float = 1.0


def thrust_weights(weight: float, limits: FloatArray) -> FloatArray:
    """``w_f / f_max²`` per variable (1/N²); a variable whose limit is 0 (a dead thruster,
    bounded to 0 anyway) gets ``w_f``."""
    lim = np.asarray(limits, dtype=float)
    out = np.full(lim.shape, float(weight))
    np.divide(weight, lim * lim, out=out, where=lim > 0.0)
    return out


def constrained(
    problem: AllocationProblem,
    tau: FloatArray,
    angles: FloatArray,
    thrusts: FloatArray,
    dt: float,
    *,
    weights: QPWeights = QPWeights(),
    solver: str = "daqp",
    tau_scale: FloatArray | None = None,
    trust_region: float = math.inf,
) -> tuple[FloatArray, FloatArray]:
    """One step of the constrained allocation: ``(levels (k + m_f,), Δα (k,))``.

    ``angles``, ``thrusts`` are the units' current angles (rad) and signed thrusts (N);
    ``tau_scale`` (d,) normalises the wrench error per DOF (default 1); ``trust_region``
    (rad) bounds every ``|Δα_j|`` besides the rate limit, so that the step stays where the
    linearisation about ``α⁰`` holds (:data:`TRUST_REGION_RAD`).
    """
    tau = np.asarray(tau, dtype=float)
    k = problem.k
    m_f = problem.fixed_cols.shape[1]
    d = tau.size
    scale = np.ones(d) if tau_scale is None else np.asarray(tau_scale, dtype=float)
    mags, targets = pseudo_inverse(problem, tau)
    unit_scale, fixed_scale = problem.unit_scale, problem.fixed_scale
    L = np.zeros((d, 2 * k + m_f))
    lb = np.empty(2 * k + m_f)
    ub = np.empty(2 * k + m_f)
    delta = np.zeros(k)
    for j, cols in enumerate(problem.unit_cols):
        a0 = float(angles[j])
        c, s = math.cos(a0), math.sin(a0)
        L[:, j] = cols[:, 0] * c + cols[:, 1] * s
        L[:, k + j] = float(thrusts[j]) * (-cols[:, 0] * s + cols[:, 1] * c)
        lb[j], ub[j] = -problem.unit_astern[j], problem.unit_limits[j]
        reach = min(float(problem.rate_limits[j]) * dt, trust_region)
        sectors = problem.widened_sectors(j)
        lb[k + j], ub[k + j] = sector_bounds(a0, sectors, reach)
        if mags[j] > TURN_DEADBAND * unit_scale[j]:
            # the direction of a vanishing force is noise: a unit asked for (almost) nothing
            # holds its angle instead of chasing it
            delta[j], _ = _turn(a0, float(targets[j]), sectors)
    L[:, 2 * k :] = problem.fixed_cols
    lb[2 * k :], ub[2 * k :] = -problem.fixed_astern, problem.fixed_limits
    s_half = math.sqrt(weights.slack) / scale
    rows_w = np.zeros((2 * k + m_f, 2 * k + m_f))
    w_diag = np.concatenate(
        [
            thrust_weights(weights.thrust, unit_scale),
            np.full(k, weights.turn),
            thrust_weights(weights.thrust, fixed_scale),
        ]
    )
    np.fill_diagonal(rows_w, np.sqrt(w_diag))
    target = np.concatenate([np.zeros(k), delta, np.zeros(m_f)]) * np.sqrt(w_diag)
    M = np.vstack([s_half[:, None] * L, rows_w])
    v = np.concatenate([s_half * tau, target])
    # solved in thrusts relative to their (larger) limits (y = D y_n): the same well-scaled QP
    # on a 1.5 N lab model and a 800 kN ship (the solvers' tolerances are absolute: in newtons,
    # osqp loses the solution at 1e3 x the limits and daqp at 1e5)
    unit_d = np.where(unit_scale > 0.0, unit_scale, 1.0)
    fixed_d = np.where(fixed_scale > 0.0, fixed_scale, 1.0)
    D = np.concatenate([unit_d, np.ones(k), fixed_d])
    y = D * solve_box_lsq(M * D, v, lb / D, ub / D, solver)
    return np.concatenate([y[:k], y[2 * k :]]), y[k : 2 * k]


def solve_box_lsq(
    M: FloatArray, v: FloatArray, lb: FloatArray, ub: FloatArray, solver: str = "daqp"
) -> FloatArray:
    """``argmin ||M y - v||²`` subject to ``lb <= y <= ub`` with the chosen QP back-end."""
    if solver == "scipy":
        import scipy.optimize  # heavy (~0.5 s), only for this back-end: --help stays light

        return scipy.optimize.lsq_linear(M, v, bounds=(lb, ub), method="bvls").x
    H = M.T @ M
    g = -(M.T @ v)
    if solver == "daqp":
        import daqp  # optional heavy import: only when this back-end is used

        n = H.shape[0]
        x, _, exitflag, _ = daqp.solve(
            np.ascontiguousarray(H),
            np.ascontiguousarray(g),
            np.zeros((0, n)),
            np.ascontiguousarray(ub),
            np.ascontiguousarray(lb),
            np.zeros(n, dtype=np.intc),
        )
        if exitflag < 1:
            raise InputError(f"daqp did not solve the allocation QP (exit flag {exitflag})")
        return np.asarray(x, dtype=float)
    if solver == "osqp":
        try:
            import osqp  # optional back-end: pip install "odyssey-sim[qp]"
        except ImportError:
            raise InputError(
                'solver osqp is not installed (pip install "odyssey-sim[qp]"); the default '
                "solver daqp is",
                "solver",
            ) from None
        import scipy.sparse as sp

        prob = osqp.OSQP()
        n = H.shape[0]
        prob.setup(
            sp.csc_matrix(np.triu(H)),
            g,
            sp.identity(n, format="csc"),
            lb,
            ub,
            verbose=False,
            eps_abs=1e-9,
            eps_rel=1e-9,
            polishing=False,
        )
        res = prob.solve()
        return np.asarray(res.x, dtype=float)
    raise InputError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}", "solver")
