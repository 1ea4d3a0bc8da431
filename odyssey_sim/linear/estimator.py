"""Discrete Kalman filter on the controller's own design model, with multi-rate measurements.

The filter runs at the controller's sample instants ``t_k`` (period ``h``: the cycle ``Δt`` of
a lifted split-ZOH design, the control period of a continuous one) on

.. math::

    s[k+1] = F s[k] + G u[k] + G_w w[k], \\qquad s = [z; c], \\qquad
    F = \\begin{bmatrix} Φ & 0 \\\\ 0 & I \\end{bmatrix},

where ``z`` is the design model's state (the paper state ``x``, plus the thrust-lag state of a
lag-aware design, :mod:`odyssey_sim.linear.lag`), ``(Φ, G)`` the *same* cycle map the controller
is designed on (so split-ZOH + this filter is an LQG design), and ``c`` (2) a *clone* of the
position ``(X, Z)`` at the last USBL trigger (stochastic cloning: a delayed fix measures the
clone, exactly). ``w`` is the white body force (N, body ``x`` and ``z`` at the CG) held per
control sample, of standard deviation ``σ_w``; ``G_w`` its exact hold map over the cycle
(one column pair per held value). Process noise ``Q_d = σ_w² G_w G_wᵀ``.

Per instant: predict; update with the channels that delivered a sample
(:class:`~odyssey_sim.closed_loop.sensors.Reading`: ``y = H s + v``, ``H`` picking the paper-state
rows of :data:`~odyssey_sim.closed_loop.sensors.CHANNEL_STATES`, the USBL fix picking ``c``,
``R = diag(σ²)``), in Joseph form; then, if the USBL was triggered now, clone
``c := (X, Z)`` of the posterior (``s ← T s``, ``P ← T P Tᵀ``). The measurement set varies
from instant to instant (multi-rate); :func:`steady_state_gain` gives the stationary gain of
a measurement set that is the same every instant (python-control's :func:`control.dlqe`).

Covariances in SI units squared; the innovation is ``y - H s⁻`` per channel.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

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


@dataclass(frozen=True)
class FilterModel:
    """The discrete model the filter runs on (see the module docstring).

    ``Phi`` (q×q) and ``Gamma`` (q×m): the controller's cycle map of its design state ``z``
    (the first six rows are the paper state); ``Gw`` (q×r): the disturbance hold map;
    ``period`` (s) between instants; ``Qm`` (q×q): extra process noise the filter assumes for
    what its model leaves out (zero: none), added to ``σ_w² G_w G_wᵀ``.
    """

    Phi: FloatArray
    Gamma: FloatArray
    Gw: FloatArray
    period: float
    Qm: FloatArray | None = None

    @property
    def q(self) -> int:
        return self.Phi.shape[0]


def filter_matrices(
    model: FilterModel, disturbance_std: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(F, G, Q_d)`` of the clone-augmented filter state ``s = [z; c]``."""
    q = model.q
    F = np.eye(q + 2)
    F[:q, :q] = model.Phi
    G = np.vstack([model.Gamma, np.zeros((2, model.Gamma.shape[1]))])
    Gw = np.vstack([model.Gw, np.zeros((2, model.Gw.shape[1]))])
    Qd = float(disturbance_std) ** 2 * Gw @ Gw.T
    if model.Qm is not None:
        Qd[:q, :q] += model.Qm
    return F, G, Qd


def measurement_matrix(
    q: int, channels: tuple[str, ...], std: Mapping[str, float]
) -> tuple[FloatArray, FloatArray]:
    """``(H, R)`` of a set of channels on ``s = [z; c]`` (USBL on the clone ``c``)."""
    rows, var = [], []
    for name in channels:
        for j, r in enumerate(CHANNEL_ROWS[name]):
            h = np.zeros(q + 2)
            h[q + j if name == "usbl" else r] = 1.0
            rows.append(h)
            var.append(float(std[name]) ** 2)
    return np.array(rows).reshape(-1, q + 2), np.diag(var)


def clone_map(q: int) -> FloatArray:
    """``T``: ``[z; c] ↦ [z; (X, Z) of z]`` (the clone at a USBL trigger)."""
    T = np.eye(q + 2)
    T[q:, q:] = 0.0
    T[q, 0] = T[q + 1, 1] = 1.0
    return T


def steady_state_gain(
    model: FilterModel,
    disturbance_std: float,
    std: Mapping[str, float],
    channels: tuple[str, ...] = CHANNEL_ORDER,
    usbl_every_instant: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Stationary ``(L, P⁻)`` when every channel in ``channels`` delivers at every instant
    (and, with ``usbl_every_instant``, the USBL is triggered every instant, so the clone is
    ``c[k+1] = (X, Z)[k]``: a time-invariant model). By :func:`control.dlqe` on
    ``F' = T F``-ordered dynamics: the clone after the update equals the state's position, so
    the prior dynamics are ``s[k+1] = F T s[k] + ...``.
    """
    F, _, Qd = filter_matrices(model, disturbance_std)
    q = model.q
    H, R = measurement_matrix(q, channels, std)
    if usbl_every_instant:
        # c[k+1] = (X, Z)[k]: the clone operation folded into the transition
        F = F @ clone_map(q)
    n = F.shape[0]
    # dlqe(A, G, C, QN, RN) with G = I and QN = Q_d (+ a tiny floor: Q_d is rank deficient
    # on the clone, which the Riccati solver accepts, but a zero row of QN with a zero row of
    # A can make it singular)
    QN = Qd + 1e-18 * np.eye(n)
    import control  # on use only: importing it costs ~1.2 s

    L, P, _ = control.dlqe(F, np.eye(n), H, QN, R)
    return np.asarray(L, dtype=float), np.asarray(P, dtype=float)


class KalmanFilter:
    """The time-varying filter of the module docstring.

    Parameters
    ----------
    model : the design model. disturbance_std : ``σ_w`` (N) of the held body force the filter
        assumes. std : 1-sigma noise of each channel (paper units).
    s0 : initial mean of ``z`` (q,), P0 : its covariance (q×q); the clone starts at the
        position of ``s0`` with the same covariance.
    """

    def __init__(
        self,
        model: FilterModel,
        disturbance_std: float,
        std: Mapping[str, float],
        s0: ArrayLike,
        P0: ArrayLike,
    ) -> None:
        if disturbance_std < 0:
            raise InputError("disturbance_std must be >= 0 N", "disturbance_std")
        self.model = model
        self.std = dict(std)
        self.F, self.G, self.Qd = filter_matrices(model, disturbance_std)
        q = model.q
        self.T = clone_map(q)
        z0 = np.asarray(s0, dtype=float).reshape(q)
        P0_ = np.asarray(P0, dtype=float).reshape(q, q)
        s = np.concatenate((z0, np.zeros(2)))
        P = np.zeros((q + 2, q + 2))
        P[:q, :q] = P0_
        self.s = self.T @ s
        self.P = self.T @ P @ self.T.T
        self.innovation: dict[str, np.ndarray] = {}

    @property
    def state(self) -> FloatArray:
        """The paper-state estimate (6,)."""
        return self.s[:6].copy()

    @property
    def state_std(self) -> FloatArray:
        """Standard deviation of the paper-state estimate (6,), from the diagonal of ``P``."""
        return np.sqrt(np.maximum(np.diag(self.P)[:6], 0.0))

    def predict(self, u: ArrayLike) -> None:
        """``s ← F s + G u``, ``P ← F P Fᵀ + Q_d``."""
        u_ = np.asarray(u, dtype=float).reshape(self.G.shape[1])
        self.s = self.F @ self.s + self.G @ u_
        self.P = self.F @ self.P @ self.F.T + self.Qd

    def update(self, values: Mapping[str, ArrayLike], clone: bool) -> None:
        """Measurement update with the delivered ``values`` (channel -> array), then the clone
        if the USBL was triggered now."""
        channels = tuple(n for n in CHANNEL_ORDER if n in values)
        self.innovation = {}
        if channels:
            H, R = measurement_matrix(self.model.q, channels, self.std)
            y = np.concatenate([np.atleast_1d(np.asarray(values[n], float)) for n in channels])
            nu = y - H @ self.s
            S = H @ self.P @ H.T + R
            K = np.linalg.solve(S.T, H @ self.P.T).T  # P Hᵀ S⁻¹ (S, P symmetric)
            self.s = self.s + K @ nu
            IKH = np.eye(len(self.s)) - K @ H
            self.P = IKH @ self.P @ IKH.T + K @ R @ K.T  # Joseph form
            i = 0
            for n in channels:
                k = len(CHANNEL_ROWS[n])
                self.innovation[n] = nu[i : i + k]
                i += k
        if clone:
            self.s = self.T @ self.s
            self.P = self.T @ self.P @ self.T.T
