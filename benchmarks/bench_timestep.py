"""Timestep convergence: every controller at 2, 5, 10, 20 ms against a 1 ms reference run.

For each controller, each MuJoCo integrator of the split step (``euler``, the default, and
``implicitfast``) and each physics step ``dt``, one :func:`run_closed_loop` on scenario
``default`` (``--duration`` s) is compared with the same controller and integrator at 1 ms:

* ``max_state_error`` — ``max_k |x(t_k) - x_ref(t_k)|`` over the rows of the coarse run (their
  times ``k dt`` are rows of the 1 ms run too) and over the paper states scaled by the
  scenario's offsets (``|X|/0.3 m``, ``|Z|/0.3 m``, ``|theta|/5 deg``, rates per second of
  those), i.e. 1.0 = an error as large as the initial offset;
* ``metrics`` — every metric of the run and ``metric_deltas`` its difference from the
  reference (settling times, overshoot, peak thrust, effort, azimuth travel, reversals).

Prints one line per run and one JSON line (``rows``).

    .venv/bin/python benchmarks/bench_timestep.py [--duration 30] [--controllers a,b]
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.registry import make_controller

STEPS = (0.002, 0.005, 0.01, 0.02)
REFERENCE_STEP = 0.001
INTEGRATORS = ("euler", "implicitfast")
CONTROLLERS = ("direct-lqr", "nonlinear-thruster", "split-zoh")
#: Scale of each paper state (the default scenario's offsets, and the same per second).
SCALE = np.array([0.3, 0.3, math.radians(5.0)] * 2)


def _number_deltas(a: object, b: object) -> object:
    """``a - b`` for numbers, recursively for dicts; None where either is None."""
    if isinstance(a, dict) and isinstance(b, dict):
        return {k: _number_deltas(a[k], b.get(k)) for k in a}
    if isinstance(a, bool) or isinstance(b, bool):
        return None
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return a - b
    return None


def compare(controller: str, integrator: str, duration: float) -> list[dict[str, object]]:
    """The rows of one controller and integrator (see the module docstring)."""
    ref = run_closed_loop(
        make_controller(controller),
        "default",
        duration=duration,
        timestep=REFERENCE_STEP,
        integrator=integrator,
    )
    rows = []
    for dt in STEPS:
        run = run_closed_loop(
            make_controller(controller),
            "default",
            duration=duration,
            timestep=dt,
            integrator=integrator,
        )
        traj, rt = run.trajectory, ref.trajectory
        idx = np.rint(traj.t / REFERENCE_STEP).astype(int)
        ok = idx < len(rt)
        err = np.abs(traj.state[ok] - rt.state[idx[ok]]) / SCALE
        rows.append(
            {
                "controller": controller,
                "integrator": integrator,
                "timestep_s": dt,
                "diverged": bool(run.diverged),
                "max_state_error": float(err.max()) if err.size else math.inf,
                "metrics": run.metrics,
                "reference_metrics": ref.metrics,
                "metric_deltas": _number_deltas(run.metrics, ref.metrics),
            }
        )
    return rows


def _fmt(v: object) -> str:
    return "never" if v is None else f"{v:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated s per run")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--integrators", default=",".join(INTEGRATORS))
    args = ap.parse_args()
    rows = []
    for name in args.controllers.split(","):
        for integrator in args.integrators.split(","):
            rows += compare(name, integrator, args.duration)
    print(
        f"{'controller':20s} {'integrator':12s} {'dt ms':>5s} {'max|dx|':>8s} "
        f"{'Ts X':>6s} {'Ts Z':>6s} {'Ts th':>6s} {'ref X':>6s} {'ref Z':>6s} {'ref th':>6s} "
        f"{'peak N':>7s} {'ref':>7s} {'effort':>7s} {'ref':>7s}"
    )
    for r in rows:
        m, ref = r["metrics"], r["reference_metrics"]
        ts, ts0 = m["settling_time_s"], ref["settling_time_s"]
        print(
            f"{r['controller']:20s} {r['integrator']:12s} {r['timestep_s'] * 1e3:5.0f} "
            f"{r['max_state_error']:8.4f} "
            + " ".join(f"{_fmt(ts[k]):>6s}" for k in ("X", "Z", "theta"))
            + " "
            + " ".join(f"{_fmt(ts0[k]):>6s}" for k in ("X", "Z", "theta"))
            + f" {m['peak_thrust_N']:7.1f} {ref['peak_thrust_N']:7.1f}"
            f" {m['thrust_effort_Ns']:7.1f} {ref['thrust_effort_Ns']:7.1f}"
            + ("  DIVERGED" if r["diverged"] else "")
        )
    print(
        json.dumps(
            {
                "benchmark": "timestep",
                "duration_s": args.duration,
                "reference_step_s": REFERENCE_STEP,
                "rows": rows,
            }
        )
    )


if __name__ == "__main__":
    main()
