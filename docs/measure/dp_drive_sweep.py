"""Section 14 numbers: dp-allocation over a drive sweep and over the QP's trust region.

Each vehicle runs its default scenario with every unit's rate limit multiplied by ``f``
(:func:`odyssey_sim.studies.timescale.slowed`); the table prints the settling time of every
held DOF (s, ``never`` if it does not settle) and the effort (N s).

    python docs/measure/dp_drive_sweep.py                        # the default trust region
    python docs/measure/dp_drive_sweep.py --trust-region 3.1416  # none (the defect)
"""

from __future__ import annotations

import argparse

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.linear.allocation import TRUST_REGION_RAD
from odyssey_sim.registry import make_controller
from odyssey_sim.studies.timescale import slowed
from odyssey_sim.vehicles.catalog import get_vehicle


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", default="odyssey4,odyssey4-twin,csad")
    parser.add_argument("--factors", default="0.5,1,5,50")
    parser.add_argument("--trust-region", type=float, default=TRUST_REGION_RAD)
    args = parser.parse_args()
    for name in args.vehicles.split(","):
        scenario = get_vehicle(name).default_scenario
        for factor in (float(f) for f in args.factors.split(",")):
            ctrl = make_controller(
                "dp-allocation", vehicle=slowed(name, factor), trust_region=args.trust_region
            )
            metrics = run_closed_loop(ctrl, scenario).metrics
            settle = " / ".join(
                "never" if t is None else f"{t:.2f}" for t in metrics["settling_time_s"].values()
            )
            print(
                f"{name:14s} f={factor:<5g} settling {settle:24s} "
                f"effort {metrics['thrust_effort_Ns']:.1f} N s",
                flush=True,
            )


if __name__ == "__main__":
    main()
