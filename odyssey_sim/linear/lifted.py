"""The lifted (split-ZOH) cycle model of a vehicle with k azimuth units and fixed thrusters.

Every azimuth unit ``j`` follows a fixed cyclic azimuth trajectory ``α_j(t)`` (``t`` from the
sampling instant ``t_k``, one cycle ``Δt``), so the plant becomes linear time-varying,

.. math::

    \\dot x = A x + \\sum_j \\big(B^0_j + B^c_j \\cos α_j(t) + B^s_j \\sin α_j(t)\\big) u_j(t)
               + \\sum_f B_f u_f ,

with ``u_j`` the total thrust of unit ``j`` (N, signed, shared equally by its thrusters) and
``u_f`` the thrust of fixed thruster ``f`` (N). The columns come from the unit's geometry: a
unit thruster's direction ``d(α) = R(α) d_0`` turns with Rodrigues' ``R(α) = cos α I + sin α
[k]_× + (1 - cos α) k kᵀ`` about the unit axis ``k``, so its generalized force is *exactly*
``τ_0 + τ_c cos α + τ_s sin α`` (``τ_0`` is the part along the axis, zero for a thrust normal to
it); :func:`unit_columns` recovers the three from ``τ(0)``, ``τ(π/2)``, ``τ(π)``.

The cycle is split into ``n`` sub-intervals; unit ``j``'s level ``u_{j,i}`` is held over
sub-interval ``i`` (its own n channels, discretized exactly with the direction turning
inside the sub-interval, :func:`~odyssey_sim.linear.discretize.rotating_zoh_constant_rate` or
:func:`~odyssey_sim.linear.discretize.rotating_zoh`), and each fixed thruster's level is held
over the *whole cycle* (one channel each, :func:`~odyssey_sim.linear.discretize.zoh`): a fixed
thruster's direction never changes, so splitting it would only add an open-loop schedule inside
the cycle, not authority, and would add ``n - 1`` Riccati inputs per thruster. The lifted map
is ``x[k+1] = Φ x[k] + Γ u[k]`` with ``u = [u_{1,1..n}, ..., u_{k,1..n}, u_{f_1}, ...]``.

:func:`stacked_thrust_change_penalty` applies the paper's eq. 8 per unit: one delay state
``x_{p+j}[k+1] = u_{j,n}[k]`` per unit, ``R = blkdiag(R_1, ..., R_k, a I)`` and the cross
weight of each delay state on its own unit's first channel. For one unit and no fixed
thruster it builds exactly :func:`~odyssey_sim.linear.design.thrust_change_penalty`'s arrays.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from odyssey_sim.errors import InputError
from odyssey_sim.linear.design import AugmentedDesign, thrust_change_weights
from odyssey_sim.linear.discretize import (
    even_widths,
    fixed_direction_inputs,
    rotating_zoh,
    rotating_zoh_constant_rate,
    split_zoh,
    zoh,
)
from odyssey_sim.linear.model import (
    dof_linear_model,
    force_map_3dof,
    hover_linear_model,
    mass_matrix_3dof,
    thruster_input_matrix,
)
from odyssey_sim.validation import finite_matrix
from odyssey_sim.vehicles.catalog import get_vehicle
from odyssey_sim.vehicles.spec import VehicleSpec

#: The paper's vertical-plane DOFs, the order of its state ``[X, Z, theta, ...]``.
VERTICAL_PLANE: tuple[str, ...] = ("X", "Z", "theta")

FloatArray = NDArray[np.float64]

#: Relative size below which a unit's axial column ``B^0`` counts as zero.
AXIAL_TOL = 1e-12


@dataclass(frozen=True)
class UnitColumns:
    """Input columns of one unit's total thrust: ``b(α) = B0 + Bc cos α + Bs sin α`` (p,)."""

    B0: FloatArray
    Bc: FloatArray
    Bs: FloatArray

    def at(self, alpha: float) -> FloatArray:
        """``b(α)`` (p,) for the unit angle ``alpha`` (rad)."""
        return self.B0 + self.Bc * math.cos(alpha) + self.Bs * math.sin(alpha)


def unit_columns(column_at: Callable[[float], ArrayLike]) -> UnitColumns:
    """``(B0, Bc, Bs)`` of a unit from its input column ``column_at(α)`` at 0, π/2 and π.

    Exact for the Rodrigues form ``τ_0 + τ_c cos α + τ_s sin α`` (module docstring):
    ``Bc = (b(0) - b(π)) / 2``, ``B0 = (b(0) + b(π)) / 2``, ``Bs = b(π/2) - B0``.
    """
    b_0 = np.asarray(column_at(0.0), dtype=float).reshape(-1)
    b_90 = np.asarray(column_at(0.5 * math.pi), dtype=float).reshape(-1)
    b_180 = np.asarray(column_at(math.pi), dtype=float).reshape(-1)
    B0 = 0.5 * (b_0 + b_180)
    scale = max(float(np.abs(b_0).max()), float(np.abs(b_90).max()), 1e-300)
    if np.abs(B0).max() <= AXIAL_TOL * scale:
        B0 = np.zeros_like(B0)
    return UnitColumns(B0=B0, Bc=0.5 * (b_0 - b_180), Bs=b_90 - B0)


@dataclass(frozen=True)
class Azimuth:
    """One unit's cyclic azimuth trajectory over a cycle ``Δt`` (``t`` from ``t_k``, s).

    ``kind="spin"``: ``α(t) = alpha0 + ω t`` with ``ω = 2π/Δt`` (one turn per cycle); the
    quarter-axis model (eq. 6) puts sub-interval 1 on the axis ``axis0`` instead.
    ``kind="sweep"``: the §4 hard-limited sweep ``α(t) = amplitude · cos(ω t + phase)``.
    """

    kind: str
    cycle: float
    alpha0: float = 0.0
    amplitude: float = 0.0
    phase: float = 0.0
    axis0: float = 0.0

    @property
    def omega(self) -> float:
        """``2π/Δt`` (rad/s)."""
        return 2.0 * math.pi / self.cycle

    def angle(self, t: float) -> float:
        """``α(t)`` (rad)."""
        if self.kind == "spin":
            return self.alpha0 + self.omega * t
        # written as sweep_azimuth writes it (same bits for phase 0)
        return self.amplitude * math.cos(2.0 * math.pi * t / self.cycle + self.phase)

    def axis_angle(self, t: float) -> float:
        """The quarter-axis model's direction ``axis0 + ω t`` (spin) or ``α(t)`` (sweep)."""
        if self.kind == "spin":
            return self.axis0 + self.omega * t
        return self.angle(t)

    def rate(self, t: float) -> float:
        """``dα/dt`` (rad/s)."""
        if self.kind == "spin":
            return self.omega
        return -self.amplitude * self.omega * math.sin(self.omega * t + self.phase)


def _unit_gamma(
    A: FloatArray, cols: UnitColumns, widths: FloatArray, az: Azimuth, design: str
) -> tuple[FloatArray, FloatArray]:
    """``(Φ, Γ_j)`` (p×p, p×n) of one unit over one cycle."""
    bc, bs = cols.Bc[:, None], cols.Bs[:, None]
    if design == "exact":
        if az.kind == "spin":
            Phi, G = rotating_zoh_constant_rate(A, bc, bs, widths, alpha0=az.alpha0, rate=az.omega)
        else:
            Phi, G = rotating_zoh(A, bc, bs, widths, az.angle)
    else:
        # the paper's eq. 6: the direction frozen at the sub-interval's start (spin, on its
        # axis) or midpoint (sweep)
        at = 0.0 if az.kind == "spin" else 0.5
        dirs = fixed_direction_inputs(bc, bs, widths, alpha=az.axis_angle, at=at)
        Phi, G = split_zoh(A, dirs, widths)
    if np.any(cols.B0 != 0.0):
        # the axial part does not turn: a plain held input in every sub-interval
        _, G0 = split_zoh(A, [cols.B0[:, None]] * len(widths), widths)
        G = G + G0
    return Phi, G


def lifted_cycle_model(
    A: ArrayLike,
    units: Sequence[UnitColumns],
    azimuths: Sequence[Azimuth],
    n: int,
    fixed: ArrayLike | None = None,
    *,
    design: str = "exact",
) -> tuple[FloatArray, FloatArray]:
    """``(Φ, Γ)`` of one cycle: ``Γ = [Γ_1 | ... | Γ_k | Γ_f]`` (p × (k n + m_f)).

    Parameters
    ----------
    A : (p, p) continuous state matrix (1/s).
    units : each unit's :class:`UnitColumns` (k ≥ 0). azimuths : each unit's :class:`Azimuth`
        (same cycle for all).
    n : sub-intervals per cycle (≥ 1), even widths ``Δt/n``.
    fixed : (p, m_f) columns of the fixed thrusters, each held over the whole cycle, or None.
    design : ``"exact"`` (direction turning within each sub-interval) or ``"quarter"``.
    """
    A_ = finite_matrix(A, "A")
    if len(units) != len(azimuths):
        raise InputError(f"{len(units)} units but {len(azimuths)} azimuth trajectories")
    cycles = {az.cycle for az in azimuths}
    if len(cycles) > 1:
        raise InputError(f"every unit must share one cycle time, got {sorted(cycles)}")
    F = None if fixed is None else finite_matrix(fixed, "fixed")
    if not units and (F is None or F.shape[1] == 0):
        raise InputError("the lifted model needs at least one unit or fixed thruster")
    if design not in ("exact", "quarter"):
        raise InputError(f"design must be 'exact' or 'quarter', got {design!r}", "design")
    blocks: list[FloatArray] = []
    Phi: FloatArray | None = None
    cycle = azimuths[0].cycle if azimuths else None
    if units:
        widths = even_widths(cycle, n)
        for cols, az in zip(units, azimuths, strict=True):
            Phi_j, G_j = _unit_gamma(A_, cols, widths, az, design)
            # Φ from the first unit: the one-unit design keeps its own bits
            Phi = Phi_j if Phi is None else Phi
            blocks.append(G_j)
    if F is not None and F.shape[1]:
        if cycle is None:
            raise InputError("fixed thrusters alone need a cycle time: give one unit or use zoh")
        Phi_f, G_f = zoh(A_, F, cycle)
        Phi = Phi_f if Phi is None else Phi
        blocks.append(G_f)
    assert Phi is not None
    return Phi, np.hstack(blocks)


def stacked_thrust_change_penalty(
    Phi: ArrayLike,
    Gamma: ArrayLike,
    Q: ArrayLike,
    a: float,
    b: float,
    units: int,
    n: int,
    form: str = "literal",
) -> AugmentedDesign:
    """Eq. 8 per unit, for ``units`` blocks of ``n`` channels then any fixed channels.

    With ``x_a = [x; x_{p+1}, ..., x_{p+k}]``, ``x_{p+j}[k+1] = u_{j,n}[k]``:

    .. math::

        J_k = x^T Q x + \\sum_j \\Big(a \\sum_i u_{j,i}^2 + b\\big[\\sum_{i<n}
              (u_{j,i} - u_{j,i+1})^2 + (x_{p+j} - u_{j,1})^2\\big]\\Big) + a \\sum_f u_f^2 ,

    i.e. ``R = blkdiag(R_1, ..., R_k, a I)`` with ``R_j`` of
    :func:`~odyssey_sim.linear.design.thrust_change_weights`, ``Q_a = blkdiag(Q, q_d I_k)`` and
    ``N[p + j, j n] = -b``. ``form`` as in :func:`~odyssey_sim.linear.design.thrust_change_penalty`.
    """
    Phi_ = finite_matrix(Phi, "Phi")
    p = Phi_.shape[0]
    if Phi_.shape != (p, p) or p == 0:
        raise InputError(f"Phi must be square and non-empty, got shape {Phi_.shape}")
    G = finite_matrix(Gamma, "Gamma")
    k, n = int(units), int(n)
    if G.shape[0] != p or G.shape[1] < k * n or k < 1:
        raise InputError(f"Gamma must be {p} x (>= {k}*{n}) with units >= 1, got {G.shape}")
    Q_ = finite_matrix(Q, "Q")
    if Q_.shape != (p, p):
        raise InputError(f"Q must be {p}x{p}, got shape {Q_.shape}")
    Q_ = 0.5 * (Q_ + Q_.T)
    m = G.shape[1]
    m_f = m - k * n
    R_j, q_delay, n_row = thrust_change_weights(n, a, b, form)  # type: ignore[arg-type]
    R = np.zeros((m, m))
    for j in range(k):
        R[j * n : (j + 1) * n, j * n : (j + 1) * n] = R_j
    R[k * n :, k * n :] = float(a) * np.eye(m_f)
    Phi_a = np.zeros((p + k, p + k))
    Phi_a[:p, :p] = Phi_
    last = np.zeros((k, m))
    for j in range(k):
        last[j, (j + 1) * n - 1] = 1.0
    Gam_a = np.vstack([G, last])
    Q_a = np.zeros((p + k, p + k))
    Q_a[:p, :p] = Q_
    N = np.zeros((p + k, m))
    for j in range(k):
        Q_a[p + j, p + j] = q_delay
        N[p + j, j * n : (j + 1) * n] = n_row
    return AugmentedDesign(Phi_a, Gam_a, Q_a, R, N, form)


@dataclass(frozen=True)
class HeldModel:
    r"""The linear model of a vehicle's held DOFs with every actuator's input columns.

    ``A`` (2d × 2d) on ``[q; q̇]`` of the ``dofs``; ``units[j]`` the columns of unit ``j``'s
    total thrust; ``fixed`` (2d × m_f) the columns of ``fixed_names`` (the fixed thrusters that
    act on the held DOFs at all); ``force_input`` (2d × d) maps a generalized force of the held
    DOFs into the state derivative, ``[0; M⁻¹]`` (for the vessel-level designs); ``mass``
    (d × d) the rigid-body plus added mass ``M`` of the held DOFs; ``differential`` the
    :class:`DifferentialChannel`\ s of units whose thrusters' lever arms differ on the held
    DOFs (none where the equal split is all a unit can do, e.g. Odyssey IV's pair on
    ``X, Z, theta``).
    """

    dofs: tuple[str, ...]
    A: FloatArray
    units: tuple[UnitColumns, ...]
    fixed: FloatArray
    fixed_names: tuple[str, ...]
    force_input: FloatArray
    mass: FloatArray
    differential: tuple[DifferentialChannel, ...] = ()

    def channels(
        self, azimuths: Sequence[Azimuth]
    ) -> tuple[tuple[UnitColumns, ...], tuple[Azimuth, ...]]:
        """Every turning channel's columns and azimuth, for :func:`lifted_cycle_model`: the
        units' common levels, then each differential channel on its unit's trajectory."""
        az = tuple(azimuths)
        return (
            self.units + tuple(ch.columns for ch in self.differential),
            az + tuple(az[ch.unit] for ch in self.differential),
        )

    def generalized(self, column: FloatArray) -> FloatArray:
        """The generalized force (d,) behind a state-derivative input column (2d,): ``M b[d:]``."""
        d = len(self.dofs)
        return self.mass @ np.asarray(column)[d:]


@dataclass(frozen=True)
class DifferentialChannel:
    """A thrust pattern of one unit's thrusters with zero total: ``split[i]`` (N per N of the
    level) is thruster ``i``'s share, ``sum split = 0``. For a pair ``split = (-1/2, +1/2)``:
    the level ``δ`` makes the thrusts ``u/2 - δ/2`` and ``u/2 + δ/2`` (common level ``u``), so
    ``|u| + |δ|`` within the pair's total limit keeps each thruster within its own. Its columns
    turn with the unit like the common level's: ``columns`` on ``[q; q̇]``."""

    unit: int
    split: tuple[float, ...]
    columns: UnitColumns


def _differential_channels(
    spec: VehicleSpec, dofs: tuple[str, ...], force_input: FloatArray, scale: float
) -> tuple[DifferentialChannel, ...]:
    """The differential channels of every unit with two or more thrusters whose thrust
    patterns of zero total act on ``dofs`` (a generalized force above :data:`REACH_TOL` of
    ``scale``, the largest common column entry), found by an SVD of those patterns' columns."""
    out = []
    col = 0
    for j, unit in enumerate(spec.azimuth_units):
        m = len(unit.thrusters)
        first, col = col, col + m
        if m < 2:
            continue

        def column_at(alpha: float, j: int = j, first: int = first, m: int = m) -> FloatArray:
            angles = [0.0] * len(spec.azimuth_units)
            angles[j] = alpha
            return force_input @ thruster_input_matrix(spec, dofs, angles)[:, first : first + m]

        per = [unit_columns(lambda a, i=i: column_at(a)[:, i]) for i in range(m)]
        stacked = np.column_stack([np.concatenate((c.B0, c.Bc, c.Bs)) for c in per])
        # zero-total patterns, each with the norm of the equal split's (1/m per thruster)
        basis = np.linalg.svd(np.eye(m) - 1.0 / m)[0][:, : m - 1] / math.sqrt(m)
        if m == 2:
            basis = np.array([[-0.5], [0.5]])  # port (first) down, starboard up
        _, sv, wt = np.linalg.svd(stacked @ basis, full_matrices=False)
        for r in range(len(sv)):
            if not sv[r] > REACH_TOL * max(scale, 1e-300):
                continue
            w = wt[r] * np.sign(wt[r][np.argmax(np.abs(wt[r]))])
            split = basis @ w
            cols = [
                sum(s * getattr(c, f) for s, c in zip(split, per, strict=True))
                for f in "B0 Bc Bs".split()
            ]  # noqa: E501
            out.append(DifferentialChannel(j, tuple(float(s) for s in split), UnitColumns(*cols)))
    return tuple(out)


def _with_differential(spec: VehicleSpec, model: HeldModel) -> HeldModel:
    units_scale = [np.abs(c).max() for u in model.units for c in (u.B0, u.Bc, u.Bs)]
    scale = float(max(units_scale)) if units_scale else 0.0
    diff = _differential_channels(spec, model.dofs, model.force_input, scale)
    return dataclasses.replace(model, differential=diff) if diff else model


#: Relative size (of the largest actuator entry) below which an actuator's generalized force on
#: a DOF counts as none: CSAD's pods give heave exactly 0, the smallest real entry is ~0.1.
REACH_TOL = 1e-9
#: Relative smallest singular value of the PBH matrix below which a mode counts as unreached:
#: a split-ZOH design with n = 2 (two half-turn levels, opposite senses on one axis) gives
#: ~1e-17, the smallest stabilisable one (n = 3) 2e-4.
PBH_TOL = 1e-10


def dof_reach(model: HeldModel) -> FloatArray:
    """``(d,)``: each held DOF's largest generalized force per newton (N/N, N m/N) from any
    actuator at any unit angle (a unit's ``|τ_0 + τ_c cos α + τ_s sin α|`` is nonzero at some
    ``α`` iff one of the three is)."""
    cols = [model.generalized(c) for u in model.units for c in (u.B0, u.Bc, u.Bs)]
    cols += [model.generalized(c) for c in model.fixed.T]
    if not cols:
        return np.zeros(len(model.dofs))
    return np.abs(np.column_stack(cols)).max(axis=1)


def unreached_dofs(model: HeldModel) -> tuple[str, ...]:
    """The held DOFs no actuator acts on at any unit angle (:func:`dof_reach` below
    :data:`REACH_TOL` of the largest entry): a design can hold them only through their own
    dynamics (e.g. Odyssey IV's roll, restored by its metacentric height, which the vectored
    pair's equal split and the cross-body pair on the centreline cannot move)."""
    reach = dof_reach(model)
    scale = float(reach.max()) if reach.size else 0.0
    if scale == 0.0:
        return tuple(model.dofs)
    return tuple(d for d, r in zip(model.dofs, reach, strict=True) if not r > REACH_TOL * scale)


def check_reachable(model: HeldModel, vehicle: str, controller: str) -> tuple[str, ...]:
    """The held DOFs no actuator reaches (:func:`unreached_dofs`); InputError (``dofs``) when
    that is all of them: no actuator of ``vehicle`` acts on any held DOF. Whether the others
    are held through their own dynamics is the PBH test's to say (:func:`unreached_mode`)."""
    missing = unreached_dofs(model)
    if len(missing) == len(model.dofs):
        raise InputError(
            f"dofs {','.join(model.dofs)}: no actuator of vehicle {vehicle!r} acts on any of "
            f"them, so {controller} cannot hold them",
            "dofs",
        )
    return missing


def unreached_mode(
    A: ArrayLike, B: ArrayLike, *, discrete: bool, tol: float = PBH_TOL
) -> tuple[complex, FloatArray] | None:
    """The first mode of ``(A, B)`` that is not asymptotically stable and that no input
    reaches, as ``(λ, w)``; ``None`` when ``(A, B)`` is stabilisable.

    PBH test: ``rank [λI - A, B] < p`` at an eigenvalue with ``|λ| >= 1`` (discrete model) or
    ``Re λ >= 0`` (continuous). ``w`` (p,) is the left null vector of ``[λI - A, B]``: the
    combination of states no input can change (``wᴴ A = λ wᴴ``, ``wᴴ B = 0``). ``B`` is scaled
    to the norm of ``A`` first (the rank does not depend on it), and a mode counts as unreached
    when the PBH matrix's smallest singular value is below ``tol`` of its largest
    (:data:`PBH_TOL`).
    """
    A_ = finite_matrix(A, "A")
    B_ = finite_matrix(B, "B")
    p = A_.shape[0]
    margin = 1e-9 * max(1.0, float(np.abs(A_).max()))
    norm_b = float(np.linalg.norm(B_)) if B_.size else 0.0
    B_ = B_ * (max(1.0, float(np.linalg.norm(A_))) / norm_b) if norm_b > 0.0 else B_
    for lam in np.linalg.eigvals(A_):
        unstable = abs(lam) >= 1.0 - margin if discrete else lam.real >= -margin
        if not unstable:
            continue
        pbh = np.hstack([lam * np.eye(p) - A_, B_]) if B_.size else lam * np.eye(p) - A_
        u, sv, _ = np.linalg.svd(pbh)
        if sv[-1] <= tol * max(float(sv[0]), 1e-300) or norm_b == 0.0:
            return complex(lam), u[:, -1]
    return None


def unstabilisable_dof(
    model: HeldModel, A: ArrayLike, B: ArrayLike, *, discrete: bool
) -> tuple[complex, str] | None:
    """:func:`unreached_mode` of a design model on ``[q; q̇]`` of ``model.dofs`` (extra
    states after those, e.g. a lag state, count for no DOF), with the held DOF its left
    null vector weighs most (``|w_q|² + |w_q̇|²``); ``None`` when stabilisable."""
    found = unreached_mode(A, B, discrete=discrete)
    if found is None:
        return None
    lam, w = found
    d = len(model.dofs)
    weight = np.abs(w[:d]) ** 2 + np.abs(w[d : 2 * d]) ** 2
    return lam, model.dofs[int(np.argmax(weight))]


# ---- a design's held DOFs from an option ------------------------------------------
#: Every DOF a design may hold, in the 6-DOF pose order ``eta = [X, Y, Z, phi, theta, psi]``.
ALL_DOFS: tuple[str, ...] = ("X", "Y", "Z", "phi", "theta", "psi")


def held_dofs_option(value: str | Sequence[str] | None, default: Sequence[str]) -> tuple[str, ...]:
    """The DOFs a design holds: ``default`` for ``None``, every DOF for ``"all"``, else the
    comma-separated (or listed) names of :data:`ALL_DOFS`, put in pose order."""
    if value is None:
        return tuple(default)
    if isinstance(value, str):
        names = [v.strip() for v in value.split(",") if v.strip()]
        if names == ["all"]:
            return ALL_DOFS
    else:
        names = list(value)
    bad = [v for v in names if v not in ALL_DOFS]
    if bad or not names or len(set(names)) != len(names):
        raise InputError(
            f"dofs must be 'all' or distinct names from {','.join(ALL_DOFS)}, got {value!r}",
            "dofs",
        )
    return tuple(d for d in ALL_DOFS if d in names)


# ---- end of the held DOFs from an option ----------------------------------------------------


def held_model(vehicle: VehicleSpec | str, dofs: Sequence[str] | None = None) -> HeldModel:
    """:class:`HeldModel` of ``vehicle`` on ``dofs`` (default its ``held_dofs``).

    The vertical plane ``(X, Z, theta)`` uses
    :func:`~odyssey_sim.linear.model.hover_linear_model` at each unit's axis point (a unit
    turning about body ``y`` with its thrust forward at angle 0 pushes ``(cos α, sin α)`` in
    body ``(x, z)``: ``Bc``, ``Bs`` are that model's ``u_U``, ``u_V`` columns), so the one-unit
    design is the paper's model to the bit. Any other DOFs (a DP vessel's ``(X, Y, psi)``), or
    the vertical plane of a vehicle whose units do not turn about ``-y`` (CSAD's pods), use
    :func:`~odyssey_sim.linear.model.dof_linear_model` and
    :func:`~odyssey_sim.linear.model.thruster_input_matrix`: a unit's column per newton of
    total thrust is the mean of its thrusters' columns (equal split), as a function of its
    angle, split into ``(B0, Bc, Bs)`` by :func:`unit_columns`.
    """
    spec = get_vehicle(vehicle)
    dofs = tuple(spec.held_dofs if dofs is None else dofs)
    if dofs != VERTICAL_PLANE or not all(_is_vertical_unit(u) for u in spec.azimuth_units):
        return _general_held_model(spec, dofs)
    units = []
    A = None
    for unit in spec.azimuth_units:
        model = hover_linear_model(spec, point=unit.axis_point)
        A = model.A if A is None else A
        units.append(UnitColumns(B0=np.zeros(6), Bc=model.B[:, 0], Bs=model.B[:, 1]))
    base = hover_linear_model(spec)
    A = base.A if A is None else A
    mass = mass_matrix_3dof(spec)
    m_inv = np.linalg.inv(mass)
    force_input = np.vstack([np.zeros((3, 3)), m_inv])
    cols, names = [], []
    for thr in spec.fixed_thrusters:
        d = np.asarray(thr.direction)
        if abs(d[0]) < 1e-12 and abs(d[2]) < 1e-12:
            continue  # pushes along y only: no force on the vertical plane
        tau = force_map_3dof(spec, thr.position) @ np.array([d[0], d[2]])
        cols.append(force_input @ tau)
        names.append(thr.name)
    fixed = np.column_stack(cols) if cols else np.zeros((6, 0))
    model = HeldModel(dofs, A, tuple(units), fixed, tuple(names), force_input, mass)
    return _with_differential(spec, model)


def _general_held_model(spec: VehicleSpec, dofs: tuple[str, ...]) -> HeldModel:
    model = dof_linear_model(spec, dofs)
    d = len(dofs)
    force_input = model.B
    units = []
    col = 0
    for j, unit in enumerate(spec.azimuth_units):
        cols = slice(col, col + len(unit.thrusters))
        col += len(unit.thrusters)

        def column_at(alpha: float, j: int = j, cols: slice = cols) -> FloatArray:
            angles = [0.0] * len(spec.azimuth_units)
            angles[j] = alpha
            T = thruster_input_matrix(spec, dofs, angles)
            return force_input @ T[:, cols].mean(axis=1)

        units.append(unit_columns(column_at))
    T0 = thruster_input_matrix(spec, dofs, None)
    names, fixed_cols = [], []
    for i, thr in enumerate(spec.fixed_thrusters):
        tau = T0[:, col + i]
        if np.abs(tau).max() > 1e-12:
            names.append(thr.name)
            fixed_cols.append(force_input @ tau)
    fixed = np.column_stack(fixed_cols) if fixed_cols else np.zeros((2 * d, 0))
    mass = np.linalg.inv(force_input[d:, :])
    held = HeldModel(dofs, model.A, tuple(units), fixed, tuple(names), force_input, mass)
    return _with_differential(spec, held)


def _is_vertical_unit(unit: object) -> bool:
    """A unit of the paper's vertical plane: axis ``-y``, thrust forward at angle 0."""
    axis = np.asarray(unit.axis)
    return bool(
        abs(abs(axis[1]) - 1.0) < 1e-12
        and axis[1] < 0
        and all(np.allclose(t.direction, (1.0, 0.0, 0.0)) for t in unit.thrusters)
    )
