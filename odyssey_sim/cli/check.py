"""``odyssey-sim check``: the golden-baseline regression check (studies.regression).

Prints only the drifting rows and a summary line (every row with ``--verbose``); exit 0 when
every metric is within its tolerance, 1 on any regression, 2 on bad input. ``--update``
rewrites the selected baselines all or nothing (a rewritten file keeps its mode).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from odyssey_sim.cli import common


def add_parser(sub: Any) -> None:
    from odyssey_sim.studies.regression import CASES, DEFAULT_BASELINE_DIR

    parser = sub.add_parser(
        "check",
        help="regression check: recompute the golden-baseline cases, print the drifts",
        description="Recompute every case of the regression matrix (in parallel over the "
        "cores), compare each metric with its golden baseline <case>.json within its tolerance "
        "(chosen from measured variation: physics step 1 ms vs 2 ms, logging every 2nd step) "
        "and print the metrics that drift (all with --verbose) and a summary. Exit 0 if all "
        "within tolerance, 1 on any regression, 2 on bad input. --update rewrites the "
        "baselines and their tolerances deliberately.",
    )
    parser.add_argument(
        "--baseline",
        metavar="DIR",
        type=common.path_text("--baseline"),
        help=f"baseline folder (default: {DEFAULT_BASELINE_DIR})",
    )
    parser.add_argument(
        "--update",
        action="store_true",
        help="re-run the cases with their variants and rewrite the baselines (all or nothing)",
    )
    parser.add_argument(
        "--case",
        nargs="+",
        action="extend",
        metavar="NAME",
        help="only these cases (default: all of " + ", ".join(c.name for c in CASES) + ")",
    )
    parser.add_argument(
        "--verbose", action="store_true", help="print every compared metric, not only drifts"
    )
    common.add_workers(parser)
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on the Dask cluster whose scheduler is at ADDRESS (tcp://host:port), or "
        "'local' for a Dask LocalCluster here; default: this machine's process pool",
    )
    parser.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.studies.parallel import studies_scheduler
    from odyssey_sim.studies.regression import (
        DEFAULT_BASELINE_DIR,
        format_drift_table,
        run_check,
        select_cases,
        update_baselines,
    )

    cases = select_cases(args.case)
    directory = Path(args.baseline) if args.baseline is not None else DEFAULT_BASELINE_DIR
    if args.update:
        with studies_scheduler(args.scheduler):
            written, warnings = update_baselines(directory, cases, workers=args.workers)
        for w in warnings:
            print(f"warning: {w}", file=sys.stderr)
        for file in written:
            print(f"baseline written: {file}")
        return 0
    with studies_scheduler(args.scheduler):
        rows = run_check(directory, cases, workers=args.workers)
    bad = [r for r in rows if not r.ok]
    shown = rows if args.verbose else bad
    if shown:
        print(format_drift_table(shown))
    if bad:
        names = ", ".join(f"{r.case}:{r.metric}" for r in bad)
        print(f"REGRESSION: {len(bad)} of {len(rows)} metrics out of tolerance: {names}")
        return 1
    print(f"all {len(rows)} metrics of {len(cases)} cases within tolerance ({directory})")
    return 0
