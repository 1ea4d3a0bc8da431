"""The noise-rejection figure: predicted vs measured standard deviation of every held DOF.

Left: measured (MuJoCo) over predicted (Lyapunov, :mod:`odyssey_sim.studies.noise`) standard
deviation per DOF; right: the measured series in units of its predicted σ.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from odyssey_sim.studies.noise import ROTATIONS, NoiseResult  # noqa: E402


def _scale(dof: str) -> tuple[float, str]:
    """Plot scale of a DOF: mm for a translation, millidegrees for a rotation."""
    return (np.degrees(1.0) * 1e3, "mdeg") if dof in ROTATIONS else (1e3, "mm")


def noise_figure(result: NoiseResult) -> matplotlib.figure.Figure:
    """Left: measured / predicted standard deviation per DOF (the 0.8-1.25 acceptance band
    shaded), with both values written on the bars; right: the measured series at the sample
    instants divided by its predicted σ (so ±1 is the predicted band)."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [1, 2]})
    ax = axes[0]
    dofs = tuple(result.dofs)
    pos = np.arange(len(dofs))
    # a DOF the noises do not excite has no ratio: drawn as 0 and labelled so
    excited = [not math.isnan(result.ratio[d]) for d in dofs]
    ratio = [result.ratio[d] if ok else 0.0 for d, ok in zip(dofs, excited, strict=True)]
    ax.axhspan(0.8, 1.25, color="0.9", label="0.8-1.25")
    ax.axhline(1.0, color="0.5", lw=0.8)
    ax.bar(pos, ratio, 0.5, color="C0")
    for x, d in zip(pos, dofs, strict=True):
        k, unit = _scale(d)
        ax.text(
            x,
            ratio[x] + 0.03,
            f"{result.measured_std[d] * k:.3g} / {result.predicted_std[d] * k:.3g} {unit}"
            if excited[x]
            else "not excited",
            ha="center",
            fontsize=7,
        )
    ax.set_xticks(pos, list(dofs))
    ax.set_ylabel("measured / predicted std")
    ax.set_ylim(0.0, max(1.5, max(ratio) + 0.2))
    ax.legend(fontsize=8, loc="lower right")
    ax = axes[1]
    s = result.series
    k = np.arange(s.shape[0]) * result.period_s
    for j, d in enumerate(dofs):
        if excited[j]:
            ax.plot(k, s[:, j] / result.predicted_std[d], lw=0.8, label=d)
    for level in (-1.0, 1.0):
        ax.axhline(level, color="0.4", ls="--", lw=0.7)
    ax.set_xlabel("time after the transient (s)")
    ax.set_ylabel("state / predicted std")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title("measured at the sample instants; dashed: predicted ±1σ", fontsize=9)
    fig.suptitle(
        f"Noise rejection: {result.controller} on {result.vehicle}, estimator "
        f"{result.estimator}, scenario "
        f"{result.scenario}, disturbance {result.disturbance_std_N:g} N (1σ, held per sample)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig
