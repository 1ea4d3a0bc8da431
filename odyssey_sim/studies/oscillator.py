"""The Figure 3 study: discrete LQR of an undamped oscillator at long time steps (paper §3).

Plant (``mjcf/oscillator.xml``): unit mass, unit spring, no damping, ``ω_n = 1`` rad/s,

.. math::  \\dot x = A x + B u, \\quad x = [\\text{position (m)}, \\text{velocity (m/s)}],
           \\quad A = \\begin{bmatrix} 0 & 1 \\\\ -1 & 0 \\end{bmatrix},
           \\quad B = \\begin{bmatrix} 0 \\\\ 1 \\end{bmatrix}, \\quad u \\text{ in N}.

Three controllers, each updated once per cycle ``Δt`` from the sampled state, ``u_k = -K x_k``
(the three rows of Fig. 3):

1. ``"full_zoh"`` — discrete LQR on the ZOH model at ``Δt``; ``u_k`` held for the whole ``Δt``.
2. Row 2, the gain ``K_{Δt/2}`` designed on the ZOH model at ``Δt/2`` but updated once per
   ``Δt``. The paper's text admits two readings, both supported (:data:`ROW2_READINGS`):

   * ``"half_step_first_half"`` (reading ``"first_half"``, **the figure's default**): ``u_k``
     is applied during the first half of the cycle and the control is off in the second, so
     the loop run is ``Φ(Δt) - Γ_{1/2} K_{Δt/2}`` with ``Γ_{1/2} = e^{A Δt/2} ∫_0^{Δt/2}
     e^{As} ds B`` (row 3's plant, with a gain that does not know the thrust is off). This
     matches the text: acceptable at the smaller ``Δt`` and degrading as ``π/Δt`` nears the
     mode (spectral radius 0.577 / 0.490 / 1.052 at Δt = 1.5 / 2.0 / 2.5 s, fitted Q).
   * ``"half_step_design"`` (reading ``"held"``): ``u_k`` held for the whole ``Δt``, loop
     ``Φ(Δt) - Γ(Δt) K_{Δt/2}``; unstable at every one of the paper's three ``Δt`` with the
     fitted Q (so it cannot be what the paper drew as "acceptable for smaller Δt").
3. ``"split_half"`` — the split-ZOH design of eq. 5 with ``n = 2``: the control is **on during
   the first half** of each ``Δt`` and off during the second half
   (``split_zoh(A, [B, 0·B], [Δt/2, Δt/2])``), and the design knows it.

The rows are stepped against MuJoCo (RK4, 1 ms) by :func:`simulate_mujoco`, holding the
control between updates; :func:`simulate_discrete` gives the exact sample-instant model.
Initial condition ``x0 = [1, 0]`` (position 1 m, at rest). The paper gives no Q, R; the
default weights are those inferred from its reported stability radii by
:func:`infer_weights`, ``Q = diag(3.65193, 0), R = 1`` (see :data:`DEFAULT_Q`); pass
``Q=IDENTITY_Q`` for ``Q = I``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import brentq, minimize, minimize_scalar

from odyssey_sim.errors import InputError
from odyssey_sim.linear import design, discretize
from odyssey_sim.linear.robustness import stability_radius
from odyssey_sim.resources import mjcf_path

FloatArray = NDArray[np.float64]

OMEGA_N = 1.0  # rad/s
#: The paper's three cycle times (s) and its stability radii of the split design.
DT_VALUES: tuple[float, ...] = (1.5, 2.0, 2.5)
PAPER_RADII: tuple[float, ...] = (0.42, 0.45, 0.30)
#: Every row design :func:`design_row` knows.
ALL_ROWS: tuple[str, ...] = ("full_zoh", "half_step_design", "half_step_first_half", "split_half")
#: The two readings of the paper's row 2 -> the row design that implements each.
ROW2_READINGS: dict[str, str] = {"first_half": "half_step_first_half", "held": "half_step_design"}
#: The figure's reading of row 2: the one that matches the paper's text (module docstring).
DEFAULT_ROW2_READING = "first_half"


def rows_for(row2: str = DEFAULT_ROW2_READING) -> tuple[str, str, str]:
    """The three Fig. 3 rows with row 2 read as ``row2`` (a key of :data:`ROW2_READINGS`)."""
    if row2 not in ROW2_READINGS:
        raise InputError(f"row2 must be one of {tuple(ROW2_READINGS)}, got {row2!r}", "row2")
    return ("full_zoh", ROW2_READINGS[row2], "split_half")


#: The figure's default rows.
ROWS: tuple[str, ...] = rows_for()
X0: tuple[float, float] = (1.0, 0.0)
#: Settling: ``‖x(t)‖₂ ≤ SETTLING_BAND · ‖x0‖₂`` for all later t (for the undamped unit
#: oscillator ``‖x‖₂`` is the free-oscillation amplitude, so this is a 2 % envelope).
SETTLING_BAND = 0.02
#: A weight fit is "convincing" if every reported radius is matched to within this.
FIT_CRITERION = 0.01
#: Q = I, R = 1: the "plain" weights, reported alongside.
IDENTITY_Q: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))
#: Study default state weight, inferred by :func:`infer_weights`: ``Q = diag(q, 0)`` (position
#: only), ``R = 1``; adopted because it matches the paper's three radii within
#: :data:`FIT_CRITERION` with one parameter (residuals: ``docs/findings.md``, Figure 3).
#: ``tests/test_oscillator_study.py`` re-runs the search and checks this value.
INFERRED_Q_POSITION = 3.65193
DEFAULT_Q: tuple[tuple[float, float], tuple[float, float]] = (
    (INFERRED_Q_POSITION, 0.0),
    (0.0, 0.0),
)
DEFAULT_R = 1.0

MJCF_PATH = mjcf_path("oscillator.xml")


def oscillator_matrices(omega_n: float = OMEGA_N) -> tuple[FloatArray, FloatArray]:
    """``(A, B)`` of the unit-mass oscillator ``ẍ = -ω_n² x + u``."""
    return np.array([[0.0, 1.0], [-(omega_n**2), 0.0]]), np.array([[0.0], [1.0]])


@dataclass(frozen=True)
class RowDesign:
    """One Fig. 3 controller at one cycle time.

    ``K`` (1×2) is applied once per cycle ``dt`` (s); the control is on during the first
    ``on_fraction`` of the cycle (1 or 1/2) and off after. ``Phi``, ``Gamma`` are the exact
    cycle-to-cycle model of how it is run and ``closed_loop = Phi - Gamma K``.
    """

    row: str
    dt: float
    K: FloatArray
    on_fraction: float
    Phi: FloatArray
    Gamma: FloatArray
    closed_loop: FloatArray

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop))))


def design_row(row: str, dt: float, Q: ArrayLike | None = None, R: float = DEFAULT_R) -> RowDesign:
    """Design Fig. 3 row ``row`` at cycle ``dt`` (s) with weights ``Q`` (2×2), ``R``."""
    if row not in ALL_ROWS:
        raise InputError(f"row must be one of {ALL_ROWS}, got {row!r}")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a finite number > 0, got {dt!r}")
    Q_ = np.asarray(DEFAULT_Q if Q is None else Q, dtype=float)
    R_ = np.atleast_2d(float(R))
    A, B = oscillator_matrices()
    Phi, Gam = discretize.zoh(A, B, dt)
    if row == "full_zoh":
        K = design.dlqr(Phi, Gam, Q_, R_).K
        on = 1.0
    elif row in ("half_step_design", "half_step_first_half"):
        Phi_h, Gam_h = discretize.zoh(A, B, dt / 2.0)
        K = design.dlqr(Phi_h, Gam_h, Q_, R_).K
        on = 1.0
        if row == "half_step_first_half":
            # the same gain, its control on for the first half only (row 3's cycle map)
            Phi, Gam = discretize.split_zoh(A, [B, 0.0 * B], [dt / 2.0, dt / 2.0])
            Gam = Gam[:, :1]
            on = 0.5
    else:
        Phi, Gam = discretize.split_zoh(A, [B, 0.0 * B], [dt / 2.0, dt / 2.0])
        Gam = Gam[:, :1]  # the "off" channel has a zero column: drop it
        K = design.dlqr(Phi, Gam, Q_, R_).K
        on = 0.5
    return RowDesign(row, float(dt), K, on, Phi, Gam, Phi - Gam @ K)


# ---- simulation ----------------------------------------------------------------------------------
@dataclass
class RowRun:
    """Results of one row at one cycle time.

    Attributes
    ----------
    design : the :class:`RowDesign` that was run.
    t_samples : (N+1,) sample instants ``k Δt`` (s).
    x_model : (N+1, 2) exact discrete-model states at the samples.
    x_mujoco_samples : (N+1, 2) MuJoCo states at the samples.
    u_samples : (N,) control updates ``u_k`` (N) applied by the MuJoCo run.
    t : (M,) MuJoCo time (s), every step. x : (M, 2) MuJoCo state. u : (M,) control in force.
    settling_time : first time after which ``‖x‖ ≤ 2 % ‖x0‖`` for good (s; None if never).
    peak_control : ``max |u_k|`` (N).
    stability_radius : Martin-Hewer radius of ``closed_loop`` (0 if unstable).
    sample_mismatch : ``max |x_mujoco_samples - x_model|``.
    """

    design: RowDesign
    t_samples: FloatArray
    x_model: FloatArray
    x_mujoco_samples: FloatArray
    u_samples: FloatArray
    t: FloatArray
    x: FloatArray
    u: FloatArray
    settling_time: float | None
    peak_control: float
    stability_radius: float
    sample_mismatch: float


def simulate_discrete(rd: RowDesign, x0: ArrayLike, n_cycles: int) -> FloatArray:
    """Exact sample-instant states ``x_{k+1} = (Φ - Γ K) x_k``, shape (n_cycles + 1, 2)."""
    xs = np.empty((n_cycles + 1, 2))
    xs[0] = np.asarray(x0, dtype=float)
    for k in range(n_cycles):
        xs[k + 1] = rd.closed_loop @ xs[k]
    return xs


def load_model(path: str | Path | None = None) -> mujoco.MjModel:
    """The MuJoCo oscillator model (default ``mjcf/oscillator.xml``)."""
    return mujoco.MjModel.from_xml_path(str(MJCF_PATH if path is None else path))


def simulate_mujoco(
    model: mujoco.MjModel, rd: RowDesign, x0: ArrayLike, n_cycles: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Step MuJoCo through ``n_cycles`` cycles of row ``rd``, holding the ZOH control.

    At each sample instant ``u_k = -K x_k`` is computed from MuJoCo's state and written to
    ``ctrl`` for the on-part of the cycle, then 0 for the off-part. The cycle and its on-part
    must be whole numbers of MuJoCo steps.

    Returns ``(t, x, u, x_samples, u_samples)``: per-step time (s), state, control in force
    (the control applied over the step that starts at ``t``), and the sampled states/controls.
    """
    h = float(model.opt.timestep)
    n_cycle = round(rd.dt / h)
    n_on = round(rd.dt * rd.on_fraction / h)
    if abs(n_cycle * h - rd.dt) > 1e-9 * rd.dt or abs(n_on * h - rd.dt * rd.on_fraction) > 1e-9:
        raise InputError(
            f"cycle {rd.dt} s and its on-part must be whole numbers of the {h} s MuJoCo step"
        )
    data = mujoco.MjData(model)
    data.qpos[0], data.qvel[0] = np.asarray(x0, dtype=float)
    mujoco.mj_forward(model, data)
    total = n_cycles * n_cycle
    t = np.empty(total + 1)
    x = np.empty((total + 1, 2))
    u = np.zeros(total + 1)
    xs = np.empty((n_cycles + 1, 2))
    us = np.empty(n_cycles)
    i = 0
    for k in range(n_cycles):
        xk = np.array([data.qpos[0], data.qvel[0]])
        xs[k] = xk
        uk = float(-(rd.K @ xk)[0])
        us[k] = uk
        for j in range(n_cycle):
            ctrl = uk if j < n_on else 0.0
            data.ctrl[0] = ctrl
            t[i], x[i], u[i] = data.time, (data.qpos[0], data.qvel[0]), ctrl
            mujoco.mj_step(model, data)
            i += 1
    t[i], x[i] = data.time, (data.qpos[0], data.qvel[0])
    u[i] = 0.0
    xs[n_cycles] = x[i]
    return t, x, u, xs, us


def settling_time(
    t: FloatArray, x: FloatArray, band: float = SETTLING_BAND, x0: ArrayLike = X0
) -> float | None:
    """First time after which ``‖x(t)‖₂ ≤ band · ‖x0‖₂`` holds to the end (s), None if the
    last sample is outside the band."""
    r = np.linalg.norm(x, axis=1)
    lim = band * float(np.linalg.norm(x0))
    outside = np.flatnonzero(r > lim)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return None
    return float(t[outside[-1] + 1])


def run_row(
    model: mujoco.MjModel, rd: RowDesign, x0: ArrayLike = X0, duration: float = 40.0
) -> RowRun:
    """Run one row in MuJoCo for ``ceil(duration / Δt)`` cycles and score it."""
    n_cycles = math.ceil(duration / rd.dt - 1e-9)
    t, x, u, xs, us = simulate_mujoco(model, rd, x0, n_cycles)
    xm = simulate_discrete(rd, x0, n_cycles)
    scale = np.maximum(1.0, np.abs(xm).max())
    return RowRun(
        design=rd,
        t_samples=np.arange(n_cycles + 1) * rd.dt,
        x_model=xm,
        x_mujoco_samples=xs,
        u_samples=us,
        t=t,
        x=x,
        u=u,
        settling_time=settling_time(t, x, x0=x0),
        peak_control=float(np.max(np.abs(us))),
        stability_radius=stability_radius(rd.closed_loop),
        sample_mismatch=float(np.max(np.abs(xs - xm)) / scale),
    )


@dataclass
class Fig3Study:
    """All rows at all cycle times: ``runs[dt][row]`` is a :class:`RowRun`; ``rows`` the three
    rows in figure order (row 2 per ``row2``, a key of :data:`ROW2_READINGS`)."""

    dts: tuple[float, ...]
    Q: FloatArray
    R: float
    x0: FloatArray
    runs: dict[float, dict[str, RowRun]] = field(default_factory=dict)
    rows: tuple[str, ...] = ROWS
    row2: str = DEFAULT_ROW2_READING

    def table(self) -> list[dict[str, float | str | None]]:
        """One dict per (dt, row): settling time (s), peak control (N), stability radius."""
        return [
            {
                "dt_s": dt,
                "row": row,
                "settling_time_s": run.settling_time,
                "peak_control_N": run.peak_control,
                "stability_radius": run.stability_radius,
                "spectral_radius": run.design.spectral_radius,
            }
            for dt, rows in self.runs.items()
            for row, run in rows.items()
        ]


def run_fig3_study(
    dts: tuple[float, ...] = DT_VALUES,
    Q: ArrayLike | None = None,
    R: float = DEFAULT_R,
    x0: ArrayLike = X0,
    duration: float = 40.0,
    model: mujoco.MjModel | None = None,
    row2: str = DEFAULT_ROW2_READING,
) -> Fig3Study:
    """The Fig. 3 study: the three rows (row 2 read as ``row2``, see :func:`rows_for`) at every
    cycle time in ``dts`` (s), designed with ``Q`` (default :data:`DEFAULT_Q`), ``R``, run in
    MuJoCo from ``x0`` for ``duration`` s (rounded up to whole cycles)."""
    rows = rows_for(row2)
    model = load_model() if model is None else model
    Q_ = np.asarray(DEFAULT_Q if Q is None else Q, dtype=float)
    study = Fig3Study(
        tuple(float(d) for d in dts),
        Q_,
        float(R),
        np.asarray(x0, dtype=float),
        rows=rows,
        row2=row2,
    )
    for dt in study.dts:
        study.runs[dt] = {
            row: run_row(model, design_row(row, dt, Q_, R), x0, duration) for row in rows
        }
    return study


# ---- analyses ------------------------------------------------------------------------------
def half_step_spectral_radius(dt: float, Q: ArrayLike | None = None, R: float = DEFAULT_R) -> float:
    """``max |eig(Φ(Δt) - Γ(Δt) K_{Δt/2})|`` of row 2 at cycle ``dt`` (s)."""
    return design_row("half_step_design", dt, Q, R).spectral_radius


def half_step_instability_threshold(
    Q: ArrayLike | None = None,
    R: float = DEFAULT_R,
    dt_range: tuple[float, float] = (0.2, math.pi),
    n_grid: int = 300,
) -> float | None:
    """Smallest cycle ``Δt`` (s) in ``dt_range`` where row 2 loses stability
    (spectral radius reaches 1): a grid scan, then :func:`scipy.optimize.brentq` to 1e-10 s.
    None if it stays stable over the range."""
    grid = np.linspace(dt_range[0], dt_range[1], n_grid)
    rho = np.array([half_step_spectral_radius(d, Q, R) for d in grid])
    bad = np.flatnonzero(rho >= 1.0)
    if bad.size == 0:
        return None
    k = int(bad[0])
    if k == 0:
        return float(grid[0])
    return float(
        brentq(lambda d: half_step_spectral_radius(d, Q, R) - 1.0, grid[k - 1], grid[k], xtol=1e-10)
    )


def split_design_radii(
    Q: ArrayLike, R: float = DEFAULT_R, dts: tuple[float, ...] = DT_VALUES
) -> FloatArray:
    """Stability radii of the split-half design (row 3) at each cycle time."""
    return np.array([stability_radius(design_row("split_half", d, Q, R).closed_loop) for d in dts])


@dataclass(frozen=True)
class WeightFit:
    """Result of :func:`infer_weights` (all with ``R = 1``; radii of the split design, row 3).

    Attributes
    ----------
    q : ``(q1, q2)`` of the best ``Q = diag(q1, q2)`` found over all three searches.
    radii, residual : the radii it gives and ``radii - target``.
    max_abs_residual : ``max |residual|``; ``convincing`` = it is below :data:`FIT_CRITERION`.
    position_only : best ``Q = diag(q, 0)`` as ``(q, radii, max_abs_residual)``.
    isotropic : best ``Q = q I`` as ``(q, radii, max_abs_residual)``.
    diagonal : best ``Q = diag(q1, q2)``, both > 0 (log grid), as ``((q1, q2), radii, max)``.
    """

    q: tuple[float, float]
    radii: FloatArray
    residual: FloatArray
    max_abs_residual: float
    convincing: bool
    position_only: tuple[float, FloatArray, float]
    isotropic: tuple[float, FloatArray, float]
    diagonal: tuple[tuple[float, float], FloatArray, float]


def _fit_1d(cost, lo: float, hi: float, n: int) -> float:
    """argmin of ``cost(log10 q)``: grid of n points on [lo, hi], then bounded Brent."""
    g = np.linspace(lo, hi, n)
    c = np.array([cost(v) for v in g])
    k = int(np.argmin(c))
    res = minimize_scalar(
        cost,
        bounds=(g[max(k - 1, 0)], g[min(k + 1, n - 1)]),
        method="bounded",
        options={"xatol": 1e-9},
    )
    return float(res.x) if res.fun < c[k] else float(g[k])


def infer_weights(
    target: tuple[float, ...] = PAPER_RADII,
    dts: tuple[float, ...] = DT_VALUES,
    log10_range: tuple[float, float] = (-3.0, 3.0),
    n_grid: int = 13,
) -> WeightFit:
    """Infer the unstated ``Q = diag(q1, q2)`` (``R = 1``) from the paper's radii of row 3.

    Least squares on the radii at ``dts`` against ``target``, three searches:
    ``Q = diag(q, 0)`` (position only) and ``Q = q I`` by a 1-D log grid (``4 n_grid`` points
    over ``log10_range``) then bounded Brent; ``Q = diag(q1, q2)`` by an ``n_grid²`` log grid
    then Nelder-Mead from the 3 best points (log q kept within the range ± 3 decades). The
    plant and the method are not touched: only the unstated weights are searched.
    """
    tgt = np.asarray(target, dtype=float)
    lo, hi = log10_range

    def radii_of(Q: FloatArray) -> FloatArray:
        return split_design_radii(Q, 1.0, dts)

    def sse(Q: FloatArray) -> float:
        return float(np.sum((radii_of(Q) - tgt) ** 2))

    def summary(Q: FloatArray) -> tuple[FloatArray, float]:
        r = radii_of(Q)
        return r, float(np.max(np.abs(r - tgt)))

    lq_pos = _fit_1d(lambda v: sse(np.diag([10.0**v, 0.0])), lo, hi, 4 * n_grid)
    lq_iso = _fit_1d(lambda v: sse(10.0**v * np.eye(2)), lo, hi, 4 * n_grid)

    def cost2(lq: FloatArray) -> float:
        lq = np.clip(lq, lo - 3.0, hi + 3.0)
        return sse(np.diag(10.0**lq))

    g = np.linspace(lo, hi, n_grid)
    pts = np.array([(a, b) for a in g for b in g])
    costs = np.array([cost2(p) for p in pts])
    best_lq, best_c = pts[int(np.argmin(costs))], float(costs.min())
    for i in np.argsort(costs)[:3]:
        res = minimize(
            cost2,
            pts[i],
            method="Nelder-Mead",
            options={"xatol": 1e-6, "fatol": 1e-12, "maxfev": 200},
        )
        if res.fun < best_c:
            best_lq, best_c = np.clip(res.x, lo - 3.0, hi + 3.0), float(res.fun)

    Q_pos, Q_iso, Q_diag = (
        np.diag([10.0**lq_pos, 0.0]),
        10.0**lq_iso * np.eye(2),
        np.diag(10.0**best_lq),
    )
    r_pos, m_pos = summary(Q_pos)
    r_iso, m_iso = summary(Q_iso)
    r_diag, m_diag = summary(Q_diag)
    candidates = [(sse(Q_pos), Q_pos, r_pos), (sse(Q_iso), Q_iso, r_iso), (best_c, Q_diag, r_diag)]
    _, Q_best, r_best = min(candidates, key=lambda c: c[0])
    resid = r_best - tgt
    mx = float(np.max(np.abs(resid)))
    return WeightFit(
        q=(float(Q_best[0, 0]), float(Q_best[1, 1])),
        radii=r_best,
        residual=resid,
        max_abs_residual=mx,
        convincing=mx < FIT_CRITERION,
        position_only=(float(10.0**lq_pos), r_pos, m_pos),
        isotropic=(float(10.0**lq_iso), r_iso, m_iso),
        diagonal=((float(Q_diag[0, 0]), float(Q_diag[1, 1])), r_diag, m_diag),
    )
