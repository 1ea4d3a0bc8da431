"""``odyssey-sim noise``: predicted (design) vs measured (MuJoCo) noise and disturbance rejection.

Prints the predicted and measured standard deviations of X, Z, θ at the sample instants, their
ratio, the closed-loop bandwidth and the disturbance-to-position sensitivity
(:mod:`odyssey_sim.studies.noise`); ``--json`` writes them (keys ``predicted_std``,
``measured_std`` — each ``{X, Z, theta}`` in m, m, rad — ``bandwidth_rad_s``,
``disturbance_std_N``, ...) and ``--figure`` the PNG, both atomically after the study.
"""

from __future__ import annotations

import argparse
from typing import Any

from odyssey_sim.cli import common


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "noise",
        help="predicted vs measured noise and disturbance rejection (std of X, Z, theta)",
        description="Predict the stationary standard deviation of X, Z and theta at the sample "
        "instants from the design (discrete Lyapunov equation of the closed loop with the "
        "estimator) under the scenario's sensor noise and a white body-force disturbance, then "
        "measure it on a long MuJoCo run with that disturbance. Exit 0.",
    )
    p.add_argument("--controller", default="split-zoh", help="controller name")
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
        type=common.number("--disturbance", low=0.0, high=1e4),
        default=5.0,
        help="body-force disturbance std per axis (N), held per control sample",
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
    from odyssey_sim.io.outputs import OutputSet
    from odyssey_sim.studies.noise import DOFS, noise_study

    common.check_controller(args.controller)
    common.check_scenario(args.scenario)
    with OutputSet() as outputs:
        json_out = outputs.file(args.json, "--json") if args.json else None
        fig_out = outputs.file(args.figure, "--figure") if args.figure else None
        result = noise_study(
            args.controller,
            args.estimator,
            scenario=args.scenario,
            duration=args.duration,
            disturbance_std=args.disturbance,
            seed=args.seed,
            options={"lag_in_design": True} if args.lag_in_design else None,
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
    units = {"X": "m", "Z": "m", "theta": "rad"}
    print(
        f"{result.controller} / {result.estimator}: disturbance {result.disturbance_std_N:g} N, "
        f"{result.samples} samples every {result.period_s:g} s"
    )
    for d in DOFS:
        print(
            f"  {d:<5} predicted {result.predicted_std[d]:.4g} {units[d]}  measured "
            f"{result.measured_std[d]:.4g} {units[d]}  ratio {result.ratio[d]:.3f}"
        )
    sens = result.sensitivity_m_per_N
    print(
        f"  bandwidth {result.bandwidth_rad_s:.3g} rad/s; sensitivity X {sens['X']:.3g} m/N, "
        f"Z {sens['Z']:.3g} m/N"
    )
    for out in (json_out, fig_out):
        if out is not None:
            print(f"written to {out.target}")
    return 0
