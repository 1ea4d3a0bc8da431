"""``odyssey-sim run``: one closed loop headlessly, its metrics table, JSON and recording.

Every input is checked before the run starts (names, ranges, the number of physics steps and
logged rows, the output paths); the metrics JSON and the recording are staged and renamed
into place together at the end (:class:`odyssey_sim.io.outputs.OutputSet`), so a failed or
interrupted run leaves neither.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

from odyssey_sim.cli import common
from odyssey_sim.errors import InputError

DEFAULT_RRD = "odyssey-run.rrd"
#: Default and highest ``--record-hz`` (Hz): ``odyssey_sim.closed_loop.build.DEFAULT_RECORD_HZ``
#: and ``MAX_RECORD_HZ`` (= the recording writer's ``DEFAULT_MAX_RATE_HZ``), written here so
#: that ``--help`` imports no MuJoCo or Rerun; ``tests/test_record_rate.py`` keeps them equal.
DEFAULT_RECORD_HZ = 50.0
MAX_RECORD_HZ = 1e6
#: Runs longer than this many physics steps show a progress bar (~2 s of simulation).
PROGRESS_MIN_STEPS = 500_000

METRICS_HELP = (
    "Metrics table columns: Ts_<dof> = settling time (s) of each held DOF into its band (2 % "
    "of the initial offset, at least 1 cm or 0.1 deg), counted only if it then stays inside "
    "for the dwell, the last 10 % of the run (never/null otherwise); OS_<dof> overshoot; "
    "IAE_<dof> integral of |error| (m s or rad s); peak thrust (N), thrust effort (N s), "
    "azimuth travel (rad), thrust reversals, diverged, ok. The --metrics JSON adds "
    "settle_dwell_s, ise, final_error and holding_rms."
)


# ---- controller options, derived from the controllers' config dataclasses ------------------------
#: ``--vehicle`` help: what it accepts (every command that takes it).
VEHICLE_HELP = (
    "a registered vehicle (see `odyssey-sim vehicles`) or package.module:function, a function "
    "of your own module returning a VehicleSpec"
)


def add_vehicle_flag(parser: argparse.ArgumentParser) -> None:
    """``--vehicle NAME``: the vehicle the controller is designed for and the plant. Checked in
    the handler (:func:`load_user_code`), after a ``--controller module:Class`` is imported (a
    user's module may register the vehicle)."""
    from odyssey_sim.vehicles.catalog import DEFAULT_VEHICLE, vehicle_names

    parser.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        help=f"{VEHICLE_HELP}; registered: {', '.join(vehicle_names())}",
    )


def load_user_code(
    args: argparse.Namespace, controllers: list[str] | None = None, flag: str = "--controller"
) -> None:
    """Import every user's ``module:Class`` controller first (its module may register
    vehicles), then resolve ``--vehicle`` (a ``module:function`` is called here): errors are
    worded with the flags (InputError for a name that does not resolve, UserCodeError for
    user code that failed)."""
    from odyssey_sim.registry import controller_class
    from odyssey_sim.vehicles.catalog import get_vehicle

    names = controllers if controllers is not None else [getattr(args, "controller", None)]
    for name in names:
        if isinstance(name, str) and ":" in name:
            try:
                controller_class(name)
            except InputError as exc:
                raise common.reword(exc, {"controller": flag}) from None
    vehicle = getattr(args, "vehicle", None)
    if vehicle is not None:
        try:
            get_vehicle(vehicle)
        except InputError as exc:
            raise common.reword(exc, {"vehicle": "--vehicle", "name": "--vehicle"}) from None


def _option_specs() -> dict[str, tuple[Any, dict[str, Any]]]:
    """``{option name: (OptionSpec, {controller: its default})}`` over every registered
    controller (light: :mod:`odyssey_sim.controllers.configs`, no controller module is imported)."""
    from odyssey_sim.registry import controller_options as options_of
    from odyssey_sim.registry import list_controllers

    table: dict[str, tuple[Any, dict[str, Any]]] = {}
    for name in list_controllers():
        for spec in options_of(name):
            table.setdefault(spec.name, (spec, {}))[1][name] = spec.default
    return table


def _default_text(defaults: dict[str, Any]) -> str:
    """``default X``, or each controller's when they differ."""
    shown = {n: "derived" if d is None else d for n, d in defaults.items()}
    if len(set(map(str, shown.values()))) == 1:
        return f"default {next(iter(shown.values()))}"
    return "defaults " + ", ".join(f"{n} {d}" for n, d in shown.items())


#: CLI flag -> controller option name, for every option of every registered controller.
CONTROLLER_FLAGS: dict[str, str] = {spec.flag: name for name, (spec, _) in _option_specs().items()}


def _flag_type(spec: Any) -> Callable[[str], Any]:
    """argparse ``type`` of a numeric controller option: the text as the option's number type
    (an int option's ``2.5`` as a float), else the text itself. The config checks the value,
    once, from its ``option()`` metadata (bounds, integer, finite), and the error is worded with
    the flag by :func:`build_controller`; the bounds are not checked here a second time."""
    kinds = (int, float) if spec.kind is int else (float,)

    def parse(text: str) -> Any:
        for kind in kinds:
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    parse.__name__ = spec.kind.__name__
    return parse


def add_controller_flags(parser: argparse.ArgumentParser, exclude: tuple[str, ...] = ()) -> None:
    """One flag per controller option (the fields of the registered controllers' configs),
    with the controllers that take it, its help and its default; a flag is passed to the
    controller only when given. ``--set NAME=VALUE`` sets any other option by name (a user's
    ``package.module:Class`` controller's included)."""
    g = parser.add_argument_group("controller options (each for the controllers named)")
    for spec, defaults in _option_specs().values():
        if spec.name in exclude:  # e.g. sweep's own --cycle range
            continue
        text = f"{', '.join(defaults)}: {spec.help} ({_default_text(defaults)})"
        if spec.kind is bool:
            g.add_argument(spec.flag, action="store_const", const=True, default=None, help=text)
        elif spec.choices:
            g.add_argument(spec.flag, choices=spec.choices, help=text)
        elif spec.kind is str:
            g.add_argument(spec.flag, help=text)
        else:
            g.add_argument(spec.flag, type=_flag_type(spec), help=text)
    parser.set_defaults(controller_flags_excluded=tuple(exclude))
    g.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set controller option NAME (a config field) to VALUE (a number, true/false or a "
        "word); repeatable",
    )


def controller_options(args: argparse.Namespace) -> dict[str, Any]:
    """``{option: value}`` of the controller flags the user gave (and of ``--set``)."""
    excluded = getattr(args, "controller_flags_excluded", ())
    given = {
        opt: getattr(args, flag[2:].replace("-", "_"))
        for flag, opt in CONTROLLER_FLAGS.items()
        if opt not in excluded and getattr(args, flag[2:].replace("-", "_"), None) is not None
    }
    for item in getattr(args, "set", None) or []:
        name, sep, text = item.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or not name.isidentifier():
            raise InputError(f"--set must be NAME=VALUE, got {item!r}", "--set")
        if name in given:
            raise InputError(f"--set {name} repeats an option already given", "--set")
        given[name] = _set_value(text.strip())
    return given


def _set_value(text: str) -> Any:
    """``--set`` values: true/false, an int, a float, else the word itself."""
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def build_controller(name: str, options: dict[str, Any], vehicle: Any = None) -> Any:
    """``make_controller(name, **options)`` with errors worded in flags.

    An option the controller does not take is refused here, naming the flag and the flags the
    controller does take.
    """
    from odyssey_sim.registry import controller_config, make_controller

    if ":" not in name:
        common.check_controller(name)
    try:
        accepted = [f.name for f in dataclasses.fields(controller_config(name))]
    except InputError as exc:
        raise common.reword(exc, {"controller": "--controller"}) from None
    to_flag = {opt: flag for flag, opt in CONTROLLER_FLAGS.items()}
    for opt in options:
        if opt not in accepted:
            own = [to_flag.get(o, f"--set {o}=") for o in accepted if o != "vehicle"]
            raise InputError(
                f"{to_flag.get(opt, '--set ' + opt)} is not an option of controller {name}; "
                f"its options: {', '.join(own) or 'none'}",
                to_flag.get(opt, "--set"),
            )
    if vehicle is not None:
        options = {**options, "vehicle": vehicle}
    try:
        if ":" in name:  # a user's class: an exception or sys.exit building it is exit 3
            from odyssey_sim.usercode import call_user

            return call_user(f"controller {name!r}", "__init__", make_controller, name, **options)
        return make_controller(name, **options)
    except InputError as exc:
        raise common.reword(exc, {**to_flag, "vehicle": "--vehicle"}) from None


def check_period(controller: Any, timestep: float) -> None:
    """The runner's period rule (:func:`odyssey_sim.closed_loop.runner.update_period`, its one
    owner: a discrete design's period must be at least the physics step, a continuous-time
    law is sampled every step), checked before the run and worded with the flags."""
    from odyssey_sim.closed_loop.runner import update_period

    try:
        update_period(controller, timestep)
    except InputError as exc:
        raise InputError(f"--cycle / --n / --timestep {timestep:g} s: {exc}", "--cycle") from None


def check_cycle_fits(options: dict[str, Any], duration: float) -> None:
    """At least one cycle in the run: ``--cycle`` must not exceed the run length (the run's
    rule; the cycle's own bounds are its config's, checked when the controller is built)."""
    cycle = options.get("cycle")
    if cycle is not None and cycle > duration:
        raise InputError(
            f"--cycle must be a finite number in (0, {duration:g}] (at least one cycle in the "
            f"{duration:g} s run), got {cycle:g}",
            "--cycle",
        )


# ---- live streaming flags (--connect / --serve) ------------------------------------------------
#: Rerun's default viewer address (= odyssey_sim.io.recording.live.DEFAULT_CONNECT_URL; a test
#: keeps them equal; written here so that ``--help`` imports no Rerun).
LIVE_URL = "rerun+http://127.0.0.1:9876/proxy"
LIVE_PORT = 9876
LIVE_FLAGS = {"connect": "--connect", "serve_port": "--serve-port"}


def add_live_flags(parser: argparse.ArgumentParser) -> None:
    """``--connect [URL]``, ``--serve``, ``--serve-port``, ``--serve-seconds``."""
    g = parser.add_argument_group("live streaming to a Rerun viewer (as the run goes)")
    g.add_argument(
        "--connect",
        nargs="?",
        const=LIVE_URL,
        metavar="URL",
        help=f"stream the run to a running Rerun viewer or server (start one with `rerun`); "
        f"URL default {LIVE_URL}",
    )
    g.add_argument(
        "--serve",
        action="store_true",
        help="serve the run from a gRPC server on 127.0.0.1 (the URL is printed; watch it with "
        "`rerun --connect URL`); it keeps serving after the run until Ctrl-C or --serve-seconds",
    )
    g.add_argument(
        "--serve-port",
        type=common.integer("--serve-port", low=1, high=65535),
        help=f"--serve: port (default {LIVE_PORT})",
    )
    g.add_argument(
        "--serve-seconds",
        type=common.number("--serve-seconds", low=0.0, high=1e6),
        help="--serve: keep serving this many seconds after the run, then exit (default: until "
        "Ctrl-C)",
    )


def check_live(args: argparse.Namespace) -> None:
    """Flag combinations, the --connect URL (something must answer there) and the port."""
    connect, serve = getattr(args, "connect", None), getattr(args, "serve", False)
    if connect is not None and serve:
        raise InputError(
            "--connect and --serve exclude each other: stream to a running viewer (--connect) "
            "or serve the run from here (--serve)",
            "--connect",
        )
    for flag in ("serve_port", "serve_seconds"):
        if getattr(args, flag, None) is not None and not serve:
            raise InputError(f"--{flag.replace('_', '-')} needs --serve", f"--{flag}")
    if connect is None and not serve:
        return
    from odyssey_sim.io.recording import live

    try:
        if connect is not None:
            live.check_connect_url(connect)
        else:
            live.check_serve_port(args.serve_port or LIVE_PORT)
    except InputError as exc:
        raise common.reword(exc, LIVE_FLAGS) from None


@contextlib.contextmanager
def open_live(args: argparse.Namespace, controller: Any) -> Iterator[Any]:
    """A :class:`~odyssey_sim.io.recording.live.LiveStream` for --connect/--serve, else None;
    closed (the server stopped) on the way out."""
    if getattr(args, "connect", None) is None and not getattr(args, "serve", False):
        yield None
        return
    from odyssey_sim.io.recording import live
    from odyssey_sim.vehicles.catalog import get_vehicle

    name = getattr(args, "vehicle", None)
    try:
        stream = live.LiveStream(
            get_vehicle(name) if name else controller.vehicle,
            ideal_wrench=controller.uses_ideal_wrench,
            connect=args.connect,
            serve=args.serve,
            serve_port=args.serve_port or LIVE_PORT,
            max_rate_hz=getattr(args, "record_hz", DEFAULT_RECORD_HZ),
        )
    except InputError as exc:
        raise common.reword(exc, LIVE_FLAGS) from None
    if args.serve:
        print(f"live: serving {stream.url} (watch with: {stream.watch_command()})", flush=True)
    else:
        print(f"live: streaming to {stream.url} (the viewer there shows the run)", flush=True)
    try:
        yield stream
    finally:
        stream.close()


def finish_live(args: argparse.Namespace, stream: Any, result: Any, metrics: Any) -> None:
    """End of the live stream; with --serve keep serving (--serve-seconds, or until Ctrl-C,
    which exits 130 as any interrupt does, after the outputs are written)."""
    stream.finish(result.trajectory, {"metrics": metrics})
    if not args.serve:
        return
    wait = args.serve_seconds
    print(
        f"live: serving {stream.url} "
        + ("until Ctrl-C" if wait is None else f"for {wait:g} s more"),
        flush=True,
    )
    end = math.inf if wait is None else time.monotonic() + wait
    while time.monotonic() < end:
        time.sleep(min(0.2, max(0.0, end - time.monotonic())))


# ---- end of the live streaming flags -------------------------------------------------------------


# ---- the command ---------------------------------------------------------------------------------
def add_parser(sub: Any) -> None:
    scenarios = ", ".join(common.scenario_names())
    run = sub.add_parser(
        "run",
        help="run one closed loop headlessly and print its metrics",
        description="Run one controller against the MuJoCo plant on a scenario, print the "
        "metrics table, write the metrics JSON (--metrics) and a Rerun recording "
        f"(--rrd, default {DEFAULT_RRD}; view it with `rerun {DEFAULT_RRD}`). " + METRICS_HELP,
    )
    run.add_argument(
        "--controller",
        help=f"one of {', '.join(common.controller_names())} (default: the vehicle's, see "
        "`odyssey-sim vehicles`: split-zoh for odyssey4, odyssey4-twin and csad, dp-allocation "
        "with integral action for supply, semisub and otter, transit-lqr for remus100)",
    )
    add_vehicle_flag(run)
    run.add_argument(
        "--duration",
        type=common.number("--duration", low=0.0, low_open=True),
        help="run length (s; default: the scenario's, 30 s for the built-in ones)",
    )
    run.add_argument(
        "--scenario",
        help=f"one of {scenarios} (default: the vehicle's, see `odyssey-sim vehicles`: "
        "default for odyssey4 and odyssey4-twin, surface-dp for csad)",
    )
    common.add_seed(run, "sensor-noise seed")
    run.add_argument(
        "--metrics",
        metavar="PATH",
        type=common.path_text("--metrics"),
        help="write the metrics JSON here",
    )
    out = run.add_mutually_exclusive_group()
    out.add_argument(
        "--rrd",
        metavar="PATH",
        type=common.path_text("--rrd"),
        help=f"Rerun recording path (default {DEFAULT_RRD}; none with --connect or --serve "
        "unless given)",
    )
    out.add_argument("--no-rrd", action="store_true", help="do not write a recording")
    add_live_flags(run)
    add_controller_flags(run)
    run.add_argument(
        "--timestep",
        type=common.number("--timestep", low=0.0, low_open=True, high=common.MAX_TIMESTEP_S),
        default=common.DEFAULT_TIMESTEP,
        help="physics step (s)",
    )
    run.add_argument("--no-lag", action="store_true", help="switch the thrust lag off")
    run.add_argument(
        "--spin-up",
        action="store_true",
        help="start the assembly at rest instead of in the controller's steady cycle",
    )
    run.add_argument(
        "--estimator",
        choices=("truth", "kalman"),
        default="truth",
        help="what the controller sees: the true state, or a Kalman filter of the navigation "
        "sensors (depth, IMU, DVL, USBL) on its design model",
    )
    run.add_argument(
        "--compiled",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="step the plant through the numba-compiled loop (default); --no-compiled: the NumPy "
        "reference step, the same run bit for bit, slower",
    )
    run.add_argument(
        "--log-every",
        type=common.integer("--log-every", low=1, high=common.MAX_STEPS),
        default=1,
        help="log every N physics steps",
    )
    run.add_argument(
        "--fault",
        action="append",
        metavar="NAME:KIND@T",
        help="an actuator fault (repeatable): THRUSTER:dead@T (no thrust from T s on, whatever "
        "is commanded; UNIT:dead kills every thruster of the unit) or UNIT:stuck@T (the unit's "
        "drive holds the angle it has at T); see `odyssey-sim vehicles` for the names",
    )
    run.add_argument(
        "--fault-aware",
        action="store_true",
        help="tell the controller of each --fault at its time (dp-allocation drops the failed "
        "actuator from its allocation, split-zoh switches to a design without it)",
    )
    run.add_argument(
        "--record-hz",
        type=record_rate,
        default=DEFAULT_RECORD_HZ,
        metavar="HZ|full",
        help=f"highest rate (Hz) at which the recording (--rrd, --connect, --serve) keeps the "
        f"smooth signals and 3-D poses (default {DEFAULT_RECORD_HZ:g} Hz; 'full' keeps every "
        "logged row; held signals are always lossless; the metrics never depend on it)",
    )
    run.set_defaults(handler=handle)


def record_rate(text: str) -> float | None:
    """``--record-hz``: ``full`` (every logged row: ``None``) or a rate in (0, 1e6] Hz."""
    if text.strip().lower() == "full":
        return None
    return common.number("--record-hz", low=0.0, low_open=True, high=MAX_RECORD_HZ)(text)


def _duration(args: argparse.Namespace) -> float:
    from odyssey_sim.closed_loop.scenarios import get_scenario

    args.scenario = common.scenario_or_vehicle_default(args.scenario, args.vehicle)
    return args.duration if args.duration is not None else get_scenario(args.scenario).duration_s


def preflight(args: argparse.Namespace) -> tuple[Any, float, int]:
    """Every check of ``run`` that needs no simulation: (controller, duration, steps)."""
    load_user_code(args)
    duration = _duration(args)
    steps = common.run_steps(duration, args.timestep, flags="--duration")
    rows = steps // args.log_every + 2
    if rows > common.MAX_LOG_ROWS:
        raise InputError(
            f"--duration {duration:g} s at --timestep {args.timestep:g} s with --log-every "
            f"{args.log_every} logs {rows:.3g} rows; the limit is {common.MAX_LOG_ROWS:.0e} "
            "(raise --log-every)",
            "--log-every",
        )
    options = controller_options(args)
    if args.controller is None:  # the vehicle's own (its options: make_controller)
        from odyssey_sim.vehicles.catalog import get_vehicle

        args.controller = get_vehicle(args.vehicle).default_controller
    common.check_controller(args.controller)
    controller = build_controller(args.controller, options, vehicle=args.vehicle)
    check_cycle_fits(options, duration)
    check_period(controller, args.timestep)
    check_live(args)
    args.faults = check_fault_flags(args, controller, duration)
    return controller, duration, steps


def check_fault_flags(args: argparse.Namespace, controller: Any, duration: float) -> tuple:
    """``--fault`` as faults checked on the controller's vehicle, and ``--fault-aware``."""
    from odyssey_sim.closed_loop.faults import check_faults, parse_fault

    faults = tuple(parse_fault(text, "--fault") for text in args.fault or ())
    if args.fault_aware and not faults:
        raise InputError("--fault-aware needs a --fault to tell the controller of", "--fault-aware")
    if not faults:
        return faults
    check_faults(faults, controller.vehicle, "--fault")
    for f in faults:
        if f.time >= duration:
            raise InputError(
                f"--fault: {f.label} comes after the run's end ({duration:g} s)", "--fault"
            )
    if controller.uses_ideal_wrench:
        raise InputError(
            f"--fault: controller {controller.name!r} commands the ideal body wrench, not the "
            "thrusters or units that fail",
            "--fault",
        )
    if args.fault_aware and not hasattr(controller, "on_fault"):
        raise InputError(
            f"--fault-aware: controller {controller.name!r} cannot be told of a fault",
            "--fault-aware",
        )
    return faults


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.io.outputs import OutputSet

    controller, duration, steps = preflight(args)
    with OutputSet() as outputs:
        rrd = None
        live_only = args.rrd is None and (args.connect is not None or args.serve)
        if not args.no_rrd and not live_only:  # streamed live: a file only when --rrd asks
            rrd = outputs.file(DEFAULT_RRD if args.rrd is None else args.rrd, "--rrd")
        metrics_file = None
        if args.metrics is not None:
            metrics_file = outputs.file(args.metrics, "--metrics")
        with open_live(args, controller) as live:
            return _run(args, controller, duration, steps, outputs, rrd, metrics_file, live)


def _run(args, controller, duration, steps, outputs, rrd, metrics_file, live=None) -> int:  # type: ignore[no-untyped-def]
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.io.tables import format_metrics_table
    from odyssey_sim.studies.parallel import progress_bar

    recording = _recording_module() if rrd is not None else None
    # the runner has no progress hook yet (closed_loop/ is the lead's): a long run shows the
    # bar with its elapsed time from the start, and its count completes when the run does
    with progress_bar(
        math.ceil(duration), "run (simulated s)", enabled=steps >= PROGRESS_MIN_STEPS
    ) as bar:
        result = run_closed_loop(
            controller,
            args.scenario,
            duration=duration,
            seed=args.seed,
            timestep=args.timestep,
            thrust_lag=not args.no_lag,
            log_every=args.log_every,
            spin_up=args.spin_up,
            estimator=args.estimator,
            compiled=args.compiled,
            record_hz=args.record_hz,
            **({"faults": args.faults, "fault_aware": args.fault_aware} if args.faults else {}),
            **({} if live is None else {"observer": live}),  # streamed as it runs
        )
        bar.advance_to(math.ceil(duration))
    metrics = dict(result.metrics)
    if metrics_file is not None:
        metrics_file.write_json(metrics)
    if recording is not None and rrd is not None:
        try:
            recording.save_recording(
                result.trajectory,
                rrd.staged,
                model=result.model,
                properties={"metrics": metrics},
                max_rate_hz=args.record_hz,
            )
        except InputError:
            # its folder was checked before the run: gone now, it was removed during it
            if rrd.staged.parent.is_dir():
                raise
            from odyssey_sim.io.outputs import OutputError

            raise OutputError(
                f"cannot write --rrd {rrd.shown}: its folder was removed during the run; "
                "nothing written"
            ) from None
    outputs.commit()
    print(format_metrics_table([metrics]))
    if metrics_file is not None:
        print(f"metrics written to {metrics_file.target}")
    if rrd is not None:
        print(f"recording written to {rrd.target}; open it with: rerun {rrd.shown}")
    if live is not None:
        finish_live(args, live, result, metrics)
    if result.diverged:
        print("odyssey-sim: the closed loop diverged", file=sys.stderr)
        return 1
    return 0


def _recording_module() -> Any:
    try:
        from odyssey_sim.io import recording
    except ImportError as exc:
        if any(s in str(exc).lower() for s in ("failed to map segment", "cannot allocate memory")):
            from odyssey_sim.errors import ResourceError  # out of memory, not a missing Rerun

            raise ResourceError(f"out of memory loading Rerun ({exc})") from None
        raise InputError(f"Rerun recording is not available ({exc}); run with --no-rrd") from None
    return recording
