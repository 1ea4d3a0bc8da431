"""First result fast: end-to-end CLI time, a process's first compiled run vs its later ones.

Every number comes from fresh processes (``sys.executable``), so imports and the compiled
loop's load are counted where a user pays them:

* ``cli_run_s`` — ``odyssey-sim run --no-rrd`` (split-zoh, default scenario, 30 s), wall time,
  best of ``--repeat`` (target <= 1.0 s on the 2-core development machine);
* ``kernel_load_ms`` — loading the compiled step loop from its cache in a process that has
  imported the plant (and whether numba got imported: it must not be);
* ``kernel_compile_s`` — the same with an empty cache folder (``NUMBA_CACHE_DIR``): numba
  compiles the loop once;
* ``consecutive`` — four consecutive default 30 s runs per controller in one process:
  real-time factors and ``first_over_steady`` (the first run's wall time over the median of
  the last three; target <= 1.5).

    .venv/bin/python benchmarks/bench_first_run.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

_LOAD = """
import json, sys, time
from odyssey_sim.plant import simulator  # noqa: F401  (the plant, as a run imports it)
from odyssey_sim.plant import compiled_step
t0 = time.perf_counter()
compiled_step.load_kernel()
print(json.dumps({"s": time.perf_counter() - t0, "numba": "numba" in sys.modules}))
"""

_CONSECUTIVE = """
import json, statistics, sys, time
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.registry import make_controller
walls = []
for _ in range(4):
    t0 = time.perf_counter()
    run_closed_loop(make_controller(sys.argv[1]), "default", duration=30.0)
    walls.append(time.perf_counter() - t0)
print(json.dumps({"walls": walls, "first_over_steady": walls[0] / statistics.median(walls[1:])}))
"""


def _python(code: str, *args: str, env: dict | None = None) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    cli = [sys.executable, "-m", "odyssey_sim.cli", "run", "--no-rrd"]
    subprocess.run(cli, capture_output=True, check=True)  # the cache is warm from here on
    walls = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        subprocess.run(cli, capture_output=True, check=True)
        walls.append(time.perf_counter() - t0)
    loads = [_python(_LOAD) for _ in range(args.repeat)]
    with tempfile.TemporaryDirectory() as cache:
        cold = _python(_LOAD, env=dict(os.environ, NUMBA_CACHE_DIR=cache))
    consecutive = {}
    for name in ("split-zoh", "direct-lqr"):
        best = min((_python(_CONSECUTIVE, name) for _ in range(3)), key=lambda r: r["walls"][0])
        best["realtime_factors"] = [30.0 / w for w in best.pop("walls")]
        consecutive[name] = best
    out = {
        "benchmark": "first_run",
        "cli_run_s": min(walls),
        "cli_run_all_s": walls,
        "kernel_load_ms": 1e3 * min(r["s"] for r in loads),
        "kernel_load_imports_numba": any(r["numba"] for r in loads),
        "kernel_compile_s": cold["s"],
        "consecutive": consecutive,
    }
    print(f"odyssey-sim run --no-rrd:  {out['cli_run_s']:.3f} s (best of {args.repeat})")
    print(
        f"compiled loop, cache load: {out['kernel_load_ms']:.1f} ms (numba imported: "
        f"{out['kernel_load_imports_numba']})"
    )
    print(f"compiled loop, compile:    {out['kernel_compile_s']:.2f} s (empty cache)")
    for name, r in consecutive.items():
        rtfs = ", ".join(f"{v:.0f}" for v in r["realtime_factors"])
        print(f"{name:11s} 4 runs x real time: {rtfs}; first / steady {r['first_over_steady']:.2f}")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
