"""The time-scale study's figure: effort and holding error against the bandwidth ratio ρ.

One column per vehicle of :func:`odyssey_sim.studies.timescale.timescale_study`; top row the
worst (over the rotating-disturbance phases) effort ratio to the reference, bottom row the
worst holding-error ratio (log scales; the verdict's bound ``k`` dashed); x axis ρ under one
normalisation (``slowest-pole`` by default), the paper's "three to five" band shaded; filled
markers acceptable points, hollow ones not. One line per controller.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from odyssey_sim.io.plots import save_figure  # noqa: E402

#: The paper's required separation, thruster loop over vessel loop (its introduction).
PAPER_BAND = (3.0, 5.0)


def timescale_figure(
    study: Mapping[str, Any], normalisation: str = "slowest-pole"
) -> matplotlib.figure.Figure:
    """The figure of a study's rows (module docstring)."""
    rows = study["rows"]
    k = float(study.get("settings", {}).get("effort_factor", 2.0))
    vehicles = list(dict.fromkeys(r["vehicle"] for r in rows))
    fig, axes = plt.subplots(2, len(vehicles), figsize=(5 * len(vehicles), 6), squeeze=False)
    for col, vehicle in enumerate(vehicles):
        top, bottom = axes[0, col], axes[1, col]
        mine = [r for r in rows if r["vehicle"] == vehicle]
        for ctrl in dict.fromkeys(r["controller"] for r in mine):
            pts = sorted(
                (r for r in mine if r["controller"] == ctrl),
                key=lambda r: r["ratios"][normalisation],
            )
            rho = [r["ratios"][normalisation] for r in pts]
            for ax, key in ((top, "effort_ratio_max"), (bottom, "error_ratio_max")):
                y = [float("nan") if r[key] is None else r[key] for r in pts]
                line = ax.plot(rho, y, "-", label=ctrl)[0]
                for x, v, r in zip(rho, y, pts, strict=True):
                    ax.plot(
                        x, v, "o", color=line.get_color(), mfc=None if r["acceptable"] else "none"
                    )
        for ax in (top, bottom):
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.axvspan(*PAPER_BAND, color="0.85", zorder=0)
            ax.axhline(k, color="0.4", ls="--", lw=1)
            ax.grid(True, which="both", alpha=0.3)
        top.set_title(vehicle)
        top.set_ylabel("effort / reference (worst phase)")
        bottom.set_ylabel("holding error / reference (worst phase)")
        bottom.set_xlabel(f"ρ ({normalisation})")
        top.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_timescale_figure(
    study: Mapping[str, Any], path: str | Path, normalisation: str = "slowest-pole"
) -> Path:
    """Write :func:`timescale_figure` as PNG to ``path`` atomically."""
    return save_figure(timescale_figure(study, normalisation), path)
