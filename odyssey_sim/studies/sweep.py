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
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Controller, Measurement, PlantCommand

#: Most cycle times one sweep may ask for (each is a closed-loop run).
MAX_SWEEP_POINTS = 10_000


def parse_cycle_range(text: str, name: str = "cycle") -> list[float]:
    """Cycle times (s) from ``"start:stop:step"`` (stop inclusive) or ``"a,b,c"``.

    Raises :class:`InputError` (its message starts with ``name``, e.g. the flag ``--cycle``)
    for non-numbers, non-positive or non-finite values, an empty range, or more than
    :data:`MAX_SWEEP_POINTS` values — counted before any list is built.
    """
    form = f"{name} must be 'start:stop:step' or 'a,b,c' in seconds"
    if not isinstance(text, str):
        raise InputError(f"{form}, got {text!r}", name)
    too_many = f"{name} {text!r} asks for more than {MAX_SWEEP_POINTS} cycle times (the limit)"
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not (step > 0 and math.isfinite(start) and math.isfinite(stop)):
                raise ValueError
            if not math.isfinite(step):
                raise ValueError
            span = (stop - start) / step
            if not math.isfinite(span) or span + 1 > MAX_SWEEP_POINTS:
                raise InputError(too_many, name)
            count = int(math.floor(span + 1e-9)) + 1
            values = [round(start + i * step, 12) for i in range(max(count, 0))]
        else:
            pieces = text.split(",")
            if len(pieces) > MAX_SWEEP_POINTS:
                raise InputError(too_many, name)
            values = [float(p) for p in pieces if p.strip()]
    except (ValueError, OverflowError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{form}, got {text!r}", name) from None
    if not values:
        raise InputError(f"{name} {text!r} is an empty range", name)
    bad = [v for v in values if not (math.isfinite(v) and v > 0)]
    if bad:
        raise InputError(
            f"{name} times must be finite numbers in (0, inf) s, got {bad[0]!r} in {text!r}", name
        )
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
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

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
    scheduler: str | None = None,
) -> list[dict[str, Any]]:
    """Metrics per cycle time (in the order given), the runs spread over ``workers`` cores
    (or over the Dask cluster at ``scheduler``: :func:`odyssey_sim.studies.parallel.parallel_map`).

    Bad names/options are checked here, in this process, before any worker starts.
    """
    from odyssey_sim.closed_loop.scenarios import get_scenario
    from odyssey_sim.registry import make_controller
    from odyssey_sim.studies.parallel import parallel_map

    get_scenario(scenario)
    opts = tuple(sorted((options or {}).items()))
    for cycle in cycles:
        make_controller(controller, cycle=cycle, **dict(opts))  # validate every design
    jobs = [SweepJob(controller, float(c), scenario, opts, duration, seed) for c in cycles]
    return parallel_map(
        run_sweep_job,
        jobs,
        workers=workers,
        label=f"sweep {controller}",
        progress=progress,
        scheduler=scheduler,
    )


class OpenLoop(Controller):
    """No actuation at all (the dashed open-loop response of the paper's Fig. 4)."""

    name = "open-loop"
    #: nothing to compute: one (empty) command a second is enough
    update_period = 1.0

    def reset(self, measurement: Measurement) -> None:
        """Nothing to reset."""

    def update(self, measurement: Measurement) -> PlantCommand:
        return PlantCommand()


def _save_run_recording(result: Any, path: Path, controller: Controller, scenario: str) -> None:
    from odyssey_sim.io.recording import save_recording

    props = {"controller": controller.describe(), "scenario": scenario, "seed": 0}
    save_recording(result.trajectory, path, model=result.model, properties=props)


#: Closed-loop figure cases, then the sweep: the steps of the figures progress bar.
_FIGURE_STEPS = ("fig2", "fig3", "fig4", "sweep nonlinear-thruster", "sweep split-zoh", "png")


def make_figures(
    out_dir: str | Path, *, workers: int | None = None, what: str = "figures folder"
) -> list[Path]:
    """Write fig2.png, fig3.png, fig4.png, cycle_sweep.png and a .rrd per closed-loop run.

    All or nothing: ``out_dir`` (created if missing; its parent must exist) and every file in
    it are checked first, the files are staged and renamed into place only when all are
    written (:class:`odyssey_sim.io.outputs.OutputSet`). Returns the written paths. ``what``
    names the folder in error messages (the CLI passes its flag, ``--out``).

    The image strips (``*-strip.png``) need offscreen OpenGL (EGL): where
    :func:`odyssey_sim.io.frames.offscreen_unavailable` says it does not work, every plot and
    recording is still written, the strips are left out, and one :class:`UserWarning` says why
    (the CLI prints it as one line).
    """
    from odyssey_sim.io.frames import offscreen_unavailable
    from odyssey_sim.io.outputs import OutputSet
    from odyssey_sim.studies.parallel import progress_bar

    if isinstance(out_dir, str) and not out_dir.strip():
        raise InputError(f"{what} must name a folder, got {out_dir!r}", what)
    with OutputSet() as outputs:
        folder = outputs.folder(out_dir, what)
        names = (
            "fig2.png",
            "fig2_direct.rrd",
            "fig2_nonlinear.rrd",
            "fig2_direct-strip.png",
            "fig2_nonlinear-strip.png",
            "fig3.png",
            "fig4.png",
            "fig4_split_zoh.rrd",
            "fig4_split_zoh-strip.png",
            "cycle_sweep.png",
        )
        no_gl = offscreen_unavailable()
        if no_gl is not None:
            names = tuple(name for name in names if not name.endswith("-strip.png"))
            warnings.warn(
                f"figures: wrote the plots without the image strips; {no_gl}", stacklevel=2
            )
        files = {name: folder.file(name) for name in names}
        with progress_bar(len(_FIGURE_STEPS), "figures") as bar:
            _draw_figures(files, workers, bar)
        targets = outputs.commit()
    return targets


def _draw_figures(files: Mapping[str, Any], workers: int | None, bar: Any) -> None:
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.io import plots as figures
    from odyssey_sim.io.frames import render_strip
    from odyssey_sim.registry import make_controller
    from odyssey_sim.studies.oscillator import run_fig3_study

    def save(fig: Any, name: str) -> None:
        figures.save_figure(fig, files[name].staged)

    # Fig. 2: direct LQR vs nonlinear thruster control at the paper's 1.0 s cycle.
    cycle2 = 1.0
    direct = make_controller("direct-lqr")
    nonlinear = make_controller("nonlinear-thruster", cycle=cycle2)
    r_direct = run_closed_loop(direct, "default")
    r_nl = run_closed_loop(nonlinear, "default")
    save(figures.figure2(r_direct.trajectory, r_nl.trajectory, cycle2), "fig2.png")
    for name, res, ctrl in (("direct", r_direct, direct), ("nonlinear", r_nl, nonlinear)):
        _save_run_recording(res, files[f"fig2_{name}.rrd"].staged, ctrl, "default")
        if f"fig2_{name}-strip.png" in files:
            render_strip(res, files[f"fig2_{name}-strip.png"])
    bar.update(1)

    # Fig. 3: the oscillator study.
    save(figures.figure3(run_fig3_study()), "fig3.png")
    bar.update(1)

    # Fig. 4: split-ZOH with the paper's weights, the discrete model and the open loop.
    split = make_controller("split-zoh")
    r_split = run_closed_loop(split, "default")
    r_open = run_closed_loop(OpenLoop(), "default")
    cycles = int(round(r_split.trajectory.t[-1] / split.cycle))
    x0 = r_split.trajectory.state[0]
    model_states = split.predict(x0, cycles)
    t_k = np.arange(cycles + 1) * split.cycle
    levels = r_split.trajectory.thrust_cmd.sum(axis=1)
    save(
        figures.figure4(
            r_split.trajectory,
            r_open.trajectory,
            (t_k, model_states),
            (r_split.trajectory.t, levels),
            f"Fig. 4: split-ZOH discrete LQR, Δt = {split.cycle:g} s, n = {split.n}, "
            f"a = {split.a:g}, b = {split.b:g} ({split.design.design} design)",
        ),
        "fig4.png",
    )
    _save_run_recording(r_split, files["fig4_split_zoh.rrd"].staged, split, "default")
    if "fig4_split_zoh-strip.png" in files:
        render_strip(r_split, files["fig4_split_zoh-strip.png"])
    bar.update(1)

    # Cycle-time sweep: nonlinear thruster vs split-ZOH.
    cycles_s = parse_cycle_range("0.6:1.6:0.1")
    sweeps = {}
    for name in ("nonlinear-thruster", "split-zoh"):
        sweeps[name] = parallel_sweep(name, cycles_s, workers=workers, progress=False)
        bar.update(1)
    save(figures.cycle_sweep_figure(sweeps), "cycle_sweep.png")
    bar.update(1)
