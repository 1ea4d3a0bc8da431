"""Closed-loop throughput: simulated seconds per wall second, per controller, with the bare
plant loop (``Simulator.step``) measured in the same run. Target: >= 100x real time for
split-zoh. Prints a table and one JSON line.

    .venv/bin/python benchmarks/bench_closed_loop.py [--duration 30] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import time

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.registry import make_controller


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = get_scenario("default")
    rows = []
    sim = Simulator()
    n = int(round(args.duration / sim.dt))

    def bare_bulk() -> None:
        sim.reset(sc.x0)
        sim.step(n)

    def bare_single() -> None:
        sim.reset(sc.x0)
        for _ in range(n):
            sim.step(1)

    rows.append(("bare Simulator.step(n)", 1, best_of(bare_bulk, args.repeat)))
    rows.append(("bare Simulator.step(1) loop", 1, best_of(bare_single, args.repeat)))
    for name in ("direct-lqr", "nonlinear-thruster", "split-zoh"):
        for log_every in (1, 5):

            def run(name=name, log_every=log_every) -> None:
                run_closed_loop(
                    make_controller(name), sc, duration=args.duration, log_every=log_every
                )

            rows.append((name, log_every, best_of(run, args.repeat)))
    print(f"{'loop':30s} {'log_every':>9s} {'wall_s':>8s} {'x real time':>12s}")
    out = []
    for label, le, wall in rows:
        speed = args.duration / wall
        print(f"{label:30s} {le:9d} {wall:8.3f} {speed:12.1f}")
        out.append({"loop": label, "log_every": le, "wall_s": wall, "realtime_factor": speed})
    print(json.dumps({"duration_s": args.duration, "timestep_s": sim.dt, "results": out}))


if __name__ == "__main__":
    main()
