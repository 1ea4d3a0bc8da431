"""Cost of writing a Rerun recording vs. the cost of simulating the run it records.

For a 60 000-sample trajectory (120 s at the 2 ms physics step) this times, in one process:

* ``sim``: ``Simulator.step`` for 60 000 physics steps with no controller (the plant alone —
  a closed-loop run also pays for the controller and the logging, so this is the cheapest
  run the recording could be compared with);
* ``save_recording`` with the default sampling (held signals lossless, smooth signals and
  poses at most ``DEFAULT_MAX_RATE_HZ``) and with every sample (``max_rate_hz=None``).

It prints the ratios (target: recording < 10 % of the run) and one JSON line. No assertion:
a benchmark, not a test. Run: ``.venv/bin/python benchmarks/bench_recording.py``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.io import recording
from odyssey_sim.io.recording import save_recording
from odyssey_sim.plant.simulator import Simulator


def synthetic_trajectory(n: int, dt: float) -> Trajectory:
    """A run-like trajectory: decaying offsets, a turning assembly, commands held per cycle."""
    t = np.arange(n) * dt
    theta = 0.2 * np.exp(-0.05 * t) * np.sin(0.7 * t)
    x = 1.5 * np.exp(-0.05 * t) * np.cos(0.3 * t)
    z = -0.5 * np.exp(-0.08 * t) * np.cos(0.2 * t)
    hold = np.floor(t / 0.8) * 0.8
    cmd = np.column_stack([10 * np.cos(hold), 10 * np.cos(hold)])
    alpha = 0.3 * t + 0.2 * np.sin(hold)
    return Trajectory(
        t=t,
        state=np.column_stack(
            [x, z, theta, np.gradient(x, t), np.gradient(z, t), np.gradient(theta, t)]
        ),
        nu=np.column_stack(
            [np.gradient(x, t), 0 * t, np.gradient(z, t), 0 * t, np.gradient(theta, t), 0 * t]
        ),
        pos_mj=np.column_stack([x, 0 * t, -z]),
        quat_mj=np.column_stack([np.cos(-theta / 2), 0 * t, np.sin(-theta / 2), 0 * t]),
        assembly_angle=alpha,
        assembly_angle_ref=alpha + 0.01,
        assembly_rate=np.gradient(alpha, t),
        thrust_cmd=cmd,
        thrust_actual=cmd * (1 - np.exp(-(t - hold) / 0.068))[:, None],
        ideal_force_cmd=np.zeros((n, 2)),
        ideal_force_actual=np.zeros((n, 2)),
        applied_force=np.column_stack([cmd.sum(1) * np.cos(alpha), cmd.sum(1) * np.sin(alpha)]),
        azimuth=alpha,
        subinterval=(np.floor(t / 0.4) % 2).astype(int),
        meta={"controller": "split-zoh", "scenario": "benchmark", "seed": 0},
    )


def best_of(repeats: int, fn) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=60_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()

    sim = Simulator()
    n = args.samples
    traj = synthetic_trajectory(n, sim.dt)
    props = {"parameters": {"Q": np.eye(6), "R": np.eye(2), "dt": 0.8, "n": 2}}

    def simulate() -> None:
        sim.reset()
        sim.step(n)

    t_sim = best_of(args.repeats, simulate)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.rrd"
        save_recording(traj, path, model=sim.model, properties=props)  # warm-up (imports)
        t_rec = best_of(
            args.repeats, lambda: save_recording(traj, path, model=sim.model, properties=props)
        )
        size = path.stat().st_size
        t_rec_nomodel = best_of(args.repeats, lambda: save_recording(traj, path, properties=props))
        t_all = best_of(
            args.repeats,
            lambda: save_recording(traj, path, model=sim.model, properties=props, max_rate_hz=None),
        )
        size_all = path.stat().st_size

    ratio = t_rec / t_sim
    print(f"simulate {n} steps (no controller): {t_sim * 1e3:8.1f} ms")
    print(
        f"save_recording (<= {recording.DEFAULT_MAX_RATE_HZ:g} Hz): {t_rec * 1e3:8.1f} ms "
        f"= {100 * ratio:5.1f} % of the run  ({size / 1e6:.1f} MB; target < 10 %)"
    )
    print(f"  same, model compiled inside:     {t_rec_nomodel * 1e3:8.1f} ms")
    print(
        f"save_recording (every sample):   {t_all * 1e3:8.1f} ms "
        f"= {100 * t_all / t_sim:5.1f} % of the run  ({size_all / 1e6:.1f} MB)"
    )
    print(
        json.dumps(
            {
                "benchmark": "recording",
                "samples": n,
                "sim_s": round(t_sim, 4),
                "record_s": round(t_rec, 4),
                "record_ratio": round(ratio, 4),
                "record_model_compiled_s": round(t_rec_nomodel, 4),
                "record_every_sample_s": round(t_all, 4),
                "record_every_sample_ratio": round(t_all / t_sim, 4),
                "max_rate_hz": recording.DEFAULT_MAX_RATE_HZ,
                "rrd_bytes": size,
                "rrd_every_sample_bytes": size_all,
                "target_ratio": 0.10,
                "within_target": bool(ratio < 0.10),
            }
        )
    )


if __name__ == "__main__":
    main()
