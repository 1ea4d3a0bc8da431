"""``odyssey-sim view``: MuJoCo's interactive viewer on the closed loop, hydrodynamics included.

The controller flags are ``run``'s (:func:`odyssey_sim.cli.run.add_controller_flags`); the loop
is :func:`odyssey_sim.viewer.live.view`. It needs a display (X11 or Wayland through GLFW).
Nothing is written.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

from odyssey_sim.cli import common
from odyssey_sim.cli import run as run_cli
from odyssey_sim.errors import InputError

#: ``odyssey_sim.viewer.live.MAX_SPEED`` (pinned by tests/test_viewer.py).
MAX_SPEED = 1000.0


def add_parser(sub: Any) -> None:
    scenarios = ", ".join(common.scenario_names())
    p = sub.add_parser(
        "view",
        help="watch a closed loop live in MuJoCo's viewer (our hydrodynamics)",
        description="Open MuJoCo's interactive viewer on the plant stepped with the project's "
        "hydrodynamics (added mass, damping, buoyancy), in real time or at --speed, with the "
        "thrust vectors and the set-point drawn. Space pauses, the right arrow single-steps "
        "while paused; double-click a body, then Ctrl + right/left drag pushes/twists it "
        "(resisted by the added mass). Without --controller the vehicle floats open loop and "
        "rights itself.",
    )
    p.add_argument(
        "--controller",
        help=f"one of {', '.join(common.controller_names())} or package.module:Class "
        "(default: none, open loop)",
    )
    p.add_argument(
        "--vehicle",
        help=f"{run_cli.VEHICLE_HELP} (default: the controller's, or odyssey4)",
    )
    p.add_argument(
        "--scenario",
        default=None,
        help=f"one of {scenarios} (default: the vehicle's, as for run)",
    )
    p.add_argument(
        "--speed",
        type=common.number("--speed", low=0.0, low_open=True, high=MAX_SPEED),
        default=1.0,
        help="simulated seconds per wall-clock second",
    )
    p.add_argument(
        "--duration",
        type=common.number("--duration", low=0.0, low_open=True),
        help="stop stepping after this much simulated time (s; default: until the window "
        "is closed)",
    )
    p.add_argument(
        "--hold",
        type=common.number("--hold", low=0.0, high=1e6),
        help="with --duration: close the window this many seconds after the end (default: "
        "leave it open)",
    )
    common.add_seed(p, "sensor-noise seed")
    p.add_argument(
        "--spin-up",
        action="store_true",
        help="start the assembly at rest instead of in the controller's steady cycle",
    )
    run_cli.add_controller_flags(p)
    p.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    if args.scenario is not None:
        common.check_scenario(args.scenario)
    if args.controller is not None:
        common.check_controller(args.controller)
    run_cli.load_user_code(args)  # a --controller module first: it may register --vehicle
    options = run_cli.controller_options(args)
    if args.controller is None and options:
        flag = next(f for f, o in run_cli.CONTROLLER_FLAGS.items() if o in options)
        raise InputError(f"{flag} needs --controller", flag)
    if args.hold is not None and args.duration is None:
        raise InputError("--hold needs --duration", "--hold")
    # The CLI sets MUJOCO_GL=disable for the commands that render nothing; the viewer renders
    # through GLFW on the user's display.
    os.environ["MUJOCO_GL"] = "glfw"
    from odyssey_sim.vehicles.catalog import get_vehicle
    from odyssey_sim.viewer.live import view

    vehicle = None
    if args.vehicle is not None:
        try:
            vehicle = get_vehicle(args.vehicle)
        except InputError as exc:
            raise common.reword(exc, {"vehicle": "--vehicle", "name": "--vehicle"}) from None
        if args.controller is not None:
            options["vehicle"] = vehicle
    controller = None
    if args.controller is not None:
        controller = run_cli.build_controller(args.controller, options)
        if args.duration is not None:
            run_cli.check_cycle_fits(options, args.duration)
    shown = vehicle or (controller.vehicle if controller is not None else get_vehicle())
    args.scenario = common.scenario_or_vehicle_default(args.scenario, shown)
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise InputError("the viewer needs a display (DISPLAY is not set)", "DISPLAY")
    result = view(
        controller,
        args.scenario,
        vehicle=vehicle,
        speed=args.speed,
        duration=args.duration,
        hold_s=args.hold,
        seed=args.seed,
        spin_up=args.spin_up,
    )
    print(f"t = {result.time:.3f} s, state [X, Z, theta, Xdot, Zdot, thetadot] = {result.state}")
    return 0
