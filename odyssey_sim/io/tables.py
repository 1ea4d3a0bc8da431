"""Fixed-width text tables printed by the command line.

:func:`format_metrics_table` is the metrics table of ``run`` and ``sweep`` (one row per run, a
settling-time, an overshoot and an IAE column per held DOF); :func:`format_summary` is the report of
``odyssey-sim robustness`` (a :class:`~odyssey_sim.studies.montecarlo.MonteCarloResult`). Pure
formatting: it reads the result's fields and
:meth:`~odyssey_sim.studies.montecarlo.MonteCarloResult.comparison`, computes nothing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from odyssey_sim.closed_loop.metrics import POSE_STATES, acceptable
from odyssey_sim.closed_loop.trajectory import POSE_NAMES
from odyssey_sim.errors import InputError

if TYPE_CHECKING:  # annotation only: io does not import the studies layer at run time
    from odyssey_sim.studies.montecarlo import MonteCarloResult

__all__ = ["format_metrics_table", "format_summary"]


def _fmt(x: float | None, spec: str = ".2f") -> str:
    return "-" if x is None else format(x, spec)


#: Keys every run's metrics must have to be a row of :func:`format_metrics_table`.
METRIC_KEYS: tuple[str, ...] = (
    "controller",
    "cycle_s",
    "peak_thrust_N",
    "thrust_effort_Ns",
    "azimuth_travel_rad",
    "thrust_reversals",
    "diverged",
)


def _check_runs(runs: object) -> Sequence[Mapping[str, object]]:
    """``runs`` if it is a sequence of metrics mappings with :data:`METRIC_KEYS`; InputError
    (parameter ``runs``) naming what is wrong otherwise."""
    if isinstance(runs, (str, bytes, Mapping)) or not isinstance(runs, Sequence):
        raise InputError(
            f"runs must be a sequence of metrics mappings (one per run), got {type(runs).__name__}",
            "runs",
        )
    for i, m in enumerate(runs):
        if not isinstance(m, Mapping):
            raise InputError(f"runs[{i}] must be a metrics mapping, got {type(m).__name__}", "runs")
        missing = [k for k in METRIC_KEYS if k not in m]
        if missing:
            raise InputError(f"runs[{i}] lacks the metrics {', '.join(missing)}", "runs")
        for key in ("settling_time_s", "overshoot"):
            if m.get(key) is not None and not isinstance(m[key], Mapping):
                raise InputError(
                    f"runs[{i}][{key!r}] must be a mapping of DOF -> value, got "
                    f"{type(m[key]).__name__}",
                    "runs",
                )
    return runs


def format_summary(result: MonteCarloResult) -> str:
    """The text summary printed by ``odyssey-sim robustness``."""
    from odyssey_sim.studies.montecarlo import MonteCarloResult

    if not isinstance(result, MonteCarloResult):
        raise InputError(
            f"result must be a MonteCarloResult (run_monte_carlo), got {type(result).__name__}",
            "result",
        )
    lines = [
        f"Monte Carlo: {result.n_samples} samples x {len(result.controllers)} controllers, "
        f"vehicle {result.vehicle!r}, scenario {result.scenario!r}, {result.duration:g} s, "
        f"seed {result.seed}",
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
            f"split-zoh design-time prediction (G = Phi_a - Gamma_a K, {len(c['scale'])}x"
            f"{len(c['scale'])}: the pose, then delay and force-lag states):",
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


def _cell(value: object, spec: str, width: int, none: str = "-") -> str:
    """Format ``value`` to fit ``width`` characters (scientific notation if too wide)."""
    if value is None:
        return none
    text = format(value, spec)
    if len(text) > width and isinstance(value, (int, float)):
        text = format(float(value), f".{max(width - 7, 0)}e")
    return text


_SHORT = {"theta": "th", "phi": "ph", "psi": "ps"}


def _held(runs: Sequence[Mapping[str, object]]) -> list[str]:
    """The DOFs scored in any of ``runs``, in pose order (X, Z, theta for the paper's runs)."""
    seen = {dof for m in runs for dof in m.get("settling_time_s") or {}}  # type: ignore[union-attr]
    return [d for d in POSE_NAMES if d in seen] or list(POSE_STATES)


def format_metrics_table(runs: Sequence[Mapping[str, object]]) -> str:
    """Fixed-width text table, one row per run (a header and a rule first).

    Columns: controller, cycle time (``cont`` for a continuous controller), ``Ts_<dof>``
    settling time (s; ``never`` when not settled within the run, i.e. not in its band for the
    last ``settle_dwell_s``), ``OS_<dof>`` overshoot (fraction of the initial offset) and
    ``IAE_<dof>`` integral of the absolute error (m s or rad s) of every held DOF, peak thrust
    (N), thrust effort (N s), azimuth travel (rad), thrust reversals, diverged, and ``ok``
    (:func:`~odyssey_sim.closed_loop.metrics.acceptable`: no divergence and every held DOF
    settled with the dwell; the reference-free rule, the table runs no reference). A DOF a run
    does not hold shows ``-``; a metrics dict without ``iae`` (written before it existed) shows
    ``-`` in the IAE columns.
    """
    runs = _check_runs(runs)
    dofs = _held(runs)
    columns = (
        [("controller", 20), ("cycle_s", 7)]
        + [(f"Ts_{_SHORT.get(d, d)}", 7) for d in dofs]
        + [(f"OS_{_SHORT.get(d, d)}", 7) for d in dofs]
        + [(f"IAE_{_SHORT.get(d, d)}", 7) for d in dofs]
        + [("peak_N", 8), ("effort_Ns", 10), ("az_rad", 8), ("rev", 7), ("div", 4), ("ok", 3)]
    )
    header = " ".join(
        f"{name:<{w}}" if i == 0 else f"{name:>{w}}" for i, (name, w) in enumerate(columns)
    )
    lines = [header, "-" * len(header)]
    for m in runs:
        ts = m.get("settling_time_s") or {}
        os_ = m.get("overshoot") or {}
        iae = m.get("iae") if isinstance(m.get("iae"), Mapping) else {}
        held = dict.fromkeys(ts)  # type: ignore[arg-type]
        cells = [
            str(m["controller"])[:20],
            _cell(m["cycle_s"], ".2f", 7, "cont"),
            *(_cell(ts.get(d), ".2f", 7, "never" if d in held else "-") for d in dofs),  # type: ignore[union-attr]
            *(_cell(os_.get(d), ".3f", 7) for d in dofs),  # type: ignore[union-attr]
            *(_cell(iae.get(d), ".3f", 7) for d in dofs),  # type: ignore[union-attr]
            _cell(m["peak_thrust_N"], ".1f", 8),
            _cell(m["thrust_effort_Ns"], ".1f", 10),
            _cell(m["azimuth_travel_rad"], ".1f", 8),
            _cell(m["thrust_reversals"], "d", 7),
            "yes" if m["diverged"] else "no",
            "yes" if acceptable(m) else "no",
        ]
        lines.append(
            " ".join(
                f"{c:<{w}}" if i == 0 else f"{c:>{w}}"
                for i, (c, (_, w)) in enumerate(zip(cells, columns, strict=True))
            )
        )
    return "\n".join(lines)
