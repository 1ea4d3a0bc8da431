"""``odyssey-sim vehicles``: the registered vehicles, their azimuth units and fixed thrusters.

``--json`` prints a list with one object per vehicle (:meth:`VehicleSpec.summary
<odyssey_sim.vehicles.spec.VehicleSpec.summary>`): ``name``, ``azimuth_units`` (each ``{name,
thrusters: [...], rate_limit_rad_s, angle_range_rad|null, ...}``), ``fixed_thrusters`` (each
``{name, ...}``; every thruster with ``max_thrust_N`` ahead and ``max_thrust_astern_N``),
``held_dofs``, ``mass_kg`` and more; without it, a table. Needs no MuJoCo.
"""

from __future__ import annotations

import argparse
import json
from typing import Any


def add_parser(sub: Any) -> None:
    veh = sub.add_parser(
        "vehicles",
        help="list the registered vehicles (azimuth units, fixed thrusters)",
        description="List every registered vehicle with its azimuth units (thrusters, rate "
        "limit, angle range) and fixed thrusters.",
    )
    veh.add_argument("--json", action="store_true", help="print one JSON list")
    veh.set_defaults(handler=handle)


def _range(value: object) -> str:
    if value is None:
        return "slip ring"
    low, high = value  # type: ignore[misc]
    return f"[{low:g}, {high:g}] rad"


def _limits(thrusters: list[dict[str, Any]]) -> str:
    """The thrusters' ahead and astern limits, ``"119.682 N ahead, 66.708 N astern"`` (one
    ``/``-separated number per thruster)."""
    ahead = "/".join(f"{t['max_thrust_N']:g}" for t in thrusters)
    astern = "/".join(f"{t['max_thrust_astern_N']:g}" for t in thrusters)
    return f"{ahead} N ahead, {astern} N astern"


def handle(args: argparse.Namespace) -> int:
    from odyssey_sim.vehicles.catalog import get_vehicle, vehicle_names

    summaries = [get_vehicle(name).summary() for name in vehicle_names()]
    if args.json:
        print(json.dumps(summaries))
        return 0
    for s in summaries:
        print(f"{s['name']}: {s['description']}")
        print(f"  mass {s['mass_kg']:g} kg, holds {', '.join(s['held_dofs'])}")  # type: ignore[arg-type]
        opts = " ".join(f"{k}={v}" for k, v in s["default_controller_options"].items())  # type: ignore[union-attr]
        print(
            f"  default scenario {s['default_scenario']}, controller "
            f"{s['default_controller']}{' ' + opts if opts else ''}"
        )
        for u in s["azimuth_units"]:  # type: ignore[union-attr]
            names = ", ".join(t["name"] for t in u["thrusters"])
            print(
                f"  unit {u['name']:<20} {len(u['thrusters'])} thruster(s) [{names}] "
                f"max {_limits(u['thrusters'])}, rate <= {u['rate_limit_rad_s']:.4g} rad/s, "
                f"{_range(u['angle_range_rad'])}"
            )
        for t in s["fixed_thrusters"]:  # type: ignore[union-attr]
            d = ", ".join(f"{c:g}" for c in t["direction"])
            print(f"  fixed {t['name']:<19} max {_limits([t])} along ({d})")
    return 0
