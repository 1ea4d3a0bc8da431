"""Plant throughput: our step (MuJoCo + hydrodynamics) vs a bare ``mj_step`` loop, same run.

Reports simulated seconds per wall second for the default (compiled) plant, the NumPy reference
step (``compiled=False``) and the bare loop, and the default plant's ratio to the bare loop
(target >= 0.25, i.e. the hydrodynamics cost at most 4x the bare loop). Usage:
``python benchmarks/bench_plant.py``.
"""

from __future__ import annotations

import argparse
import json
import time

import mujoco
import numpy as np

from odyssey_sim.interfaces import PlantCommand, UnitCommand
from odyssey_sim.plant.simulator import Simulator, load_model


def _best_rate(run, steps: int, repeats: int) -> float:
    """Best of ``repeats`` timings, in steps per wall second."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(steps)
        best = min(best, time.perf_counter() - t0)
    return steps / best


def measure(steps: int = 50_000, repeats: int = 3) -> dict[str, float]:
    sim = Simulator()
    reference = Simulator(compiled=False)
    unit = UnitCommand(thrust=(20.0, 20.0), rate=2 * np.pi)
    for s in (sim, reference):
        s.reset(np.array([0.3, 0.3, 0.1, 0.0, 0.0, 0.0]))
        s.apply_command(PlantCommand(units={"assembly": unit}))
    model = load_model(timestep=sim.dt)
    data = mujoco.MjData(model)
    data.ctrl[:] = sim.data.ctrl

    def bare(n: int) -> None:
        for _ in range(n):
            mujoco.mj_step(model, data)

    plant_rate = _best_rate(sim.step, steps, repeats)
    reference_rate = _best_rate(reference.step, max(1, steps // 10), repeats)
    bare_rate = _best_rate(bare, steps, repeats)
    dt = sim.dt
    return {
        "timestep_s": dt,
        "compiled": sim.compiled,
        "reference_steps_per_s": reference_rate,
        "reference_realtime_factor": reference_rate * dt,
        "plant_steps_per_s": plant_rate,
        "bare_steps_per_s": bare_rate,
        "plant_realtime_factor": plant_rate * dt,
        "bare_realtime_factor": bare_rate * dt,
        "ratio_plant_over_bare": plant_rate / bare_rate,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    r = measure(args.steps, args.repeats)
    print(f"plant with hydrodynamics: {r['plant_realtime_factor']:8.1f} x real time")
    print(f"NumPy reference step:     {r['reference_realtime_factor']:8.1f} x real time")
    print(f"bare mj_step loop:        {r['bare_realtime_factor']:8.1f} x real time")
    print(f"ratio (target >= 0.25):   {r['ratio_plant_over_bare']:8.3f}")
    print(json.dumps(r))


if __name__ == "__main__":
    main()
