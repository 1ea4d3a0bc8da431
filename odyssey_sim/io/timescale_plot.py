"""The time-scale study's figure: holding error and settling against the bandwidth ratio ρ.

One column per vehicle of :func:`odyssey_sim.studies.timescale.timescale_study`; top row the
largest ``holding_rms`` of the held DOFs in current (m or rad, log scale), bottom row the
slowest settling time (s; never-settled points drawn at the run length, hollow); one line per
controller, the paper's "three to five" band shaded.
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


def _worst(values: Mapping[str, float | None] | None) -> float | None:
    if not values or any(v is None for v in values.values()):
        return None
    return max(float(v) for v in values.values())  # type: ignore[arg-type]


def timescale_figure(study: Mapping[str, Any]) -> matplotlib.figure.Figure:
    """The figure of a study's rows (module docstring)."""
    rows = study["rows"]
    vehicles = list(dict.fromkeys(r["vehicle"] for r in rows))
    fig, axes = plt.subplots(2, len(vehicles), figsize=(5 * len(vehicles), 6), squeeze=False)
    for col, vehicle in enumerate(vehicles):
        top, bottom = axes[0, col], axes[1, col]
        mine = [r for r in rows if r["vehicle"] == vehicle]
        for ctrl in dict.fromkeys(r["controller"] for r in mine):
            pts = sorted((r for r in mine if r["controller"] == ctrl), key=lambda r: r["ratio"])
            rho = [r["ratio"] for r in pts]
            rms = [_worst(r["holding_rms_current"]) for r in pts]
            top.plot(rho, [float("nan") if v is None else v for v in rms], "o-", label=ctrl)
            ts = [_worst(r["settling_time_s"]) for r in pts]
            line = bottom.plot(rho, [float("nan") if v is None else v for v in ts], "o-")[0]
            never = [x for x, v in zip(rho, ts, strict=True) if v is None]
            if never:
                cap = max((v for v in ts if v is not None), default=1.0)
                bottom.plot(never, [cap] * len(never), "o", mfc="none", color=line.get_color())
        for ax in (top, bottom):
            ax.set_xscale("log")
            ax.axvspan(*PAPER_BAND, color="0.85", zorder=0)
            ax.grid(True, which="both", alpha=0.3)
        top.set_yscale("log")
        top.set_title(vehicle)
        top.set_ylabel("worst holding RMS in current")
        bottom.set_ylabel("slowest settling (s)")
        bottom.set_xlabel("ρ = thruster-loop / vessel-loop bandwidth")
        top.legend(fontsize=8)
    fig.tight_layout()
    return fig


def save_timescale_figure(study: Mapping[str, Any], path: str | Path) -> Path:
    """Write :func:`timescale_figure` as PNG to ``path`` atomically."""
    return save_figure(timescale_figure(study), path)
