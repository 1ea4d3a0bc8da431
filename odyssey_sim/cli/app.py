"""``odyssey-sim`` command line.

Exit status: 0 ok, 1 divergence or regression, 2 bad input (one line on stderr, no traceback,
nothing half-written).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from odyssey_sim.errors import DivergenceError, InputError
from odyssey_sim.io.outputs import check_writable, write_json_atomic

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


# ---- run ----------------------------------------------------------------------------------
DEFAULT_RRD = "odyssey-run.rrd"

#: CLI flag -> controller option name (only passed when given).
_RUN_OPTIONS = {
    "cycle": "cycle",
    "n": "n",
    "a": "a",
    "b": "b",
    "design": "design",
    "phase": "phase",
    "sweep_amplitude": "sweep_amplitude",
    "width": "width",
    "signum": "signum",
    "lag_compensation": "lag_compensation",
}


def _recording_module() -> Any:
    try:
        from odyssey_sim.io import recording
    except ImportError as exc:
        raise InputError(f"Rerun recording is not available ({exc}); run with --no-rrd") from None
    return recording


def _cmd_run(args: argparse.Namespace) -> int:
    from controllers.registry import make_controller
    from odyssey_sim.closed_loop.metrics import format_metrics_table
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.closed_loop.scenarios import get_scenario

    scenario = get_scenario(args.scenario)
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise InputError(f"--duration must be a number of seconds > 0, got {args.duration!r}")
    if args.seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {args.seed!r}")
    options = {
        opt: getattr(args, flag)
        for flag, opt in _RUN_OPTIONS.items()
        if getattr(args, flag) is not None
    }
    controller = make_controller(args.controller, **options)

    rrd_path = None if args.no_rrd else (DEFAULT_RRD if args.rrd is None else args.rrd)
    recording = _recording_module() if rrd_path is not None else None
    rrd_target = recording.check_writable(rrd_path) if recording is not None else None
    metrics_target = None
    if args.metrics is not None:
        metrics_target = check_writable(args.metrics, "metrics")
        if rrd_target is not None and metrics_target.resolve() == rrd_target.resolve():
            raise InputError(f"--metrics and --rrd name the same file: {metrics_target}")

    result = run_closed_loop(
        controller,
        scenario,
        duration=args.duration,
        seed=args.seed,
        timestep=args.timestep,
        thrust_lag=not args.no_lag,
        log_every=args.log_every,
        spin_up=args.spin_up,
    )
    metrics = dict(result.metrics)
    print(format_metrics_table([metrics]))
    if metrics_target is not None:
        write_json_atomic(metrics_target, metrics)
        print(f"metrics written to {metrics_target}")
    if recording is not None and rrd_target is not None:
        saved = recording.save_recording(
            result.trajectory, rrd_target, model=result.model, properties={"metrics": metrics}
        )
        print(f"recording written to {saved}; open it with: rerun {saved}")
    if result.diverged:
        print("odyssey-sim: the closed loop diverged", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def _add_run_parser(sub: Any) -> None:
    from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP

    run = sub.add_parser(
        "run",
        help="run one closed loop headlessly and print its metrics",
        description="Run one controller against the MuJoCo plant on a scenario, print the "
        f"metrics table, write the metrics JSON (--metrics) and a Rerun recording "
        f"(--rrd, default {DEFAULT_RRD}; view it with `rerun {DEFAULT_RRD}`).",
    )
    run.add_argument(
        "--controller",
        default="split-zoh",
        help="direct-lqr, nonlinear-thruster or split-zoh (default split-zoh)",
    )
    run.add_argument("--cycle", type=float, help="cycle time Δt (s, > 0; default 1.0)")
    run.add_argument("--duration", type=float, help="run length (s; default: the scenario's)")
    run.add_argument("--scenario", default="default", help="scenario name (default: default)")
    run.add_argument("--seed", type=int, default=0, help="sensor-noise seed (default 0)")
    run.add_argument("--metrics", metavar="PATH", help="write the metrics JSON here")
    run.add_argument("--rrd", metavar="PATH", help=f"Rerun recording path (default {DEFAULT_RRD})")
    run.add_argument("--no-rrd", action="store_true", help="do not write a recording")
    run.add_argument("--n", type=int, help="split-zoh: sub-intervals per cycle (>= 1, default 4)")
    run.add_argument("--a", type=float, help="split-zoh: thrust-level weight a (default 1e-4)")
    run.add_argument("--b", type=float, help="split-zoh: thrust-change weight b (default 1e-2)")
    run.add_argument("--design", choices=("exact", "quarter"), help="split-zoh design model")
    run.add_argument("--phase", choices=("centered", "start"), help="split-zoh azimuth phase")
    run.add_argument(
        "--sweep-amplitude", type=float, help="split-zoh: sweep ᾱ cos(2πt/Δt) instead of spinning"
    )
    run.add_argument(
        "--lag-compensation",
        action="store_const",
        const=True,
        default=None,
        help="split-zoh: lock the spin omega*tau behind the design azimuth (not in the paper)",
    )
    run.add_argument("--width", type=float, help="nonlinear-thruster: signum width (rad)")
    run.add_argument("--signum", choices=("clip", "tanh"), help="nonlinear-thruster: smoothing")
    run.add_argument(
        "--timestep", type=float, default=DEFAULT_TIMESTEP, help="physics step (s, default 0.002)"
    )
    run.add_argument("--no-lag", action="store_true", help="switch the thrust lag off")
    run.add_argument(
        "--spin-up",
        action="store_true",
        help="start the assembly at rest instead of in the controller's steady cycle",
    )
    run.add_argument("--log-every", type=int, default=1, help="log every N physics steps")


def _cmd_sweep(args: argparse.Namespace) -> int:
    from odyssey_sim.closed_loop.metrics import acceptable, format_metrics_table
    from odyssey_sim.studies.sweep import parallel_sweep, parse_cycle_range

    cycles = parse_cycle_range(args.cycle)
    if args.seed < 0:
        raise InputError(f"--seed must be a non-negative integer, got {args.seed!r}")
    if args.duration is not None and not (args.duration > 0 and math.isfinite(args.duration)):
        raise InputError(f"--duration must be a number of seconds > 0, got {args.duration!r}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers!r}")
    metrics_target = check_writable(args.metrics, "metrics") if args.metrics else None
    runs = parallel_sweep(
        args.controller,
        cycles,
        scenario=args.scenario,
        duration=args.duration,
        seed=args.seed,
        workers=args.workers,
    )
    print(format_metrics_table(runs))
    ok = [c for c, m in zip(cycles, runs, strict=True) if acceptable(m)]
    print(f"acceptable (all of X, Z, theta settle, no divergence) at Δt = {ok or 'none'}")
    if metrics_target is not None:
        write_json_atomic(metrics_target, runs)
        print(f"metrics written to {metrics_target}")
    return EXIT_FAILURE if any(m["diverged"] for m in runs) else EXIT_OK


def _cmd_figures(args: argparse.Namespace) -> int:
    from odyssey_sim.studies.sweep import make_figures

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers!r}")
    for path in make_figures(args.out, workers=args.workers):
        print(path)
    return EXIT_OK


def _add_study_parsers(sub: Any) -> None:
    sweep = sub.add_parser(
        "sweep",
        help="one closed loop per cycle time, in parallel over the cores",
        description="Run a controller over a range of cycle times Δt (one process per core) and "
        "print the metrics table and where it stays acceptable.",
    )
    sweep.add_argument("--controller", default="split-zoh", help="controller name")
    sweep.add_argument(
        "--cycle", default="0.6:1.6:0.1", help="cycle times: start:stop:step (inclusive) or a,b,c"
    )
    sweep.add_argument("--scenario", default="default", help="scenario name")
    sweep.add_argument("--duration", type=float, help="run length (s)")
    sweep.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    sweep.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    sweep.add_argument("--metrics", metavar="PATH", help="write the list of metrics as JSON")
    fig = sub.add_parser(
        "figures",
        help="the paper's Figs. 2, 3, 4 and the cycle sweep as PNG (+ .rrd per run)",
        description="Re-run the paper's figure cases and write fig2.png, fig3.png, fig4.png, "
        "cycle_sweep.png and a Rerun recording per closed-loop run into --out.",
    )
    fig.add_argument("--out", default="figures", help="output folder (default: figures)")
    fig.add_argument("--workers", type=int, help="worker processes for the sweep")


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "linearize": _cmd_linearize,
    "run": _cmd_run,
    "sweep": _cmd_sweep,
    "figures": _cmd_figures,
}

#: Modules that add their own subcommand: each has ``add_subcommand(sub)``, which calls
#: ``sub.add_parser(...)`` and ``set_defaults(handler=fn)`` with ``fn(args) -> exit status``.
#: They must import their heavy dependencies inside ``fn`` (``--help`` stays fast).
SUBCOMMAND_MODULES: tuple[str, ...] = (
    "odyssey_sim.studies.regression",
    "odyssey_sim.studies.montecarlo",
)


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
    _add_run_parser(sub)
    _add_study_parsers(sub)
    for module in SUBCOMMAND_MODULES:
        importlib.import_module(module).add_subcommand(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        handler = getattr(args, "handler", None) or COMMANDS[args.command]
        with warnings.catch_warnings():
            # numerical libraries' RuntimeWarnings (overflow in a rejected design, ...) would
            # break the one-line error contract; real failures surface as exceptions
            warnings.simplefilter("ignore", RuntimeWarning)
            return handler(args)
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
