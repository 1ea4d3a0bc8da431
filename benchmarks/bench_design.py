"""Benchmark: split-ZOH design chain for the vehicle-sized problem.

6 states (X, Z, theta and rates) + 1 delay state = 7 states, 4 split-ZOH inputs (quarter axes,
eq. 6). The plant is a representative 3-DOF hover model built from :mod:`odyssey_sim.params`
(mass + added mass, linear damping, pitch restoring, thrust at the assembly); it is for timing
only, not the project's analytic linear model. Timed chain: split_zoh -> thrust-change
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

from odyssey_sim import design, discretize
from odyssey_sim.params import DEFAULT_PARAMS
from odyssey_sim.robustness import stability_radius


def vehicle_like_model() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B_c, B_s)``: 3-DOF (surge, heave, pitch) hover model, thrust ``(cos α, sin α)``."""
    p = DEFAULT_PARAMS
    idx = [0, 2, 4]  # u, w, q
    M = (p.rigid_body_mass_matrix() + p.added_mass_matrix())[np.ix_(idx, idx)]
    D = p.linear_damping_matrix()[np.ix_(idx, idx)]
    Kr = np.diag([0.0, 0.0, p.restoring_stiffness_pitch()])
    Minv = np.linalg.inv(M)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = -Minv @ Kr
    A[3:, 3:] = -Minv @ D
    # force (cos α, sin α) in body (x, z) at the assembly (x_a, z_a): moment about y
    xa, za = p.assembly_x, p.assembly_z
    T = np.array([[1.0, 0.0], [0.0, 1.0], [za, -xa]])
    Bf = np.zeros((6, 2))
    Bf[3:] = Minv @ T
    return A, Bf[:, [0]], Bf[:, [1]]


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
