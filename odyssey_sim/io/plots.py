"""The paper's figures from real runs (matplotlib, headless ``Agg`` backend).

* :func:`figure3` — the undamped-oscillator study (paper Fig. 3): rows = full-width ZOH,
  Δt/2 design executed every Δt, half-width split design; columns = Δt = 1.5, 2.0, 2.5 s.
  Lines are the MuJoCo runs, circles the exact discrete model at the sample instants.
* :func:`figure2`, :func:`figure4`, :func:`cycle_sweep_figure` — the vehicle figures, drawn
  from :class:`~odyssey_sim.closed_loop.trajectory.Trajectory` runs made by
  :mod:`odyssey_sim.closed_loop.runner`.

Every ``figureN`` returns the :class:`matplotlib.figure.Figure`; :func:`save_figure` writes
it atomically (temp file + rename).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from odyssey_sim import interrupts  # noqa: E402
from odyssey_sim.closed_loop.trajectory import Trajectory  # noqa: E402
from odyssey_sim.io.outputs import temp_path_beside  # noqa: E402
from odyssey_sim.studies.oscillator import Fig3Study  # noqa: E402

ROW_TITLES = {
    "full_zoh": "full-width ZOH",
    "half_step_design": "design at Δt/2, held every Δt",
    "half_step_first_half": "design at Δt/2, on 1st half",
    "split_half": "half-width split ZOH (on 1st half)",
}


def save_figure(fig: matplotlib.figure.Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically; closes the figure."""
    path = Path(path)
    tmp: Path | None = None
    try:
        with interrupts.deferred():  # an interrupt waits until the temp file is ours to remove
            tmp = temp_path_beside(path, ".png.tmp")
        fig.savefig(tmp, dpi=dpi, format="png")
        os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    return path


def figure3(study: Fig3Study) -> matplotlib.figure.Figure:
    """Paper Fig. 3 layout: position (m) vs time (s) per row and cycle time, control below.

    The rows are ``study.rows``: by default row 2 is the Δt/2 gain on during the first half
    (the reading that matches the paper's text, :mod:`odyssey_sim.studies.oscillator`)."""
    dts = study.dts
    rows = study.rows
    fig, axes = plt.subplots(
        2 * len(rows),
        len(dts),
        figsize=(4.2 * len(dts), 2.0 * 2 * len(rows)),
        sharex="col",
        gridspec_kw={"height_ratios": [2, 1] * len(rows)},
    )
    for j, dt in enumerate(dts):
        for i, row in enumerate(rows):
            run = study.runs[dt][row]
            ax, axu = axes[2 * i, j], axes[2 * i + 1, j]
            ax.plot(run.t, run.x[:, 0], "-", lw=1.2, label="MuJoCo")
            ax.plot(run.t_samples, run.x_model[:, 0], "o", ms=3.5, mfc="none", label="discrete")
            ax.axhline(0.0, color="0.6", lw=0.6)
            radius = run.stability_radius
            st = "never" if run.settling_time is None else f"{run.settling_time:.1f} s"
            ax.set_title(
                f"{ROW_TITLES[row]}, Δt = {dt:g} s\nsettle {st}, radius {radius:.2f}", fontsize=8
            )
            axu.step(run.t, run.u, where="post", lw=1.0, color="C3")
            axu.set_ylabel("u (N)", fontsize=7)
            if j == 0:
                ax.set_ylabel("position (m)", fontsize=7)
            if i == 0 and j == 0:
                ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    q = np.asarray(study.Q)
    fig.suptitle(
        f"Fig. 3: undamped oscillator (ω_n = 1 rad/s), Q = diag({q[0, 0]:.3g}, {q[1, 1]:.3g}), "
        f"R = {study.R:g}",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def _state_panels(axes: Sequence, traj: Trajectory, style: str, label: str) -> None:
    t = traj.t
    axes[0].plot(t, traj.state_column("X"), style, lw=1.2, label=label)
    axes[1].plot(t, traj.state_column("Z"), style, lw=1.2, label=label)
    axes[2].plot(t, np.rad2deg(traj.state_column("theta")), style, lw=1.2, label=label)


def _thrust_magnitude(traj: Trajectory) -> np.ndarray:
    return np.linalg.norm(traj.applied_force, axis=1)


def figure2(direct: Trajectory, nonlinear: Trajectory, cycle_s: float) -> matplotlib.figure.Figure:
    """Paper Fig. 2 layout: X, Z, theta, thrust and azimuth; direct LQR dashed, nonlinear
    thruster control solid."""
    fig, axes = plt.subplots(5, 1, figsize=(7.5, 9.5), sharex=True)
    _state_panels(axes, direct, "--", "direct LQR (ideal forces)")
    _state_panels(axes, nonlinear, "-", f"nonlinear thruster, Δt = {cycle_s:g} s")
    axes[3].plot(direct.t, _thrust_magnitude(direct), "--", lw=1.0)
    axes[3].plot(nonlinear.t, _thrust_magnitude(nonlinear), "-", lw=1.0)
    axes[4].plot(direct.t, np.rad2deg(direct.azimuth), "--", lw=1.0)
    axes[4].plot(nonlinear.t, np.rad2deg(nonlinear.azimuth), "-", lw=1.0)
    for ax, lab in zip(
        axes,
        ("X (m)", "Z (m, down)", "θ (deg, nose-up)", "|force| (N)", "azimuth (deg)"),
        strict=True,
    ):
        ax.set_ylabel(lab)
        ax.axhline(0.0, color="0.7", lw=0.6)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 2: direct LQR (dashed) vs nonlinear thruster control (solid)")
    fig.tight_layout()
    return fig


def figure4(
    closed: Trajectory,
    open_loop: Trajectory,
    model_samples: tuple[np.ndarray, np.ndarray],
    thrust_levels: tuple[np.ndarray, np.ndarray],
    title: str,
) -> matplotlib.figure.Figure:
    """Paper Fig. 4 layout: X, Z, theta with the discrete model (circles), the MuJoCo run with
    split-ZOH control (solid) and the open loop (dashed); thrust levels below.

    ``model_samples = (t_k, x_k)`` are the discrete-model states at the sample instants and
    ``thrust_levels = (t, u)`` the sub-interval thrust levels (N) as applied.
    """
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 8.5), sharex=True)
    _state_panels(axes, open_loop, "--", "open loop")
    _state_panels(axes, closed, "-", "split-ZOH on the MuJoCo plant")
    tk, xk = model_samples
    axes[0].plot(tk, xk[:, 0], "o", mfc="none", ms=4, label="discrete model")
    axes[1].plot(tk, xk[:, 1], "o", mfc="none", ms=4)
    axes[2].plot(tk, np.rad2deg(xk[:, 2]), "o", mfc="none", ms=4)
    axes[3].step(thrust_levels[0], thrust_levels[1], where="post", lw=1.0)
    labels = ("X (m)", "Z (m, down)", "θ (deg, nose-up)", "thrust level (N)")
    for ax, lab in zip(axes, labels, strict=True):
        ax.set_ylabel(lab)
        ax.axhline(0.0, color="0.7", lw=0.6)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def cycle_sweep_figure(
    sweeps: Mapping[str, Sequence[Mapping[str, object]]],
) -> matplotlib.figure.Figure:
    """Settling time of X, Z, theta vs cycle time per controller; unacceptable runs marked x.

    ``sweeps[name]`` is a list of metrics dicts (``cycle_s``, ``settling_time_s``, ...).
    """
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=True)
    for c, (name, runs) in enumerate(sweeps.items()):
        cycles = np.array([float(m["cycle_s"]) for m in runs])
        for ax, key in zip(axes, ("X", "Z", "theta"), strict=True):
            st = [m["settling_time_s"][key] for m in runs]  # type: ignore[index]
            ok = np.array([s is not None for s in st])
            vals = np.array([np.nan if s is None else float(s) for s in st])
            ax.plot(cycles, vals, "o-", color=f"C{c}", label=name)
            dur = np.array([float(m["duration_s"]) for m in runs])
            ax.plot(cycles[~ok], dur[~ok], "x", color=f"C{c}", ms=9)
            ax.set_title(f"settling time of {key}")
            ax.set_xlabel("cycle time Δt (s)")
    axes[0].set_ylabel("settling time (s); x = never settled")
    axes[0].legend(fontsize=8)
    fig.suptitle("Cycle-time sweep")
    fig.tight_layout()
    return fig
