"""``odyssey-sim linearize``: the analytic linear model about hover next to the one identified
by finite differences of the MuJoCo plant, with their largest relative difference, and the
design model the controllers use.

Both the analytic and the identified model are the plant's derivative at rest (its damping
the hull's physical linear part); the design model replaces that damping by the
describing-function equivalent of the drag (``damping="design"``, odyssey_sim.linear.model),
so it differs from both by exactly that, and is printed for comparison.

A vehicle that cannot hover (no thruster, no ideal wrench: it steers with control fins and
moves on its propellers, REMUS 100) is linearized about its cruise trim instead
(:func:`~odyssey_sim.plant.identification.linearize_transit`, the model ``transit-lqr``
designs on). There is no analytic model about cruise (``odyssey_sim.linear.model`` is about
hover), so ``analytic``, ``design`` and ``max_rel_diff``'s entries are ``null`` and the
comparison made is another: the identified model's prediction of a small step of each fin
(:data:`STEP_DEG` for :data:`STEP_S`) against the plant's own response
(:func:`~odyssey_sim.plant.identification.transit_step_response`), the largest error over the
fin's plane of motion relative to the plant's largest deviation there (``step_check``)."""

from __future__ import annotations

import argparse
import json
from typing import Any

from odyssey_sim.cli import run as run_cli

#: The fin step of the cruise check (deg) and its length (s): small enough that the plant's
#: quadratic cross-flow drag stays below the linear terms (docs/vehicles.md, REMUS 100).
STEP_DEG = 0.25
STEP_S = 1.0
#: The states of each plane of motion a fin acts in (``TRANSIT_STATES`` names).
_PLANES = {"vertical": ("w", "q", "theta", "Z"), "horizontal": ("v", "r", "psi")}


def add_parser(sub: Any) -> None:
    lin = sub.add_parser(
        "linearize",
        help="analytic vs MuJoCo-identified linear model about hover (or cruise)",
        description="Print the analytic (A, B) about hover and the (A, B) identified by finite "
        "differences of the MuJoCo plant with our hydrodynamics (both at rest: the plant's "
        "linear damping), and the design model's A (drag as its describing-function "
        "equivalent). A vehicle that cannot hover (fins and propellers only, e.g. remus100) "
        "is linearized about its cruise trim instead: the identified (A, B) with the trim "
        "(speed, rpm, fin angles), checked against the plant's response to a small step of "
        "each fin (there is no analytic model about cruise).",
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
        if not (vehicle.control_fins and vehicle.propellers):
            from odyssey_sim.errors import InputError

            raise InputError(
                f"--vehicle {vehicle.name}: it has no thruster and no fins and propellers to "
                "cruise on: nothing to linearize about",
                "--vehicle",
            )
        return _cruise(vehicle, args.json)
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
        "about": "hover",
        "comparison": "analytic vs identified (A, B) about hover",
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


def cruise_report(vehicle: Any) -> dict[str, Any]:
    """The ``linearize --json`` object of a vehicle that cannot hover: the identified (A, B)
    about its cruise trim, the trim, and the fin-step check (module docstring)."""
    import math

    import numpy as np

    from odyssey_sim.plant.identification import (
        TRANSIT_STATES,
        linearize_transit,
        transit_step_response,
        transit_trim_residual,
    )

    rpm = min(p.max_rpm for p in vehicle.propellers)  # transit-lqr's default shaft speed
    identified, speed = linearize_transit(vehicle, rpm, speed_guess=2.0)
    residual = transit_trim_residual(vehicle, rpm, speed)
    checks = {}
    for fin in vehicle.control_fins:
        axis = fin.lift_axis
        plane = "vertical" if abs(axis[2]) > abs(axis[1]) else "horizontal"
        t, plant, linear = transit_step_response(
            vehicle, identified, speed, rpm, fin.name, math.radians(STEP_DEG), STEP_S
        )
        errors = {}
        for name in _PLANES[plane]:
            i = TRANSIT_STATES.index(name)
            peak = float(np.max(np.abs(plant[:, i])))
            errors[name] = float(np.max(np.abs(plant[:, i] - linear[:, i]))) / peak
        end = {n: float(plant[-1, TRANSIT_STATES.index(n)]) for n in _PLANES[plane]}
        checks[fin.name] = {
            "angle_deg": STEP_DEG,
            "duration_s": STEP_S,
            "plane": plane,
            "rel_error": errors,
            "max_rel_error": max(errors.values()),
            "plant_end": end,
        }
    return {
        "vehicle": vehicle.name,
        "about": "cruise",
        "comparison": (
            "no analytic model about cruise: the identified (A, B) about the cruise trim, "
            f"checked against the plant's response to a {STEP_DEG} deg step of each fin for "
            f"{STEP_S} s (largest error in the fin's plane / the plant's largest deviation)"
        ),
        "state": list(TRANSIT_STATES),
        "inputs": list(identified.input_names),
        "trim": {
            "speed_m_s": speed,
            "rpm": rpm,
            "fins_rad": {f.name: 0.0 for f in vehicle.control_fins},
            "residual": dict(zip(TRANSIT_STATES, map(float, residual), strict=True)),
        },
        "analytic": None,
        "mujoco": {"A": identified.A.tolist(), "B": identified.B.tolist()},
        "design": None,
        "max_rel_diff": {"A": None, "B": None},
        "step_check": checks,
    }


def _cruise(vehicle: Any, as_json: bool) -> int:
    """``linearize`` of a vehicle that cannot hover (module docstring)."""
    import numpy as np

    result = cruise_report(vehicle)
    if as_json:
        print(json.dumps(result))
        return 0
    trim = result["trim"]
    np.set_printoptions(precision=5, suppress=True, linewidth=120)
    print(f"{vehicle.name} cannot hover: linearized about its cruise trim")
    fins = ", ".join(f"{n} {v:g} rad" for n, v in trim["fins_rad"].items())
    print(f"trim: u = {trim['speed_m_s']:.4f} m/s at {trim['rpm']:g} rpm, fins {fins}")
    left = {k: v for k, v in trim["residual"].items() if abs(v) > 1e-9}
    print(
        "untrimmed at the trim (d/dt):",
        ", ".join(f"{k} {v:.3g}" for k, v in left.items()) or "nothing",
    )
    print("state:", ", ".join(result["state"]), "| inputs:", ", ".join(result["inputs"]))
    print("MuJoCo   A =\n", np.array(result["mujoco"]["A"]))
    print("MuJoCo   B =\n", np.array(result["mujoco"]["B"]))
    print("open-loop poles at cruise:", np.round(np.linalg.eigvals(result["mujoco"]["A"]), 4))
    print("comparison:", result["comparison"])
    for name, check in result["step_check"].items():
        errs = ", ".join(f"{k} {v:.1e}" for k, v in check["rel_error"].items())
        print(f"  {name} ({check['plane']} plane): max {check['max_rel_error']:.1e} ({errs})")
    return 0
