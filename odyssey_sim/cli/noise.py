"""``odyssey-sim noise``: predicted (design) vs measured (MuJoCo) noise and disturbance rejection.

Prints the predicted and measured standard deviations of every held DOF at the sample instants
(``X, Z, θ`` on odyssey4; ``X, Y, ψ`` on csad; ``--vehicle`` takes any registered vehicle or
``module:function``), their ratio, the closed-loop bandwidth and the disturbance-to-position
sensitivity (:mod:`odyssey_sim.studies.noise`); with ``--estimator kalman`` also the
estimation error of ``X, Z, θ`` (measured, the filter's own std, predicted). ``--json`` writes
them (keys ``predicted_std``, ``measured_std`` — each keyed by held DOF, m or rad —
``bandwidth_rad_s``, ``disturbance_std_N``, ``vehicle``, ``dofs``, ``estimation_error_std``,
...) and ``--figure`` the PNG, both atomically after the study.
"""

from __future__ import annotations

import argparse
import math
import warnings
from typing import Any

from odyssey_sim.cli import common

#: Fewest measured samples for which the ratio is reported without a warning. The standard
#: deviation estimated from N independent samples has a relative standard error of about
#: 1/sqrt(2 N): 5 % at N = 200 (the closed loop's samples are correlated, so the true error is
#: larger); with the 14 samples of a 45 s run at a 1 s cycle it is 19 % or more, as large as
#: the effects the ratio is meant to show.
MIN_SAMPLES = 200


def sample_warning(samples: int, period_s: float, transient_s: float) -> str | None:
    """The one-line warning for a measurement of ``samples`` samples, or ``None``."""
    if samples >= MIN_SAMPLES:
        return None
    error = 1.0 / math.sqrt(2.0 * max(samples, 1))
    needed = transient_s + MIN_SAMPLES * period_s
    return (
        f"noise: only {samples} samples measured, so each measured std (and ratio) is uncertain "
        f"by about {error:.0%} or more (1/sqrt(2N), more for correlated samples); use at least "
        f"{MIN_SAMPLES} samples (5 %): --duration {math.ceil(needed):d} or more"
    )


def add_parser(sub: Any) -> None:
    from odyssey_sim.cli import run as run_cli

    p = sub.add_parser(
        "noise",
        help="predicted vs measured noise and disturbance rejection (std of every held DOF)",
        description="Predict the stationary standard deviation of every held DOF at the sample "
        "instants from the design (discrete Lyapunov equation of the closed loop with the "
        "estimator) under the scenario's sensor noise and a white body-force disturbance, then "
        "measure it on a long MuJoCo run with that disturbance. Exit 0.",
    )
    p.add_argument(
        "--controller",
        help="controller name (default: the vehicle's, see `odyssey-sim vehicles`: split-zoh for "
        "odyssey4, odyssey4-twin and csad, dp-allocation for supply, semisub and otter, "
        "transit-lqr for remus100)",
    )
    run_cli.add_vehicle_flag(p)
    p.add_argument(
        "--estimator", default="truth", choices=("truth", "kalman"), help="what the controller sees"
    )
    p.add_argument(
        "--duration",
        type=common.number("--duration", low=40.0, high=1e5),
        default=600.0,
        help="measured run length (s; the first 30 s are dropped)",
    )
    p.add_argument(
        "--disturbance",
        type=common.number("--disturbance", low=0.0, high=1e7),
        default=None,
        help="body-force disturbance std per axis (N), held per control sample (default: "
        "1/60 of the vehicle's total thrust: 5 N on odyssey4, 0.15 N on csad)",
    )
    p.add_argument(
        "--scenario",
        default="noisy",
        help=f"state noise for --estimator truth; one of {', '.join(common.scenario_names())}",
    )
    p.add_argument(
        "--lag-in-design",
        action="store_true",
        help="split-zoh: the thrust lag as a state of the lifted design model",
    )
    common.add_seed(p, "disturbance and sensor-noise seed")
    p.add_argument("--json", metavar="PATH", type=common.path_text("--json"), help="JSON output")
    p.add_argument("--figure", metavar="PATH", type=common.path_text("--figure"), help="PNG output")
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.cli import run as run_cli
    from odyssey_sim.io.outputs import OutputSet
    from odyssey_sim.studies.noise import ROTATIONS, TRANSIENT_S, noise_study

    if args.controller is not None:
        common.check_controller(args.controller)
    common.check_scenario(args.scenario)
    run_cli.load_user_code(args)
    if args.controller is None:
        from odyssey_sim.vehicles.catalog import get_vehicle

        args.controller = get_vehicle(args.vehicle).default_controller
    options = {"lag_in_design": True} if args.lag_in_design else None
    # built (and its failures reported in flags) before the run
    controller: Any = run_cli.build_controller(args.controller, options or {}, args.vehicle)
    with OutputSet() as outputs:
        json_out = outputs.file(args.json, "--json") if args.json else None
        fig_out = outputs.file(args.figure, "--figure") if args.figure else None
        result = noise_study(
            controller,
            args.estimator,
            scenario=args.scenario,
            duration=args.duration,
            disturbance_std=args.disturbance,
            seed=args.seed,
        )
        if json_out is not None:
            json_out.write_json(result.to_json())
        if fig_out is not None:
            import matplotlib.pyplot as plt

            from odyssey_sim.io.noise_figure import noise_figure

            fig = noise_figure(result)
            fig.savefig(fig_out.staged, dpi=120, format="png")
            plt.close(fig)
        outputs.commit()
    warning = sample_warning(result.samples, result.period_s, TRANSIENT_S)
    if warning is not None:
        warnings.warn(warning, stacklevel=1)
    print(
        f"{result.controller} on {result.vehicle} / {result.estimator}: disturbance "
        f"{result.disturbance_std_N:g} N, {result.samples} samples every {result.period_s:g} s"
    )
    for d in result.dofs:
        unit = "rad" if d in ROTATIONS else "m"
        print(
            f"  {d:<5} predicted {result.predicted_std[d]:.4g} {unit}  measured "
            f"{result.measured_std[d]:.4g} {unit}  "
            + ("not excited" if math.isnan(result.ratio[d]) else f"ratio {result.ratio[d]:.3f}")
        )
    if result.estimation is not None:
        e = result.estimation
        for d in e["measured"]:
            unit = "rad" if d in ROTATIONS else "m"
            pred = e.get("predicted", {}).get(d, float("nan"))
            print(
                f"  estimation error {d:<5} measured {e['measured'][d]:.4g} {unit}  filter "
                f"{e['filter'][d]:.4g} {unit}  ratio {e['measured'][d] / e['filter'][d]:.3f}  "
                f"predicted {pred:.4g} {unit}"
            )
    sens = result.sensitivity_m_per_N
    per_n = ", ".join(f"{d} {v:.3g} m/N" for d, v in sens.items())
    print(f"  bandwidth {result.bandwidth_rad_s:.3g} rad/s; sensitivity {per_n}")
    for out in (json_out, fig_out):
        if out is not None:
            print(f"written to {out.target}")
    return 0
