"""``odyssey-sim linearize``: the analytic linear model about hover next to the one identified
by finite differences of the MuJoCo plant, with their largest relative difference, and the
design model the controllers use.

Both the analytic and the identified model are the plant's derivative at rest (its damping
the hull's physical linear part); the design model replaces that damping by the
describing-function equivalent of the drag (``damping="design"``, odyssey_sim.linear.model),
so it differs from both by exactly that, and is printed for comparison."""

from __future__ import annotations

import argparse
import json
from typing import Any

from odyssey_sim.cli import run as run_cli


def add_parser(sub: Any) -> None:
    lin = sub.add_parser(
        "linearize",
        help="analytic vs MuJoCo-identified linear model about hover",
        description="Print the analytic (A, B) about hover and the (A, B) identified by finite "
        "differences of the MuJoCo plant with our hydrodynamics (both at rest: the plant's "
        "linear damping), and the design model's A (drag as its describing-function "
        "equivalent).",
    )
    lin.add_argument("--json", action="store_true", help="print one JSON object")
    run_cli.add_vehicle_flag(lin)
    lin.set_defaults(handler=handle)


def handle(args: argparse.Namespace) -> int:
    import numpy as np

    from odyssey_sim.conventions import INPUT_NAMES, STATE_NAMES
    from odyssey_sim.linear.model import (
        dof_linear_model,
        dof_thruster_input,
        hover_linear_model,
        transmission_zeros,
    )
    from odyssey_sim.plant.identification import (
        linearize_mujoco,
        linearize_mujoco_dofs,
        max_relative_difference,
    )
    from odyssey_sim.vehicles.catalog import get_vehicle

    run_cli.load_user_code(args)
    vehicle = get_vehicle(args.vehicle)
    if not vehicle.all_thrusters and vehicle.ideal_wrench is None:
        from odyssey_sim.errors import InputError

        raise InputError(
            f"--vehicle {vehicle.name}: linearize is about hover, and {vehicle.name} has no "
            "thruster (its fins and propeller make no force at rest: it cannot hover)",
            "--vehicle",
        )
    paper = tuple(vehicle.held_dofs) == ("X", "Z", "theta") and vehicle.ideal_wrench is not None
    if paper:  # the paper's model: the ideal force (u_U, u_V) at the assembly as inputs
        analytic = hover_linear_model(vehicle, damping="plant")
        design = hover_linear_model(vehicle)
        identified = linearize_mujoco(vehicle)
        states, inputs = list(STATE_NAMES), list(INPUT_NAMES)
    else:  # the held DOFs (a surface vessel's X, Y, psi), every thruster at angle 0 as inputs
        model = dof_linear_model(vehicle, damping="plant")
        analytic = type(model)(A=model.A, B=dof_thruster_input(vehicle))
        design = type(model)(A=dof_linear_model(vehicle).A, B=analytic.B)
        identified = linearize_mujoco_dofs(vehicle)
        dofs = list(vehicle.held_dofs)
        states = dofs + [f"{d}dot" for d in dofs]
        inputs = [t.name for t in vehicle.all_thrusters]
    result = {
        "vehicle": vehicle.name,
        "state": states,
        "inputs": inputs,
        "analytic": {"A": analytic.A.tolist(), "B": analytic.B.tolist()},
        "mujoco": {"A": identified.A.tolist(), "B": identified.B.tolist()},
        "design": {"A": design.A.tolist(), "B": design.B.tolist()},
        "max_rel_diff": {
            "A": max_relative_difference(analytic.A, identified.A),
            "B": max_relative_difference(analytic.B, identified.B),
        },
    }
    if args.json:
        print(json.dumps(result))
        return 0
    np.set_printoptions(precision=5, suppress=True, linewidth=120)
    print("state:", ", ".join(states), "| inputs:", ", ".join(inputs))
    print("analytic A =\n", analytic.A, "\nanalytic B =\n", analytic.B)
    print("MuJoCo   A =\n", identified.A, "\nMuJoCo   B =\n", identified.B)
    print(
        f"max relative difference: A {result['max_rel_diff']['A']:.2e}, "
        f"B {result['max_rel_diff']['B']:.2e}"
    )
    print("open-loop poles at rest:", np.round(np.linalg.eigvals(analytic.A), 4))
    print("design model A =\n", design.A)
    print("design model poles:", np.round(np.linalg.eigvals(design.A), 4))
    if paper:
        zeros = np.round(transmission_zeros(design), 4)
        print("transmission zeros [u_U,u_V] -> [X,Z]:", zeros)
    return 0
