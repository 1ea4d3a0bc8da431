"""``odyssey-sim linearize``: the analytic linear model about hover next to the one identified
by finite differences of the MuJoCo plant, with their largest relative difference."""

from __future__ import annotations

import argparse
import json
from typing import Any


def add_parser(sub: Any) -> None:
    lin = sub.add_parser(
        "linearize",
        help="analytic vs MuJoCo-identified linear model about hover",
        description="Print the analytic (A, B) about hover and the (A, B) identified by finite "
        "differences of the MuJoCo plant with our hydrodynamics.",
    )
    lin.add_argument("--json", action="store_true", help="print one JSON object")
    lin.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    import numpy as np

    from odyssey_sim.conventions import INPUT_NAMES, STATE_NAMES
    from odyssey_sim.linear.model import hover_linear_model, transmission_zeros
    from odyssey_sim.plant.identification import linearize_mujoco, max_relative_difference

    analytic = hover_linear_model()
    identified = linearize_mujoco()
    result = {
        "state": list(STATE_NAMES),
        "inputs": list(INPUT_NAMES),
        "analytic": {"A": analytic.A.tolist(), "B": analytic.B.tolist()},
        "mujoco": {"A": identified.A.tolist(), "B": identified.B.tolist()},
        "max_rel_diff": {
            "A": max_relative_difference(analytic.A, identified.A),
            "B": max_relative_difference(analytic.B, identified.B),
        },
    }
    if args.json:
        print(json.dumps(result))
        return 0
    np.set_printoptions(precision=5, suppress=True, linewidth=120)
    print("state:", ", ".join(STATE_NAMES), "| inputs:", ", ".join(INPUT_NAMES))
    print("analytic A =\n", analytic.A, "\nanalytic B =\n", analytic.B)
    print("MuJoCo   A =\n", identified.A, "\nMuJoCo   B =\n", identified.B)
    print(
        f"max relative difference: A {result['max_rel_diff']['A']:.2e}, "
        f"B {result['max_rel_diff']['B']:.2e}"
    )
    print("open-loop poles:", np.round(np.linalg.eigvals(analytic.A), 4))
    print("transmission zeros [u_U,u_V] -> [X,Z]:", np.round(transmission_zeros(analytic), 4))
    return 0
