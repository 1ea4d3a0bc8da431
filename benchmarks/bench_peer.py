"""Peer benchmark: PythonVehicleSimulator's own ``simulate()`` loop vs our plant, same run.

The peer (T. I. Fossen's PythonVehicleSimulator, MIT licence) is imported from ``--peer PATH``
(its package folder, default ``/work/shared/peer/python_vehicle_simulator``); none of its code
is copied here. Timed, best of ``--repeat``, all in this process:

* ``peer supply DP`` — ``simulate(N, 0.02, supply('DPcontrol', 4, 4, 50, 0.5, 20))``, the
  offshore supply vessel's DP case of the peer's ``main.py`` at its own 20 ms step
  (``--peer-duration`` simulated seconds, default 100 s = 5000 steps);
* ``bare mj_step`` — a Python ``mujoco.mj_step`` loop of our model
  (:func:`odyssey_sim.plant.simulator.load_model`);
* ``plant (default, compiled)`` — our plant with hydrodynamics, no controller (thrust and spin
  held), at default settings: the compiled loop of :mod:`odyssey_sim.plant.compiled_step`;
* ``plant NumPy reference`` — the same steps with ``compiled=False`` (a tenth of them: it is
  slow), whose final state is checked equal to the compiled plant's, bit for bit;
* ``split-zoh`` / ``direct-lqr`` — :func:`odyssey_sim.closed_loop.runner.run_closed_loop` on
  scenario ``default`` at default settings (no flags: the compiled plant; direct-lqr's law runs
  inside the compiled loop), metrics checked equal to one ``compiled=False`` run each.

Real-time factor = simulated s / wall s of a whole run (design, set-up and metrics included);
the *steady* factor is our marginal one, from a run 3x as long (``2 D / (wall(3 D) - wall(D))``),
set against the peer's whole-run factor (the peer has no fixed cost to speak of and slows down
as its run grows, so that is its higher rate). Ratios (ours / peer, plant / bare) come from the
same run. Prints a table and one JSON line.

    .venv/bin/python benchmarks/bench_peer.py [--peer PATH] [--duration 30] [--repeat 3]
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import math
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.interfaces import PlantCommand, UnitCommand
from odyssey_sim.plant import compiled_step
from odyssey_sim.plant.simulator import Simulator, load_model
from odyssey_sim.registry import make_controller

DEFAULT_PEER = Path("/work/shared/peer/python_vehicle_simulator")
PEER_STEP = 0.02  # s, the peer's own sample time (its main.py)


def best_of(fn, repeat: int) -> float:
    """Least wall time (s) of ``repeat`` calls."""
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def load_peer(path: Path):
    """``(simulate, supply)`` imported from the peer's package folder ``path``."""
    path = Path(path).resolve()
    if not (path / "__init__.py").is_file() and not (path / "lib" / "mainLoop.py").is_file():
        raise SystemExit(f"--peer {path}: not the python_vehicle_simulator package folder")
    parent = str(path.parent)
    if parent not in sys.path:
        sys.path.insert(0, parent)
    lib = importlib.import_module(f"{path.name}.lib")
    vehicles = importlib.import_module(f"{path.name}.vehicles")
    return lib.simulate, vehicles.supply


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peer", type=Path, default=DEFAULT_PEER)
    ap.add_argument("--peer-duration", type=float, default=100.0, help="peer simulated s")
    ap.add_argument("--duration", type=float, default=30.0, help="our simulated s per run")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    simulate, supply = load_peer(args.peer)
    n_peer = int(round(args.peer_duration / PEER_STEP))

    def peer(steps: int = n_peer) -> None:
        vessel = supply("DPcontrol", 4.0, 4.0, 50.0, 0.5, 20.0)
        with contextlib.redirect_stdout(io.StringIO()):
            simulate(steps, PEER_STEP, vessel)

    sim = Simulator()
    dt = sim.dt
    n = int(round(args.duration / dt))
    model = load_model()
    data = mujoco.MjData(model)
    # 40 N shared by the unit's thrusters, spinning at 1 rev/s (the split-ZOH cycle's rate)
    cmd = PlantCommand(
        units={
            u.name: UnitCommand(
                thrust=(40.0 / len(u.thrusters),) * len(u.thrusters), rate=2 * math.pi
            )
            for u in sim.vehicle.azimuth_units
        }
    )
    sc = get_scenario("default")

    def bare() -> None:
        mujoco.mj_resetData(model, data)
        data.ctrl[:] = sim.data.ctrl
        step = mujoco.mj_step
        for _ in range(n):
            step(model, data)

    def plant(s: Simulator, steps: int) -> None:
        s.reset(sc.x0)
        s.apply_command(cmd)
        s.step(steps)

    rows: list[tuple[str, float, float]] = []  # (label, simulated s, wall s)
    rows.append(("peer supply DP (20 ms)", (n_peer + 1) * PEER_STEP, best_of(peer, args.repeat)))
    #: our marginal rates (simulated s per wall s of the extra time of a 3x longer run): the
    #: stepping rate once the fixed costs of a run (design, set-up, metrics) are paid. The
    #: peer has almost no fixed cost and slows down as its run grows, so its whole-run rate
    #: (the higher one) is the reference for these.
    steady: dict[str, float] = {}
    rows.append(("bare mj_step (2 ms)", n * dt, best_of(bare, args.repeat)))
    checks: dict[str, bool] = {"compiled_by_default": sim.compiled}
    rows.append(("plant (default, compiled)", n * dt, best_of(lambda: plant(sim, n), args.repeat)))
    reference = Simulator(compiled=False)
    n_ref = max(1, n // 10)
    rows.append(("plant NumPy reference", n_ref * dt, best_of(lambda: plant(reference, n_ref), 1)))
    plant(sim, n_ref)
    checks["plant_compiled_equals_reference"] = bool(
        np.array_equal(reference.data.qpos, sim.data.qpos)
        and np.array_equal(reference.data.qvel, sim.data.qvel)
    )
    for name in ("split-zoh", "direct-lqr"):

        def loop(name=name, **kwargs):
            ctrl = make_controller(name)
            kwargs.setdefault("duration", args.duration)
            return run_closed_loop(ctrl, "default", **kwargs)

        rows.append((name, args.duration, best_of(loop, args.repeat)))
        long_wall = best_of(lambda name=name: loop(name, duration=3 * args.duration), args.repeat)
        steady[name] = 2 * args.duration / max(long_wall - rows[-1][2], 1e-9)
        plain = loop(compiled=False).metrics
        fast = loop().metrics
        checks[f"{name}_metrics_equal_reference"] = json.dumps(plain, sort_keys=True) == (
            json.dumps(fast, sort_keys=True)
        )

    rtf = {label: sim_s / wall for label, sim_s, wall in rows}
    peer_rtf = rtf["peer supply DP (20 ms)"]
    bare_rtf = rtf["bare mj_step (2 ms)"]
    print(f"{'loop':30s} {'sim s':>7s} {'wall s':>8s} {'x real time':>12s} {'/ peer':>8s}")
    for label, sim_s, wall in rows:
        print(
            f"{label:30s} {sim_s:7.1f} {wall:8.3f} {rtf[label]:12.1f} {rtf[label] / peer_rtf:8.2f}"
        )
    ratios = {
        "plant_over_bare": rtf["plant (default, compiled)"] / bare_rtf,
        "reference_over_bare": rtf["plant NumPy reference"] / bare_rtf,
        "split_zoh_over_peer": rtf["split-zoh"] / peer_rtf,
        "direct_lqr_over_peer": rtf["direct-lqr"] / peer_rtf,
        "split_zoh_steady_over_peer": steady["split-zoh"] / peer_rtf,
        "direct_lqr_steady_over_peer": steady["direct-lqr"] / peer_rtf,
    }
    for key, value in ratios.items():
        print(f"{key:32s} {value:8.3f}")
    for key, ok in checks.items():
        print(f"{key:32s} {ok}")
    out = {
        "benchmark": "peer",
        "peer_path": str(args.peer),
        "peer_step_s": PEER_STEP,
        "peer_steps": n_peer,
        "timestep_s": dt,
        "duration_s": args.duration,
        "repeat": args.repeat,
        "results": [
            {"loop": label, "simulated_s": s, "wall_s": w, "realtime_factor": rtf[label]}
            for label, s, w in rows
        ],
        "steady_realtime_factor": steady,
        "ratios": ratios,
        "checks": checks,
        "numba": compiled_step.AVAILABLE,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
