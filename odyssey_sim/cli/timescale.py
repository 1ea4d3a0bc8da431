"""``odyssey-sim timescale``: allocation vs split-ZOH as the azimuth drive slows.

Runs :func:`odyssey_sim.studies.timescale.timescale_study` over the cores, prints its table and
crossovers, and writes the JSON (``--json``) and the figure (``--figure``) atomically after the
last run. Every input is checked before the first run.
"""

from __future__ import annotations

import argparse
from typing import Any

from odyssey_sim.cli import common
from odyssey_sim.errors import InputError

DEFAULT_VEHICLES = "odyssey4,odyssey4-twin,csad"
DEFAULT_FACTORS = "0.05,0.07,0.1,0.2,0.5,1,5"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "timescale",
        help="the paper's time-scale claim: dp-allocation vs split-zoh as the azimuth rate "
        "limit shrinks",
        description="Rebuild each vehicle with its azimuth rate limits scaled by each factor, "
        "run dp-allocation and split-zoh under a rotating disturbance (several start phases) "
        "and set-point changes in several directions, judge each run against the "
        "ideal-actuator reference (effort, holding error, settling with the dwell), and report "
        "the ratio rho of thruster-loop to vessel-loop rate under several normalisations "
        "(fastest pole, slowest pole, demand rotation) where each controller stops being "
        "acceptable, with its spread over the phases.",
    )
    p.add_argument(
        "--vehicles", default=DEFAULT_VEHICLES, help=f"comma-separated (default {DEFAULT_VEHICLES})"
    )
    p.add_argument(
        "--factors",
        default=DEFAULT_FACTORS,
        help=f"rate-limit factors, comma-separated, each in (0, 1000] (default {DEFAULT_FACTORS})",
    )
    p.add_argument(
        "--phases",
        type=common.integer("--phases", low=1, high=36),
        default=3,
        help="rotating-disturbance start phases, the seeds of the spread (default 3)",
    )
    p.add_argument(
        "--directions",
        type=common.integer("--directions", low=1, high=36),
        default=4,
        help="set-point change directions in the vehicle's plane (default 4)",
    )
    p.add_argument(
        "--duration",
        type=common.number("--duration", low=0.0, low_open=True, high=1e5),
        help="run length (s; default: each scenario's)",
    )
    common.add_workers(p)
    p.add_argument(
        "--json", metavar="PATH", type=common.path_text("--json"), help="write the study here"
    )
    p.add_argument(
        "--figure", metavar="PATH", type=common.path_text("--figure"), help="write a PNG here"
    )
    p.set_defaults(handler=handle)


def preflight(args: argparse.Namespace) -> tuple[list[str], tuple[float, ...]]:
    """(vehicles, factors) once every check that needs no simulation has passed."""
    from odyssey_sim.studies.parallel import check_descriptors
    from odyssey_sim.studies.timescale import VEHICLES, check_factors

    if args.workers is not None:
        check_descriptors(args.workers, name="--workers")
    vehicles = [v.strip() for v in args.vehicles.split(",") if v.strip()]
    if not vehicles or len(set(vehicles)) != len(vehicles):
        raise InputError(
            f"--vehicles must list distinct names, got {args.vehicles!r}", "--vehicles"
        )
    for v in vehicles:
        if v not in VEHICLES:
            raise InputError(
                f"--vehicles must be from {', '.join(VEHICLES)}, got {v!r}", "--vehicles"
            )
    try:
        factors = check_factors([float(f) for f in args.factors.split(",")])
    except ValueError:
        raise InputError(f"--factors must be numbers, got {args.factors!r}", "--factors") from None
    except InputError as exc:
        raise common.reword(exc, {"factors": "--factors"}) from None
    return vehicles, factors


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.io.outputs import OutputSet
    from odyssey_sim.studies.timescale import format_table, timescale_study

    vehicles, factors = preflight(args)
    with OutputSet() as outputs:
        target = outputs.file(args.json, "--json") if args.json else None
        figure = outputs.file(args.figure, "--figure") if args.figure else None
        study = timescale_study(
            vehicles,
            factors,
            n_phases=args.phases,
            n_directions=args.directions,
            duration=args.duration,
            workers=args.workers,
            progress=True,
        )
        if target is not None:
            target.write_json(study)
        if figure is not None:
            from odyssey_sim.io.timescale_plot import save_timescale_figure

            save_timescale_figure(study, figure.staged)
        outputs.commit()
    print(format_table(study))
    if target is not None:
        print(f"study written to {target.target}")
    if figure is not None:
        print(f"figure written to {figure.target}")
    return 1 if any(r["diverged"] for r in study["rows"]) else 0
