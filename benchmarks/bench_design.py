"""Benchmark: split-ZOH design chain for the vehicle-sized problem.

6 states (X, Z, theta and rates) + 1 delay state = 7 states, 4 split-ZOH inputs (quarter axes,
eq. 6). The plant is the project's analytic hover model
(:func:`odyssey_sim.linear.model.hover_linear_model`). Timed chain: split_zoh -> thrust-change
augmentation (eq. 8) -> dlqr -> stability radius. Prints the median (ms) over the repetitions
and one JSON line.

Run: ``.venv/bin/python benchmarks/bench_design.py [--reps 200]``
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from odyssey_sim.linear import design, discretize
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.linear.robustness import stability_radius
from odyssey_sim.vehicles.params import DEFAULT_PARAMS


def vehicle_like_model() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B_c, B_s)`` of the analytic hover model; thrust ``(cos α, sin α)`` at the assembly."""
    model = hover_linear_model(DEFAULT_PARAMS)
    return model.A, model.B[:, [0]], model.B[:, [1]]


def design_chain(A, bc, bs, Q, dt=1.0, a=1e-4, b=1e-2):
    w = discretize.even_widths(dt, 4)
    Phi, Gam = discretize.split_zoh(A, discretize.fixed_direction_inputs(bc, bs, w), w)
    aug = design.thrust_change_penalty(Phi, Gam, Q, a, b)
    res = design.dlqr(aug.Phi, aug.Gamma, aug.Q, aug.R, aug.N)
    return res, stability_radius(res.closed_loop)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=200)
    args = ap.parse_args()
    A, bc, bs = vehicle_like_model()
    Q = np.diag([1e4, 1e4, 1e5, 1e-4, 1e-4, 1e-4])  # paper §4 weights
    design_chain(A, bc, bs, Q)  # warm-up
    times = []
    for _ in range(args.reps):
        t0 = time.perf_counter()
        res, r = design_chain(A, bc, bs, Q)
        times.append(time.perf_counter() - t0)
    med = statistics.median(times) * 1e3
    print(f"split-ZOH design chain (7 states, 4 inputs): median {med:.3f} ms over {args.reps}")
    print(
        json.dumps(
            {
                "benchmark": "design_chain",
                "states": int(res.K.shape[1]),
                "inputs": int(res.K.shape[0]),
                "reps": args.reps,
                "median_ms": med,
                "min_ms": min(times) * 1e3,
                "target_ms": 5.0,
                "stability_radius": r,
                "spectral_radius": float(np.max(np.abs(res.poles))),
            }
        )
    )


if __name__ == "__main__":
    main()
