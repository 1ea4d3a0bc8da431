"""Multi-run studies behind ``odyssey-sim sweep`` and ``odyssey-sim figures``.

* :func:`parse_cycle_range` — ``"0.6:1.6:0.1"`` -> ``[0.6, 0.7, ..., 1.6]`` (end inclusive).
* :func:`parallel_sweep` — one closed-loop run per cycle time, over all cores
  (:func:`odyssey_sim.studies.parallel.parallel_map`); results equal the serial
  :func:`odyssey_sim.closed_loop.runner.sweep_cycle_times`.
* :func:`make_figures` — the paper's Figs. 2, 3, 4 and the cycle-time sweep from real runs,
  PNGs plus a ``.rrd`` recording per closed-loop run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.base import Controller, Measurement, PlantCommand
from odyssey_sim.errors import InputError

#: Most cycle times one sweep may ask for (each is a closed-loop run).
MAX_SWEEP_POINTS = 10_000


def parse_cycle_range(text: str) -> list[float]:
    """Cycle times (s) from ``"start:stop:step"`` (stop inclusive) or ``"a,b,c"``.

    Raises :class:`InputError` for non-numbers, non-positive values, an empty range, or more
    than :data:`MAX_SWEEP_POINTS` values.
    """
    if not isinstance(text, str):
        raise InputError(f"cycle range must be a string like '0.6:1.6:0.1', got {text!r}")
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not (step > 0 and math.isfinite(start + stop + step)):
                raise ValueError
            span = (stop - start) / step
            if not math.isfinite(span) or span + 1 > MAX_SWEEP_POINTS:
                raise InputError(
                    f"cycle range {text!r} has more than {MAX_SWEEP_POINTS} cycle times"
                )
            count = int(math.floor(span + 1e-9)) + 1
            values = [round(start + i * step, 12) for i in range(max(count, 0))]
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
            if len(values) > MAX_SWEEP_POINTS:
                raise InputError(f"cycle list has more than {MAX_SWEEP_POINTS} cycle times")
    except (ValueError, OverflowError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(
            f"cycle range must be 'start:stop:step' or 'a,b,c' in seconds, got {text!r}"
        ) from None
    if not values:
        raise InputError(f"cycle range {text!r} is empty")
    bad = [v for v in values if not (math.isfinite(v) and v > 0)]
    if bad:
        raise InputError(f"cycle times must be > 0 s, got {bad[0]!r} in {text!r}")
    return values


@dataclass(frozen=True)
class SweepJob:
    """One run of a sweep (picklable, for worker processes)."""

    controller: str
    cycle: float
    scenario: str
    options: tuple[tuple[str, Any], ...] = ()
    duration: float | None = None
    seed: int = 0


def run_sweep_job(job: SweepJob) -> dict[str, Any]:
    """Metrics of one sweep job (runs in a worker process)."""
    from controllers.registry import make_controller
    from odyssey_sim.closed_loop.runner import run_closed_loop

    ctrl = make_controller(job.controller, cycle=job.cycle, **dict(job.options))
    return run_closed_loop(ctrl, job.scenario, duration=job.duration, seed=job.seed).metrics


def parallel_sweep(
    controller: str,
    cycles: Sequence[float],
    *,
    scenario: str = "default",
    options: Mapping[str, Any] | None = None,
    duration: float | None = None,
    seed: int = 0,
    workers: int | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Metrics per cycle time (in the order given), the runs spread over ``workers`` cores.

    Bad names/options are checked here, in this process, before any worker starts.
    """
    from controllers.registry import make_controller
    from odyssey_sim.closed_loop.scenarios import get_scenario
    from odyssey_sim.studies.parallel import parallel_map

    get_scenario(scenario)
    opts = tuple(sorted((options or {}).items()))
    for cycle in cycles:
        make_controller(controller, cycle=cycle, **dict(opts))  # validate every design
    jobs = [SweepJob(controller, float(c), scenario, opts, duration, seed) for c in cycles]
    return parallel_map(
        run_sweep_job, jobs, workers=workers, label=f"sweep {controller}", progress=progress
    )


class OpenLoop(Controller):
    """No actuation at all (the dashed open-loop response of the paper's Fig. 4)."""

    name = "open-loop"
    update_period = None

    def reset(self, measurement: Measurement) -> None:
        """Nothing to reset."""

    def update(self, measurement: Measurement) -> PlantCommand:
        return PlantCommand()


def _save_run_recording(result: Any, path: Path, controller: Controller, scenario: str) -> None:
    from odyssey_sim.io.recording import save_recording

    props = {"controller": controller.describe(), "scenario": scenario, "seed": 0}
    save_recording(result.trajectory, path, model=result.model, properties=props)


def make_figures(out_dir: str | Path, *, workers: int | None = None) -> list[Path]:
    """Write fig2.png, fig3.png, fig4.png, cycle_sweep.png and a .rrd per closed-loop run.

    Returns the written paths. ``out_dir`` is created if missing (its parent must exist).
    """
    from controllers.registry import make_controller
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.io import plots as figures
    from odyssey_sim.io.recording import check_writable
    from odyssey_sim.studies.oscillator import run_fig3_study
    from odyssey_sim.studies.parallel import Progress

    out = Path(out_dir)
    if not out.parent.is_dir():
        raise InputError(f"cannot create figures folder {out}: {out.parent} is not a folder")
    if out.exists() and not out.is_dir():
        raise InputError(f"figures output {out} exists and is not a folder")
    try:
        out.mkdir(exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create figures folder {out}: {exc.strerror}") from exc
    check_writable(out / "fig2.png")
    written: list[Path] = []
    bar = Progress(6, "figures")

    # Fig. 2: direct LQR vs nonlinear thruster control at the paper's 1.0 s cycle.
    cycle2 = 1.0
    direct = make_controller("direct-lqr")
    nonlinear = make_controller("nonlinear-thruster", cycle=cycle2)
    r_direct = run_closed_loop(direct, "default")
    r_nl = run_closed_loop(nonlinear, "default")
    written.append(
        figures.save_figure(
            figures.figure2(r_direct.trajectory, r_nl.trajectory, cycle2), out / "fig2.png"
        )
    )
    for name, res, ctrl in (("direct", r_direct, direct), ("nonlinear", r_nl, nonlinear)):
        path = out / f"fig2_{name}.rrd"
        _save_run_recording(res, path, ctrl, "default")
        written.append(path)
    bar.advance()

    # Fig. 3: the oscillator study.
    written.append(figures.save_figure(figures.figure3(run_fig3_study()), out / "fig3.png"))
    bar.advance()

    # Fig. 4: split-ZOH with the paper's weights, the discrete model and the open loop.
    split = make_controller("split-zoh")
    r_split = run_closed_loop(split, "default")
    r_open = run_closed_loop(OpenLoop(), "default")
    cycles = int(round(r_split.trajectory.t[-1] / split.cycle))
    x0 = r_split.trajectory.state[0]
    model_states = split.predict(x0, cycles)
    t_k = np.arange(cycles + 1) * split.cycle
    levels = r_split.trajectory.thrust_cmd.sum(axis=1)
    written.append(
        figures.save_figure(
            figures.figure4(
                r_split.trajectory,
                r_open.trajectory,
                (t_k, model_states),
                (r_split.trajectory.t, levels),
                f"Fig. 4: split-ZOH discrete LQR, Δt = {split.cycle:g} s, n = {split.n}, "
                f"a = {split.a:g}, b = {split.b:g} ({split.design_model} design)",
            ),
            out / "fig4.png",
        )
    )
    path = out / "fig4_split_zoh.rrd"
    _save_run_recording(r_split, path, split, "default")
    written.append(path)
    bar.advance()

    # Cycle-time sweep: nonlinear thruster vs split-ZOH.
    cycles_s = parse_cycle_range("0.6:1.6:0.1")
    sweeps = {
        name: parallel_sweep(name, cycles_s, workers=workers, progress=False)
        for name in ("nonlinear-thruster", "split-zoh")
    }
    bar.advance(2)
    written.append(figures.save_figure(figures.cycle_sweep_figure(sweeps), out / "cycle_sweep.png"))
    bar.advance()
    bar.close()
    return written
