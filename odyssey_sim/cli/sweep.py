"""``odyssey-sim sweep``: one closed loop per cycle time, in parallel over the cores.

All inputs, every controller design and the study's size are checked before the first run;
the metrics JSON is written atomically after the last one.
"""

from __future__ import annotations

import argparse
from typing import Any

from odyssey_sim.cli import common
from odyssey_sim.cli import run as run_cli


def add_parser(sub: Any) -> None:
    from odyssey_sim.studies.sweep import MAX_SWEEP_POINTS

    sweep = sub.add_parser(
        "sweep",
        help="one closed loop per cycle time, in parallel over the cores",
        description="Run a controller over a range of cycle times Δt (one process per core) and "
        "print the metrics table and where it stays acceptable.",
    )
    sweep.add_argument(
        "--controller",
        default="split-zoh",
        help="a cyclic controller: nonlinear-thruster or split-zoh",
    )
    sweep.add_argument(
        "--cycle",
        default="0.6:1.6:0.1",
        help="cycle times (s): start:stop:step (stop inclusive) or a,b,c; each within the "
        f"controller's --cycle bounds and the run length, at most {MAX_SWEEP_POINTS} of them",
    )
    sweep.add_argument(
        "--scenario",
        default=None,
        help=f"one of {', '.join(common.scenario_names())} (default: the vehicle's, see "
        "`odyssey-sim vehicles`: default for odyssey4, surface-dp for csad)",
    )
    sweep.add_argument(
        "--duration",
        type=common.number("--duration", low=0.0, low_open=True),
        help="run length (s; default: the scenario's)",
    )
    run_cli.add_vehicle_flag(sweep)
    # the run command's controller flags (--lag-in-design, --n, ...) but its --cycle: here a range
    run_cli.add_controller_flags(sweep, exclude=("cycle",))
    common.add_seed(sweep, "sensor-noise seed")
    common.add_workers(sweep)
    sweep.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on the Dask cluster whose scheduler is at ADDRESS (tcp://host:port), or "
        "'local' for a Dask LocalCluster here; default: this machine's process pool",
    )
    sweep.add_argument(
        "--metrics",
        metavar="PATH",
        type=common.path_text("--metrics"),
        help="write the list of metrics as JSON",
    )
    sweep.set_defaults(handler=handle)


def preflight(args: argparse.Namespace) -> tuple[list[float], float]:
    """(cycle times, duration) once every check that needs no simulation has passed."""
    from odyssey_sim.cli.run import build_controller, check_cycle_fits, check_period
    from odyssey_sim.closed_loop.scenarios import get_scenario
    from odyssey_sim.studies.parallel import check_descriptors
    from odyssey_sim.studies.sweep import parse_cycle_range

    common.check_controller(args.controller)
    run_cli.load_user_code(args)
    if args.workers is not None:
        check_descriptors(args.workers, dask=args.scheduler == "local", name="--workers")
    args.scenario = common.scenario_or_vehicle_default(args.scenario, args.vehicle)
    cycles = parse_cycle_range(args.cycle, name="--cycle")
    duration = (
        args.duration if args.duration is not None else get_scenario(args.scenario).duration_s
    )
    steps = common.run_steps(duration, common.DEFAULT_TIMESTEP)
    common.study_steps(len(cycles), steps, "sweep --cycle x --duration")
    for cycle in cycles:
        # the cycle's bounds are its config's (checked as each design is built), the fit in
        # the run and the period rule the run command's: one owner each
        options = {"cycle": cycle, **_options(args)}
        controller = build_controller(args.controller, options, vehicle=args.vehicle)
        check_cycle_fits(options, duration)
        check_period(controller, common.DEFAULT_TIMESTEP)
    return cycles, duration


def _options(args: argparse.Namespace) -> dict[str, Any]:
    """The controller options given as flags (and the vehicle, when not the default)."""
    from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE

    options = run_cli.controller_options(args)
    if args.vehicle != DEFAULT_VEHICLE:
        options["vehicle"] = args.vehicle
    return options


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.closed_loop.metrics import acceptable
    from odyssey_sim.io.outputs import OutputSet
    from odyssey_sim.io.tables import format_metrics_table
    from odyssey_sim.studies.parallel import studies_scheduler
    from odyssey_sim.studies.sweep import parallel_sweep

    cycles, duration = preflight(args)
    with OutputSet() as outputs, studies_scheduler(args.scheduler, "--scheduler"):
        metrics = outputs.file(args.metrics, "--metrics") if args.metrics else None
        runs = parallel_sweep(
            args.controller,
            cycles,
            scenario=args.scenario,
            options=_options(args),
            duration=duration,
            seed=args.seed,
            workers=args.workers,
        )
        if metrics is not None:
            metrics.write_json(runs)
        outputs.commit()
    print(format_metrics_table(runs))
    ok = [c for c, m in zip(cycles, runs, strict=True) if acceptable(m)]
    print(f"acceptable (every held DOF settles, no divergence) at Δt = {ok or 'none'}")
    if metrics is not None:
        print(f"metrics written to {metrics.target}")
    return 1 if any(m["diverged"] for m in runs) else 0
