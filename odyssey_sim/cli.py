"""``odyssey-sim`` command line.

Exit status: 0 ok, 1 divergence or regression, 2 bad input (one line on stderr, no traceback,
nothing half-written).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence

from odyssey_sim.errors import DivergenceError, InputError

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with bad-input exit status 2 and a one-line message (argparse's default is 2
    too, but it prints the whole usage; we keep the usage line short)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_BAD_INPUT, f"odyssey-sim: error: {message}\n")


def _cmd_linearize(args: argparse.Namespace) -> int:
    import numpy as np

    from odyssey_sim.conventions import INPUT_NAMES, STATE_NAMES
    from odyssey_sim.linear_model import hover_linear_model, transmission_zeros
    from odyssey_sim.linearize import linearize_mujoco, max_relative_difference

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
        return EXIT_OK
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
    return EXIT_OK


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {"linearize": _cmd_linearize}


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="odyssey-sim",
        description="Odyssey IV hovering-control testbed (Hover, linearized hovering control).",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    lin = sub.add_parser(
        "linearize",
        help="analytic vs MuJoCo-identified linear model about hover",
        description="Print the analytic (A, B) about hover and the (A, B) identified by finite "
        "differences of the MuJoCo plant with our hydrodynamics.",
    )
    lin.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except InputError as exc:
        print(f"odyssey-sim: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except DivergenceError as exc:
        print(f"odyssey-sim: diverged: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("odyssey-sim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
