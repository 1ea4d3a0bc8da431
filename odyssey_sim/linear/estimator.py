"""Multi-rate Kalman filter: every sensor sample at its own instant, exact sub-step prediction.

Plant model (continuous time, paper units)
------------------------------------------
.. math::

    \\dot x = A x + \\sum_c b_c(α_c(t)) f_c + B_d d + B_n n(t), \\qquad
    b_c(α) = B_{c,c} \\cos α + B_{s,c} \\sin α ,

* ``x`` (p): the held DOFs' ``[q; q̇]`` (the paper state ``[X, Z, θ, Ẋ, Ż, θ̇]``);
* ``f_c`` (N): the force delivered by input channel ``c`` (an azimuth unit's total thrust, a
  fixed thruster, one axis of an ideal wrench) along its direction ``α_c(t)``. With the
  thrusters' first-order lag ``τ_c > 0`` it is a state, ``ḟ_c = (u_c - f_c)/τ_c``, ``u_c`` the
  commanded level; with ``τ_c = 0`` it is ``u_c`` itself. A unit's direction turns at its
  rate ``ω_c`` (rad/s) within a sub-step: ``α_c(t) = α_c(t_0) + ω_c (t - t_0)``;
* ``d`` (r, N): a body force held between controller commands (the disturbance of the noise
  study; :meth:`MultiRateKalmanFilter.reset_disturbance` draws it afresh, mean 0, covariance
  ``σ_d² I``, at every command);
* ``n(t)``: white model-error noise of intensity ``W_n`` (N² s, e.g. a pitch moment standing
  for drag and damping the linear model lacks) through ``B_n``.

The filter state is ``s = [x; f (lagged channels); d; c]``, ``c`` (2) a clone of ``(X, Z)``
at the last USBL trigger (stochastic cloning: the fix delivered ``latency`` later measures
``c`` exactly; the clone is constant between triggers).

Exact sub-step discretisation
-----------------------------
Between two events ``t_0 → t_0 + w`` the levels ``u_c`` are held. Writing a lagged channel's
force as the vector ``ζ = f [\\cos α, \\sin α]^T`` and its held input as
``η = u [\\cos α, \\sin α]^T`` (both turning with ``Ω = [[0, -ω], [ω, 0]]``),

.. math::

    \\dot x = A x + [B_c\\;B_s] ζ + B_d d, \\quad
    \\dot ζ = (Ω - I/τ) ζ + η/τ, \\quad \\dot η = Ω η, \\quad \\dot d = 0

is time invariant, so one block exponential ``E = expm(M w)`` maps it exactly (as
:func:`odyssey_sim.linear.lag.lagged_rotating_zoh`); ``ζ(t_0) = f d_0``, ``η = u d_0`` with
``d_0 = [\\cos α_0, \\sin α_0]``, and ``f(t_0 + w) = d_1^T ζ`` (``ζ`` stays along the turning
direction). A channel without lag contributes ``η`` alone. ``E`` depends on ``w`` and the
rates only, so it is cached; the start angles enter through ``d_0``, ``d_1``. The process
noise of the sub-step, ``Q = ∫_0^w e^{A s} B_n W_n B_n^T e^{A^T s} ds`` on the ``x`` block,
is Van Loan's (``expm([[-A, B_n W_n B_n^T], [0, A^T]] w)``; ``f``, ``d`` and ``c`` take no
white noise). ``F``, ``G`` are the maps ``s ↦ F s + G u`` over the sub-step.

Measurement update: the channels delivered at an event (``y = H s + v``, ``H`` picking the
paper-state rows of :data:`CHANNEL_ROWS`, the USBL fix picking ``c``, ``R = diag(σ²)``), Joseph
form; then, at a USBL trigger, ``c := (X, Z)`` (``s ← T s``, ``P ← T P Tᵀ``).

Units: s, m, rad, N; covariances in those units squared.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from odyssey_sim.errors import InputError

FloatArray = NDArray[np.float64]

#: Paper-state rows measured by each channel (as odyssey_sim.closed_loop.sensors).
CHANNEL_ROWS: dict[str, tuple[int, ...]] = {
    "depth": (1,),
    "attitude": (2,),
    "gyro": (5,),
    "dvl": (3, 4),
    "usbl": (0, 1),
}
CHANNEL_ORDER: tuple[str, ...] = tuple(CHANNEL_ROWS)
#: Most cached sub-step exponentials (distinct (width, rates) pairs) kept at once.
CACHE_SIZE = 256


@dataclass(frozen=True)
class InputChannel:
    """One commanded force channel: direction columns ``Bc``, ``Bs`` (p,) of
    ``b(α) = Bc cos α + Bs sin α`` (state derivative per N) and its lag ``tau`` (s, 0: none)."""

    Bc: FloatArray
    Bs: FloatArray
    tau: float = 0.0


@dataclass(frozen=True)
class PlantModel:
    """The filter's continuous model (module docstring): ``A`` (p×p), the input ``channels``,
    the held-disturbance columns ``Bd`` (p×r), the white model-error columns ``Bn`` (p×m) with
    intensity ``Wn`` (m×m, N² s)."""

    A: FloatArray
    channels: tuple[InputChannel, ...]
    Bd: FloatArray
    Bn: FloatArray
    Wn: FloatArray
    lagged: tuple[int, ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "lagged", tuple(i for i, c in enumerate(self.channels) if c.tau > 0.0)
        )

    @property
    def p(self) -> int:
        return self.A.shape[0]

    @property
    def r(self) -> int:
        return self.Bd.shape[1]

    @property
    def q(self) -> int:
        """Size of the filter state ``[x; f; d; c]``."""
        return self.p + len(self.lagged) + self.r + 2

    @property
    def d_slice(self) -> slice:
        start = self.p + len(self.lagged)
        return slice(start, start + self.r)

    @property
    def clone_index(self) -> int:
        return self.q - 2


class SubstepMaps:
    """``(F, G)`` and ``Q`` of the sub-steps of a :class:`PlantModel` (module docstring)."""

    def __init__(self, model: PlantModel) -> None:
        self.model = model
        self._exp: dict[tuple, FloatArray] = {}
        self._q: dict[float, FloatArray] = {}
        self._last: tuple | None = None
        p, r = model.p, model.r
        blocks = [4 if c.tau > 0.0 else 2 for c in model.channels]
        self._offsets = np.concatenate(([p], p + np.cumsum(blocks)))[:-1].astype(int)
        self._size = p + int(sum(blocks)) + r

    def _expm(self, w: float, rates: tuple[float, ...]) -> FloatArray:
        key = (w, rates)
        E = self._exp.get(key)
        if E is not None:
            return E
        m, p = self.model, self.model.p
        M = np.zeros((self._size, self._size))
        M[:p, :p] = m.A
        for ch, o, om in zip(m.channels, self._offsets, rates, strict=True):
            rot = np.array([[0.0, -om], [om, 0.0]])
            if ch.tau > 0.0:
                M[:p, o] = ch.Bc
                M[:p, o + 1] = ch.Bs
                M[o : o + 2, o : o + 2] = rot - np.eye(2) / ch.tau
                M[o : o + 2, o + 2 : o + 4] = np.eye(2) / ch.tau
                M[o + 2 : o + 4, o + 2 : o + 4] = rot
            else:
                M[:p, o] = ch.Bc
                M[:p, o + 1] = ch.Bs
                M[o : o + 2, o : o + 2] = rot
        M[:p, self._size - m.r :] = m.Bd
        E = expm(M * w)
        if len(self._exp) >= CACHE_SIZE:
            self._exp.clear()
        self._exp[key] = E
        return E

    def transition(
        self, w: float, alphas: Sequence[float], rates: Sequence[float]
    ) -> tuple[FloatArray, FloatArray]:
        """``(F, G)`` over a sub-step of ``w`` s from the channels' angles ``alphas`` (rad) at
        its start, turning at ``rates`` (rad/s)."""
        m = self.model
        p, q = m.p, m.q
        rates_ = tuple(float(v) for v in rates)
        key = (float(w), rates_, tuple(float(a) for a in alphas))
        if self._last is not None and self._last[0] == key:
            return self._last[1]  # e.g. fixed directions: the same maps every sub-step
        E = self._expm(float(w), rates_)
        F = np.eye(q)
        G = np.zeros((q, len(m.channels)))
        F[:p, :p] = E[:p, :p]
        ds = m.d_slice
        F[:p, ds] = E[:p, self._size - m.r :]
        lag_row = {c: p + i for i, c in enumerate(m.lagged)}
        for c, (ch, o) in enumerate(zip(m.channels, self._offsets, strict=True)):
            a0 = float(alphas[c])
            a1 = a0 + float(rates[c]) * w
            d0 = np.array([math.cos(a0), math.sin(a0)])
            d1 = np.array([math.cos(a1), math.sin(a1)])
            if ch.tau > 0.0:
                i = lag_row[c]
                F[:p, i] = E[:p, o : o + 2] @ d0
                F[i, i] = d1 @ E[o : o + 2, o : o + 2] @ d0
                G[:p, c] = E[:p, o + 2 : o + 4] @ d0
                G[i, c] = d1 @ E[o : o + 2, o + 2 : o + 4] @ d0
            else:
                G[:p, c] = E[:p, o : o + 2] @ d0
        self._last = (key, (F, G))
        return F, G

    def noise(self, w: float) -> FloatArray:
        """``Q`` (q×q) of a sub-step of ``w`` s (Van Loan, on the ``x`` block)."""
        w = float(w)
        Q = self._q.get(w)
        if Q is not None:
            return Q
        m, p = self.model, self.model.p
        Wc = m.Bn @ m.Wn @ m.Bn.T
        V = np.zeros((2 * p, 2 * p))
        V[:p, :p] = -m.A
        V[:p, p:] = Wc
        V[p:, p:] = m.A.T
        E = expm(V * w)
        Qx = E[p:, p:].T @ E[:p, p:]
        Q = np.zeros((m.q, m.q))
        Q[:p, :p] = 0.5 * (Qx + Qx.T)
        if len(self._q) >= CACHE_SIZE:
            self._q.clear()
        self._q[w] = Q
        return Q


def measurement_matrix(
    model: PlantModel, channels: Sequence[str], std: Mapping[str, float]
) -> tuple[FloatArray, FloatArray]:
    """``(H, R)`` of a set of channels on ``s`` (the USBL on the clone ``c``)."""
    q, ci = model.q, model.clone_index
    rows, var = [], []
    for name in channels:
        for j, r in enumerate(CHANNEL_ROWS[name]):
            h = np.zeros(q)
            h[ci + j if name == "usbl" else r] = 1.0
            rows.append(h)
            var.append(float(std[name]) ** 2)
    return np.array(rows).reshape(-1, q), np.diag(var)


def clone_map(model: PlantModel) -> FloatArray:
    """``T``: ``s ↦ s`` with ``c := (X, Z)`` (the clone at a USBL trigger)."""
    ci = model.clone_index
    T = np.eye(model.q)
    T[ci:, ci:] = 0.0
    T[ci, 0] = T[ci + 1, 1] = 1.0
    return T


class MultiRateKalmanFilter:
    """The filter of the module docstring.

    Parameters
    ----------
    model : the :class:`PlantModel`. std : 1-sigma noise of each channel (paper units).
    disturbance_std : ``σ_d`` (N) of the held body force. s0, P0 : initial mean (q,) and
        covariance (q×q) of ``s`` (the clone is set from ``s0``'s position).
    """

    def __init__(
        self,
        model: PlantModel,
        std: Mapping[str, float],
        disturbance_std: float,
        s0: ArrayLike,
        P0: ArrayLike,
    ) -> None:
        if not disturbance_std >= 0:
            raise InputError("disturbance_std must be >= 0 N", "disturbance_std")
        self.model = model
        self.std = dict(std)
        self.disturbance_std = float(disturbance_std)
        self.T = clone_map(model)
        q = model.q
        self.s = self.T @ np.asarray(s0, dtype=float).reshape(q)
        self.P = self.T @ np.asarray(P0, dtype=float).reshape(q, q) @ self.T.T
        self.innovation: dict[str, np.ndarray] = {}
        self._H: dict[tuple[str, ...], tuple[FloatArray, FloatArray]] = {}

    @property
    def state(self) -> FloatArray:
        """The paper-state estimate (6,)."""
        return self.s[:6].copy()

    @property
    def state_std(self) -> FloatArray:
        """Standard deviation of the paper-state estimate (6,), from the diagonal of ``P``."""
        return np.sqrt(np.maximum(np.diag(self.P)[:6], 0.0))

    def predict(self, F: ArrayLike, G: ArrayLike, Q: ArrayLike, u: ArrayLike) -> None:
        """``s ← F s + G u``, ``P ← F P Fᵀ + Q`` (one sub-step, :class:`SubstepMaps`)."""
        self.s = F @ self.s + G @ np.asarray(u, dtype=float)
        self.P = F @ self.P @ F.T + Q

    def gain(self, channels: tuple[str, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(K, H, R)`` of an update with ``channels`` now, and ``P`` updated (Joseph form)."""
        if channels not in self._H:
            self._H[channels] = measurement_matrix(self.model, channels, self.std)
        H, R = self._H[channels]
        S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T  # P Hᵀ S⁻¹ (S, P symmetric)
        IKH = np.eye(self.model.q) - K @ H
        self.P = IKH @ self.P @ IKH.T + K @ R @ K.T
        return K, H, R

    def update(self, values: Mapping[str, ArrayLike]) -> None:
        """Measurement update with the delivered ``values`` (channel -> array)."""
        channels = tuple(n for n in CHANNEL_ORDER if n in values)
        self.innovation = {}
        if not channels:
            return
        y = np.concatenate([np.atleast_1d(np.asarray(values[n], float)) for n in channels])
        prior = self.s
        K, H, _ = self.gain(channels)
        nu = y - H @ prior
        self.s = prior + K @ nu
        i = 0
        for n in channels:
            k = len(CHANNEL_ROWS[n])
            self.innovation[n] = nu[i : i + k]
            i += k

    def clone(self) -> None:
        """The USBL was triggered now: ``c := (X, Z)``."""
        self.s = self.T @ self.s
        self.P = self.T @ self.P @ self.T.T

    def reset_disturbance(self) -> None:
        """A new held disturbance starts now: ``d ~ N(0, σ_d² I)``, independent of the rest."""
        ds = self.model.d_slice
        self.s[ds] = 0.0
        self.P[ds, :] = 0.0
        self.P[:, ds] = 0.0
        self.P[ds, ds] = self.disturbance_std**2 * np.eye(self.model.r)
