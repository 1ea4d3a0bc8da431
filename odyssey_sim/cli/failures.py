"""``odyssey-sim failures``: the single-failure table of one vehicle.

Runs :func:`odyssey_sim.studies.failures.failure_study` over the cores (each thruster dead,
each unit stuck, at a fixed time after settling; split-zoh and dp-allocation, told of the
failure and not), prints the Markdown table and writes the JSON (``--json``) atomically after
the last run. Every input is checked before the first run.
"""

from __future__ import annotations

import argparse
from typing import Any

from odyssey_sim.cli import common
from odyssey_sim.errors import InputError

DEFAULT_VEHICLE = "odyssey4-twin"
_VEHICLES = ("odyssey4", "odyssey4-twin", "csad")  # = studies.failures.VEHICLE_SCENARIOS


def add_parser(sub: Any) -> None:
    p = sub.add_parser(
        "failures",
        help="single-failure criterion: which controllers ride through each single actuator "
        "failure",
        description="On the vehicle's study scenario, fail each thruster (dead) and each "
        "azimuth unit (stuck at its angle) in turn at a fixed time after settling, and run "
        "split-zoh and dp-allocation told of the failure (fault-aware: a redesign / an "
        "allocation without it) and not told. A cell rides through when every held DOF stays "
        "in the holding band after the failure; it shows the post-failure holding RMS.",
    )
    p.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        help=f"one of {', '.join(_VEHICLES)} (default {DEFAULT_VEHICLE})",
    )
    common.add_workers(p)
    p.add_argument(
        "--json", metavar="PATH", type=common.path_text("--json"), help="write the study here"
    )
    p.set_defaults(handler=handle)


def preflight(args: argparse.Namespace) -> None:
    """Every check that needs no simulation."""
    from odyssey_sim.studies.failures import VEHICLE_SCENARIOS
    from odyssey_sim.studies.parallel import check_descriptors

    if args.vehicle not in VEHICLE_SCENARIOS:
        raise InputError(
            f"--vehicle must be one of {', '.join(VEHICLE_SCENARIOS)}, got {args.vehicle!r}",
            "--vehicle",
        )
    if args.workers is not None:
        check_descriptors(args.workers, name="--workers")


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.io.outputs import OutputSet
    from odyssey_sim.studies.failures import failure_study, format_table

    preflight(args)
    with OutputSet() as outputs:
        target = outputs.file(args.json, "--json") if args.json else None
        study = failure_study(args.vehicle, workers=args.workers, progress=True)
        if target is not None:
            target.write_json(study)
        outputs.commit()
    print(format_table(study))
    if target is not None:
        print(f"study written to {target.target}")
    return 0
