"""Constrained thrust allocation: one QP per control step, by back-end (CSAD, six units).

Times :func:`odyssey_sim.linear.allocation.constrained` (the linearised Johansen-style QP:
12 bounded variables, 3 wrench rows) on 200 random wrenches/angles for each solver of
:data:`~odyssey_sim.linear.allocation.SOLVERS`, and reports µs per solve, the ratio to the
fastest and the largest level difference to the active-set solution (robustness: an
iterative solver that stops early shows here). Run: ``python benchmarks/bench_allocation.py``.
"""

from __future__ import annotations

import time

import numpy as np

from odyssey_sim.linear.allocation import SOLVERS, constrained
from odyssey_sim.registry import make_controller


def main(samples: int = 200) -> dict[str, dict[str, float]]:
    c = make_controller("dp-allocation", vehicle="csad")
    P = c.problem
    rng = np.random.default_rng(0)
    cases = [
        (rng.normal(0, 2.0, 3), rng.uniform(-np.pi, np.pi, P.k), rng.uniform(-1, 1, P.k))
        for _ in range(samples)
    ]
    ref = [constrained(P, tau, a, f, 0.02, solver="daqp")[0] for tau, a, f in cases]
    out: dict[str, dict[str, float]] = {}
    for solver in SOLVERS:
        t0 = time.perf_counter()
        levels = [constrained(P, tau, a, f, 0.02, solver=solver)[0] for tau, a, f in cases]
        us = (time.perf_counter() - t0) / samples * 1e6
        err = max(float(np.abs(x - r).max()) for x, r in zip(levels, ref, strict=True))
        out[solver] = {"us_per_solve": us, "max_level_diff_N": err}
    fastest = min(v["us_per_solve"] for v in out.values())
    for solver, v in out.items():
        print(
            f"{solver:6s} {v['us_per_solve']:8.1f} us/solve  x{v['us_per_solve'] / fastest:5.2f}"
            f"  max |level - daqp| {v['max_level_diff_N']:.2e} N"
        )
    return out


if __name__ == "__main__":
    main()
