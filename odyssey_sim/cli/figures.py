"""``odyssey-sim figures``: the paper's Figs. 2, 3, 4 and the cycle-time sweep from real runs.

The output folder and every file in it are checked first; all files are staged and renamed
into place together at the end, so an interrupted or failed run leaves none of them.
"""

from __future__ import annotations

import argparse
from typing import Any

from odyssey_sim.cli import common


def add_parser(sub: Any) -> None:
    fig = sub.add_parser(
        "figures",
        help="the paper's Figs. 2, 3, 4 and the cycle sweep as PNG (+ .rrd per run)",
        description="Re-run the paper's figure cases and write fig2.png, fig3.png, fig4.png, "
        "cycle_sweep.png and a Rerun recording per closed-loop run into --out (all of them "
        "or, on an error or interrupt, none).",
    )
    fig.add_argument(
        "--out",
        default="figures",
        type=common.path_text("--out"),
        help="output folder (created if missing; its parent must exist)",
    )
    common.add_workers(fig)
    fig.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="run on the Dask cluster whose scheduler is at ADDRESS (tcp://host:port), or "
        "'local' for a Dask LocalCluster here; default: this machine's process pool",
    )
    fig.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.studies.parallel import studies_scheduler
    from odyssey_sim.studies.sweep import make_figures

    with studies_scheduler(args.scheduler):
        written = make_figures(args.out, workers=args.workers, what="--out")
    for path in written:
        print(path)
    return 0
