"""Fixed-width text tables printed by the command line.

:func:`format_summary` is the report of ``odyssey-sim robustness`` (a
:class:`~odyssey_sim.studies.montecarlo.MonteCarloResult`). Pure formatting: it reads the
result's fields and :meth:`~odyssey_sim.studies.montecarlo.MonteCarloResult.comparison`,
computes nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from odyssey_sim.closed_loop.metrics import POSE_STATES

if TYPE_CHECKING:  # annotation only: io does not import the studies layer at run time
    from odyssey_sim.studies.montecarlo import MonteCarloResult

__all__ = ["format_summary"]


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


def format_summary(result: MonteCarloResult) -> str:
    """The text summary printed by ``odyssey-sim robustness``."""
    lines = [
        f"Monte Carlo: {result.n_samples} samples x {len(result.controllers)} controllers, "
        f"scenario {result.scenario!r}, {result.duration:g} s, seed {result.seed}",
        "settling time (s) over settled runs: median [p10, p90] (n settled)",
        f"{'controller':<20} {'ok':>6} {'div':>6}  "
        + "  ".join(f"{'Ts_' + s:<24}" for s in POSE_STATES)
        + "  worst",
    ]
    lines.append("-" * len(lines[-1]))
    for name in result.controllers:
        s = result.summaries[name]
        cells = []
        for st in POSE_STATES:
            d = s.settling[st]
            cells.append(
                f"{_fmt(d['median'], '.1f')} [{_fmt(d['p10'], '.1f')}, {_fmt(d['p90'], '.1f')}]"
                f" ({d['n_settled']})"
            )
        lines.append(
            f"{name:<20} {s.fraction_acceptable:>6.0%} {s.fraction_diverged:>6.0%}  "
            + "  ".join(f"{c:<24}" for c in cells)
            + f"  #{s.worst_index}"
        )
    for name in result.controllers:
        s = result.summaries[name]
        smp = result.samples[s.worst_index]
        facts = ", ".join(f"{k}={v:.2f}" for k, v in smp.factors)
        lines.append(
            f"worst {name}: sample #{smp.index}: {facts}, thrust_gain={smp.thrust_gain:.3f}, "
            f"tau={smp.thrust_time_constant:.3f} s"
        )
    comp = result.comparison()
    if "split-zoh" in comp:
        c = comp["split-zoh"]
        lines += [
            "split-zoh design-time prediction (G = Phi_a - Gamma_a K, 7x7 with delay state):",
            f"  stability radius raw r = {c['radius_raw']:.3e}, scaled r~ = "
            f"{c['radius_scaled']:.3f} (S = diag(1/s), s = "
            + ", ".join(f"{v:.3g}" for v in c["scale"])
            + ")",
            f"  ||dG|| raw median {c['dG_norm_raw']['median']:.3e} "
            f"[{c['dG_norm_raw']['min']:.3e}, {c['dG_norm_raw']['max']:.3e}], scaled median "
            f"{c['dG_norm_scaled']['median']:.3f} "
            f"[{c['dG_norm_scaled']['min']:.3f}, {c['dG_norm_scaled']['max']:.3f}]",
            f"  inside guaranteed ball: raw {c['fraction_inside_ball_raw']:.0%}, scaled "
            f"{c['fraction_inside_ball_scaled']:.0%};  G_p Schur stable "
            f"{c['fraction_Gp_schur_stable']:.0%} (max|eig| up to "
            f"{c['spectral_radius_Gp']['max']:.3f})",
        ]
        if "fraction_mc_acceptable" in c:
            lines.append(
                f"  MuJoCo: acceptable {c['fraction_mc_acceptable']:.0%}, not diverged "
                f"{c['fraction_mc_not_diverged']:.0%}"
            )
        if result.split_zoh_sensitivity is not None:
            worst = sorted(
                (
                    (max(v["low"]["dG_norm_scaled"], v["high"]["dG_norm_scaled"]), k)
                    for k, v in result.split_zoh_sensitivity.items()
                ),
                reverse=True,
            )
            lines.append(
                "  one at a time, largest scaled ||dG|| at a range end: "
                + ", ".join(f"{k} {v:.3f}" for v, k in worst[:5])
            )
    if "direct-lqr" in comp:
        c = comp["direct-lqr"]
        pm = ", ".join(_fmt(v, ".1f") for v in c["phase_margin_deg"])
        dgm = ", ".join(_fmt(v, ".1f") for v in c["disk_gain_margin_db"])
        lines += [
            "direct-lqr design-time margins (continuous, loop at a time, u_U / u_V):",
            f"  phase margin {pm} deg, disk gain margin +-{dgm} dB, ||S||inf "
            f"{_fmt(c['sensitivity_peak'], '.3f')}; A_p - B_p K Hurwitz "
            f"{c['fraction_hurwitz']:.0%} (max Re eig up to "
            f"{c['max_real_eig_perturbed']['max']:.3f} rad/s)",
        ]
        if "fraction_mc_acceptable" in c:
            lines.append(
                f"  MuJoCo: acceptable {c['fraction_mc_acceptable']:.0%}, not diverged "
                f"{c['fraction_mc_not_diverged']:.0%}"
            )
    return "\n".join(lines)
