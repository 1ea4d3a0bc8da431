"""The benchmark suite in one command: one process, one table, one JSON file.

    .venv/bin/python benchmarks/run_all.py [--smoke] [--json PATH]

Runs, in this process and in this order (each part reuses its own benchmark module; nothing is
re-implemented here):

* ``plant`` — our step (MuJoCo + hydrodynamics) vs a bare ``mj_step`` loop, same run:
  :func:`bench_plant.measure` (ratio target >= 0.25);
* ``closed_loop`` — simulated seconds per wall second per controller (log every step and
  every 5th), with the bare ``Simulator.step`` loops: ``bench_closed_loop.main``;
* ``design`` — the split-ZOH design chain (split_zoh -> eq. 8 -> dlqr -> stability radius):
  ``bench_design.main`` (target median < 5 ms);
* ``recording`` — writing a Rerun recording vs simulating the run it records:
  ``bench_recording.main`` (target < 10 % of the run);
* ``sweep`` — :func:`odyssey_sim.studies.sweep.parallel_sweep` over the same cycle times with
  ``workers=1`` and with every core: wall times, speed-up, and whether the results are equal.
  The parallel time includes starting the worker processes (``spawn``; each imports the
  package), so small sweeps gain little.

The ``main()`` of a module that only exposes a command line is called with its own arguments
and its JSON line parsed. ``--smoke`` uses tiny sizes (a few seconds in all; CI runs it, with no
timing assertion). The JSON file (default ``benchmark-results.json``) holds one object per part
plus ``meta``; it is written atomically (temp file, then rename).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from odyssey_sim.errors import InputError
from odyssey_sim.io.outputs import check_writable, write_json_atomic

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:  # the bench_* modules live next to this file
    sys.path.insert(0, str(HERE))

DEFAULT_JSON = "benchmark-results.json"

#: Sizes per mode: full (meaningful numbers) and smoke (structure only, seconds in all).
SIZES: dict[str, dict[str, Any]] = {
    "full": {
        "plant": {"steps": 50_000, "repeats": 3},
        "closed_loop": ["--duration", "30", "--repeat", "3"],
        "design": ["--reps", "200"],
        "recording": ["--samples", "60000", "--repeats", "3"],
        "sweep": {"controller": "split-zoh", "cycles": "0.6:1.6:0.1", "duration": 60.0},
        "peer": ["--duration", "30", "--repeat", "3"],
        "timestep": ["--duration", "30"],
    },
    "smoke": {
        "plant": {"steps": 2_000, "repeats": 1},
        "closed_loop": ["--duration", "1", "--repeat", "1"],
        "design": ["--reps", "5"],
        "recording": ["--samples", "2000", "--repeats", "1"],
        "sweep": {"controller": "split-zoh", "cycles": "0.8,1.0", "duration": 1.0},
        "peer": ["--duration", "1", "--repeat", "1", "--peer-duration", "2"],
        "timestep": ["--duration", "1", "--controllers", "split-zoh"],
    },
}


def call_main(module_name: str, argv: list[str]) -> dict[str, Any]:
    """Run ``module_name.main()`` with ``argv`` as its command line; return its last JSON line.

    The module's own printout is swallowed (the suite prints one table instead).
    """
    module = importlib.import_module(module_name)
    out = io.StringIO()
    saved = sys.argv
    sys.argv = [str(getattr(module, "__file__", module_name)), *argv]
    try:
        with contextlib.redirect_stdout(out):
            module.main()
    finally:
        sys.argv = saved
    for line in reversed(out.getvalue().splitlines()):
        if line.startswith("{"):
            return json.loads(line)
    raise RuntimeError(f"{module_name}.main() printed no JSON line")


def bench_plant(sizes: dict[str, int]) -> dict[str, Any]:
    import bench_plant as plant

    return {**plant.measure(sizes["steps"], sizes["repeats"]), **sizes}


def bench_closed_loop(argv: list[str]) -> dict[str, Any]:
    result = call_main("bench_closed_loop", argv)
    per_controller = {
        row["loop"]: row["realtime_factor"]
        for row in result["results"]
        if row["log_every"] == 1 and not row["loop"].startswith("bare")
    }
    bare = [r["realtime_factor"] for r in result["results"] if r["loop"].startswith("bare")]
    return {**result, "realtime_factor": per_controller, "bare_realtime_factor": max(bare)}


def bench_sweep(spec: dict[str, Any]) -> dict[str, Any]:
    from odyssey_sim.studies.parallel import default_workers
    from odyssey_sim.studies.sweep import parallel_sweep, parse_cycle_range

    cycles = parse_cycle_range(spec["cycles"])
    workers = default_workers()

    def timed(n_workers: int) -> tuple[float, list[dict[str, Any]]]:
        t0 = time.perf_counter()
        runs = parallel_sweep(
            spec["controller"],
            cycles,
            duration=spec["duration"],
            workers=n_workers,
            progress=False,
        )
        return time.perf_counter() - t0, runs

    serial_s, serial = timed(1)
    parallel_s, parallel = timed(workers)
    return {
        "controller": spec["controller"],
        "cycles": cycles,
        "duration_s": spec["duration"],
        "runs": len(cycles),
        "workers": workers,
        "serial_wall_s": serial_s,
        "parallel_wall_s": parallel_s,
        "speedup": serial_s / parallel_s,
        "ideal_speedup": float(min(workers, len(cycles))),
        "identical_results": parallel == serial,
    }


def bench_peer(argv: list[str]) -> dict[str, Any]:
    """The peer side by side (``bench_peer``); skipped when the peer's source is absent."""
    import bench_peer as peer

    if not peer.DEFAULT_PEER.is_dir():
        return {"skipped": f"peer source not found at {peer.DEFAULT_PEER}"}
    return call_main("bench_peer", argv)


def _fmt(value: float) -> str:
    return f"{value:.4g}" if math.isfinite(value) else str(value)


def table_rows(results: dict[str, Any]) -> list[tuple[str, str, str, str]]:
    """``(part, measure, value, note)`` rows of the summary table."""
    p, c, d, r, s = (results[k] for k in ("plant", "closed_loop", "design", "recording", "sweep"))
    rows = [
        ("plant", "hydrodynamics step, x real time", _fmt(p["plant_realtime_factor"]), ""),
        ("plant", "bare mj_step loop, x real time", _fmt(p["bare_realtime_factor"]), ""),
        ("plant", "ratio plant / bare", _fmt(p["ratio_plant_over_bare"]), "target >= 0.25"),
        ("closed_loop", "bare Simulator.step, x real time", _fmt(c["bare_realtime_factor"]), ""),
    ]
    for name, speed in c["realtime_factor"].items():
        note = "target >= 100" if name == "split-zoh" else ""
        rows.append(("closed_loop", f"{name}, sim s per wall s", _fmt(speed), note))
    rows += [
        ("design", "split-ZOH chain median, ms", _fmt(d["median_ms"]), "target < 5 ms"),
        ("recording", "save / simulate, fraction", _fmt(r["record_ratio"]), "target < 0.10"),
        ("recording", "save every sample / simulate", _fmt(r["record_every_sample_ratio"]), ""),
        ("sweep", f"{s['runs']} runs, workers=1, wall s", _fmt(s["serial_wall_s"]), ""),
        (
            "sweep",
            f"{s['runs']} runs, workers={s['workers']}, wall s",
            _fmt(s["parallel_wall_s"]),
            "",
        ),
        (
            "sweep",
            "speed-up over cores",
            _fmt(s["speedup"]),
            f"ideal {s['ideal_speedup']:g}; equal results: {s['identical_results']}",
        ),
    ]
    peer = results.get("peer", {})
    for key, value in peer.get("ratios", {}).items():
        note = {
            "split_zoh_over_peer": "target >= 2.0",
            "direct_lqr_over_peer": "target >= 2.0",
            "split_zoh_steady_over_peer": "target >= 2.0",
            "direct_lqr_steady_over_peer": "target >= 2.0",
        }.get(key, "")
        rows.append(("peer", key, _fmt(value), note))
    if "skipped" in peer:
        rows.append(("peer", "skipped", "-", peer["skipped"]))
    for row in results.get("timestep", {}).get("rows", []):
        rows.append(
            (
                "timestep",
                f"{row['controller']} dt={row['timestep_s']:g} s, max |dx| vs 1 ms",
                _fmt(row["max_state_error"]),
                "diverged" if row["diverged"] else "",
            )
        )
    return rows


def format_table(results: dict[str, Any]) -> str:
    rows = [("part", "measure", "value", "note"), *table_rows(results)]
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(line.rstrip() for line in lines)


def run_suite(smoke: bool = False) -> dict[str, Any]:
    """Run every part (sizes of ``SIZES['smoke' if smoke else 'full']``); return the results."""
    sizes = SIZES["smoke" if smoke else "full"]
    t0 = time.perf_counter()
    results: dict[str, Any] = {
        "plant": bench_plant(sizes["plant"]),
        "closed_loop": bench_closed_loop(sizes["closed_loop"]),
        "design": call_main("bench_design", sizes["design"]),
        "recording": call_main("bench_recording", sizes["recording"]),
        "sweep": bench_sweep(sizes["sweep"]),
        "peer": bench_peer(sizes["peer"]),
        "timestep": call_main("bench_timestep", sizes["timestep"]),
    }
    results["meta"] = {
        "smoke": smoke,
        "wall_s": time.perf_counter() - t0,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "time_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    return results


def _json_target(path: str) -> Path:
    """The results path, checked before minutes of benchmarking (exits with one line)."""
    try:
        return check_writable(path, "benchmark results")
    except InputError as exc:
        raise SystemExit(f"run_all: error: {exc}") from None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="tiny sizes (seconds; for CI)")
    ap.add_argument("--json", default=DEFAULT_JSON, metavar="PATH", help="results file")
    args = ap.parse_args(argv)
    target = _json_target(args.json)  # fail before minutes of benchmarking, not after
    results = run_suite(smoke=args.smoke)
    print(format_table(results))
    write_json_atomic(target, results)
    print(f"results written to {target} ({results['meta']['wall_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
