"""``odyssey-sim robustness``: the Monte Carlo over parameter uncertainty
(:mod:`odyssey_sim.studies.montecarlo`) next to the design-time robustness figures.

Sizes are bounded (``--samples``, the run length, the study's total physics steps) and every
input is checked before the first sample is drawn; an error inside a worker comes back as the
same one-line error. The JSON is written atomically after the study.
"""

from __future__ import annotations

import argparse
from typing import Any

from odyssey_sim.cli import common
from odyssey_sim.cli import run as run_cli
from odyssey_sim.errors import InputError


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "robustness",
        help="Monte Carlo over parameter uncertainty vs the design-time robustness figures",
        description="Run each controller (designed on nominal parameters) on plants with "
        "perturbed added masses, damping, BG, thrust gain and force lag, in parallel over the "
        "cores; print the fraction of acceptable / diverged runs, the settling-time spread, "
        "the worst sample, and compare with split-zoh's stability radius and direct-lqr's "
        "loop margins. Exit 0 (diverged samples are a finding, not an error).",
    )
    p.add_argument(
        "--controllers",
        # transit-lqr steers a fin-and-propeller vehicle (REMUS 100), which the uncertainty
        # model does not perturb
        default=",".join(n for n in common.controller_names() if n != "transit-lqr"),
        help="comma-separated controller names (default: every registered one but transit-lqr)",
    )
    p.add_argument(
        "--samples",
        type=common.integer("--samples", low=1, high=common.MAX_SAMPLES),
        default=40,
        help="parameter samples",
    )
    common.add_seed(p, "sampling seed (also the sensor-noise seed)")
    p.add_argument(
        "--duration",
        type=common.number("--duration", low=0.0, low_open=True),
        default=30.0,
        help="run length (s)",
    )
    p.add_argument(
        "--scenario", default="default", help=f"one of {', '.join(common.scenario_names())}"
    )
    common.add_workers(p)
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on the Dask cluster whose scheduler is at ADDRESS (tcp://host:port), or "
        "'local' for a Dask LocalCluster here; default: this machine's process pool",
    )
    p.add_argument(
        "--vehicle",
        default="odyssey4",
        help="odyssey4 or odyssey4-twin: a vehicle built from the Odyssey IV parameters the "
        "uncertainty model perturbs, or one your --controllers module registers with them; "
        "package.module:function is accepted and refused unless so built (default: odyssey4)",
    )
    # the run command's controller flags (e.g. --lag-in-design), each for the controllers
    # that take it
    run_cli.add_controller_flags(p)
    p.add_argument(
        "--estimator",
        choices=("truth", "kalman"),
        default="truth",
        help="what every controller sees (as in run)",
    )
    p.add_argument(
        "--json",
        metavar="PATH",
        type=common.path_text("--json"),
        help="write the full result as JSON (atomically)",
    )
    p.set_defaults(handler=handle)


def preflight(args: argparse.Namespace) -> list[str]:
    """The controller names, once every check that needs no simulation has passed."""
    from odyssey_sim.studies.uncertainty import check_vehicle

    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if not names:
        raise InputError(
            f"--controllers must list one or more of {', '.join(common.controller_names())}; "
            f"got {args.controllers!r}",
            "--controllers",
        )
    for name in names:
        common.check_controller(name, "--controllers")
    if len(set(names)) != len(names):
        raise InputError(
            f"--controllers must not repeat a name, got {args.controllers!r}", "--controllers"
        )
    run_cli.load_user_code(args, names, "--controllers")
    if args.workers is not None:
        from odyssey_sim.studies.parallel import check_descriptors

        check_descriptors(args.workers, dask=args.scheduler == "local", name="--workers")
    common.check_scenario(args.scenario)
    try:
        check_vehicle(args.vehicle)
    except InputError as exc:
        raise exc.for_flag("--vehicle") from None
    options = controller_options(args, names)  # a flag no listed controller takes: refused
    for name in names:  # a controller that cannot be designed for the vehicle: refused here
        run_cli.build_controller(name, options[name], vehicle=args.vehicle)
    steps = common.run_steps(args.duration, common.DEFAULT_TIMESTEP)
    common.study_steps(args.samples * len(names), steps, "robustness --samples x --duration")
    return names


def controller_options(args: argparse.Namespace, names: list[str]) -> dict[str, dict[str, Any]]:
    """``{controller: {option: value}}``: every given controller flag goes to the listed
    controllers that take it; a flag none of them takes is an error naming it."""
    from odyssey_sim.registry import controller_options as accepted_options

    given = run_cli.controller_options(args)
    accepted = {n: {getattr(o, "name", o) for o in accepted_options(n)} for n in names}
    for flag, opt in run_cli.CONTROLLER_FLAGS.items():
        if opt in given and not any(opt in accepted[n] for n in names):
            raise InputError(
                f"{flag} is not an option of any of --controllers {','.join(names)}", flag
            )
    return {n: {k: v for k, v in given.items() if k in accepted[n]} for n in names}


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.io.outputs import OutputSet
    from odyssey_sim.io.tables import format_summary
    from odyssey_sim.studies import montecarlo as mc
    from odyssey_sim.studies.parallel import studies_scheduler

    names = preflight(args)
    with OutputSet() as outputs, studies_scheduler(args.scheduler, "--scheduler"):
        target = outputs.file(args.json, "--json") if args.json else None
        result = mc.run_monte_carlo(
            names,
            args.samples,
            args.seed,
            scenario=args.scenario,
            duration=args.duration,
            workers=args.workers,
            progress=True,
            options=controller_options(args, names),
            estimator=args.estimator,
            vehicle=args.vehicle,
        )
        if target is not None:
            target.write_json(result.to_json())
        outputs.commit()
    print(format_summary(result))
    if target is not None:
        print(f"results written to {target.target}")
    return 0
