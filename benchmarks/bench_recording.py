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
from odyssey_sim.vehicles.spec import VehicleSpec


def synthetic_trajectory(n: int, dt: float, vehicle: VehicleSpec) -> Trajectory:
    """A run-like trajectory of ``vehicle``: decaying offsets, turning units, commands held per
    0.8 s cycle, every thruster loaded."""
    t = np.arange(n) * dt
    theta = 0.2 * np.exp(-0.05 * t) * np.sin(0.7 * t)
    x = 1.5 * np.exp(-0.05 * t) * np.cos(0.3 * t)
    z = -0.5 * np.exp(-0.08 * t) * np.cos(0.2 * t)
    hold = np.floor(t / 0.8) * 0.8
    k = len(vehicle.azimuth_units)
    m = len(vehicle.all_thrusters)
    cmd = 10 * np.cos(hold)[:, None] * np.linspace(1.0, 0.5, m)
    alpha = (0.3 * t + 0.2 * np.sin(hold))[:, None] * np.linspace(1.0, -1.0, k)
    zero = np.zeros(n)
    pose = np.column_stack([x, zero, z, zero, theta, zero])
    rate = np.gradient(alpha, t, axis=0)
    force = cmd.sum(1)
    groups, col = [], 0
    for unit in vehicle.azimuth_units:
        groups.append(tuple(range(col, col + len(unit.thrusters))))
        col += len(unit.thrusters)
    return Trajectory(
        t=t,
        state=np.column_stack(
            [x, z, theta, np.gradient(x, t), np.gradient(z, t), np.gradient(theta, t)]
        ),
        pose=pose,
        nu=np.gradient(pose, t, axis=0),
        pos_mj=np.column_stack([x, zero, -z]),
        quat_mj=np.column_stack([np.cos(-theta / 2), zero, np.sin(-theta / 2), zero]),
        unit_names=tuple(u.name for u in vehicle.azimuth_units),
        unit_angle=alpha,
        unit_angle_ref=alpha + 0.01,
        unit_rate=rate,
        thruster_names=tuple(thr.name for thr in vehicle.all_thrusters),
        unit_thrusters=tuple(groups),
        thrust_cmd=cmd,
        thrust_actual=cmd * (1 - np.exp(-(t - hold) / 0.068))[:, None],
        ideal_wrench_cmd=np.zeros((n, 6)),
        ideal_wrench_actual=np.zeros((n, 6)),
        applied_force=np.column_stack(
            [force * np.cos(alpha[:, 0]), zero, force * np.sin(alpha[:, 0])]
        ),
        azimuth=alpha,
        subinterval=(np.floor(t / 0.4) % 2).astype(int),
        meta={
            "controller": "split-zoh",
            "scenario": "benchmark",
            "seed": 0,
            "vehicle": vehicle.name,
            "held_dofs": list(vehicle.held_dofs),
        },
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
    traj = synthetic_trajectory(n, sim.dt, sim.vehicle)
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
