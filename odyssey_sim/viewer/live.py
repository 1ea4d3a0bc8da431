"""MuJoCo's passive viewer on our plant: the closed loop live, hydrodynamics included.

:func:`view` opens ``mujoco.viewer.launch_passive`` on a
:class:`~odyssey_sim.plant.simulator.Simulator`'s model and data and advances the plant with
the runner's own schedule (:class:`~odyssey_sim.closed_loop.runner.ClosedLoop`, built by the
run builder :func:`~odyssey_sim.closed_loop.build.build_run`: the same start state, and the
controller called at the same physics steps as in ``odyssey-sim run``, so with no mouse
perturbation the state after ``T`` seconds is the headless run's). Each frame (wall clock
``t_w``, ``FRAME_RATE_HZ``):

1. the viewer's mouse perturbation (``data.xfrc_applied``, written by ``sync``) is moved into
   the hydrodynamics' external wrench (:mod:`odyssey_sim.viewer.perturbation`), so the added
   mass resists it;
2. the plant is stepped to ``round(speed * (t_w - t_anchor) / dt)`` physics steps past the
   anchor (real time at ``speed = 1``), at most ``MAX_FRAME_SIM_S`` of simulated time per frame
   (a slow machine falls behind and re-anchors instead of freezing);
3. the thrust arrows and the set-point are drawn into ``user_scn``
   (:mod:`odyssey_sim.viewer.scene`) and ``sync`` shows the frame.

Keys (our ``key_callback``): space pauses and resumes, the right arrow advances one
controller period while paused (one physics step without a controller). Everything else is
the viewer's own (mouse: rotate/zoom; double-click a body to select it, then Ctrl + right
drag to push it, Ctrl + left drag to twist it; Tab / Shift+Tab show the panels). Without a
controller the vehicle is open loop: no thrust, it floats and rights itself (buoyancy above
the CG).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from odyssey_sim.closed_loop.build import RunOptions, build_run
from odyssey_sim.closed_loop.scenarios import Scenario
from odyssey_sim.interfaces import Controller, PlantCommand
from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP, Simulator
from odyssey_sim.validation import real_number
from odyssey_sim.vehicles.spec import VehicleSpec
from odyssey_sim.viewer.perturbation import transfer_perturbation
from odyssey_sim.viewer.scene import brighten, decorate

#: Frames per wall-clock second the loop aims at.
FRAME_RATE_HZ = 60.0
#: Most simulated time stepped in one frame (s): beyond it the loop drops real time.
MAX_FRAME_SIM_S = 0.25
#: Fastest speed-up accepted (a frame then asks for up to MAX_FRAME_SIM_S of simulation).
MAX_SPEED = 1000.0
#: Longest wait (s) for the viewer's thread to finish after the window is closed.
CLOSE_TIMEOUT_S = 5.0
KEY_SPACE = 32  # GLFW key codes
KEY_RIGHT = 262

Launcher = Callable[..., Any]


@dataclass
class ViewResult:
    """Where the viewer left the plant: time (s), physics steps done, paper state, raw
    ``qpos``/``qvel`` and the number of frames shown."""

    time: float
    steps: int
    state: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    frames: int


class _Keys:
    """Pause / single-step requests from the viewer thread's key callback."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.paused = False
        self.steps_requested = 0

    def __call__(self, keycode: int) -> None:
        with self.lock:
            if keycode == KEY_SPACE:
                self.paused = not self.paused
            elif keycode == KEY_RIGHT and self.paused:
                self.steps_requested += 1


def _default_launcher() -> Launcher:
    import mujoco.viewer  # the GLFW viewer: needs a display, imported only to open one

    return mujoco.viewer.launch_passive


def view(
    controller: Controller | None = None,
    scenario: Scenario | str | None = None,
    *,
    vehicle: VehicleSpec | str | None = None,
    speed: float = 1.0,
    duration: float | None = None,
    hold_s: float = 0.0,
    seed: int = 0,
    timestep: float = DEFAULT_TIMESTEP,
    spin_up: bool = False,
    compiled: bool | None = None,
    launch: Launcher | None = None,
    on_frame: Callable[[Any, Simulator], None] | None = None,
) -> ViewResult:
    """Show ``controller`` (``None``: open loop) on ``scenario`` live in MuJoCo's viewer.

    The loop is built by :func:`~odyssey_sim.closed_loop.build.build_run` (the run builder
    ``odyssey-sim run`` uses), so the plant, the start state and the noise are the headless
    run's.

    Parameters
    ----------
    controller, scenario, vehicle, seed, timestep, spin_up, compiled : as for
        :func:`~odyssey_sim.closed_loop.runner.run_closed_loop` (``vehicle`` defaults to the
        controller's, or the default vehicle without a controller; ``scenario`` to the
        vehicle's default scenario).
    speed : simulated seconds per wall-clock second (> 0, at most :data:`MAX_SPEED`).
    duration : stop stepping after this much simulated time (s); ``None`` runs until the
        window is closed.
    hold_s : after ``duration``, keep the window open this long (wall s), then close it;
        ``None`` keeps it open until the user closes it.
    launch : the viewer launcher (default ``mujoco.viewer.launch_passive``; tests pass a fake).
    on_frame : called as ``on_frame(handle, sim)`` after each frame's ``sync``.
    """
    speed = real_number(speed, "speed", low=0.0, low_open=True, high=MAX_SPEED)
    if hold_s is not None:
        hold_s = real_number(hold_s, "hold_s", low=0.0, high=1e6)
    options = RunOptions(
        scenario=scenario,
        vehicle=vehicle,
        duration=duration,
        seed=seed,
        timestep=timestep,
        spin_up=spin_up,
        compiled=compiled,
    )
    # no log and no fast path: the window may stay open for any length of simulated time
    built = build_run(controller, options, log=False, fast=False)
    sim, loop = built.sim, built.loop
    if controller is None:
        loop.command(PlantCommand())
    dt = sim.dt
    end_step = None if duration is None else max(1, int(round(built.options.duration / dt)))
    single = 1 if loop.period is None else max(1, int(round(loop.period / dt)))
    max_chunk = max(1, int(round(MAX_FRAME_SIM_S / dt)))
    brighten(sim.model)
    keys = _Keys()
    before = set(threading.enumerate())
    handle = (launch or _default_launcher())(
        sim.model, sim.data, key_callback=keys, show_left_ui=False, show_right_ui=False
    )
    # the viewer's render thread: joined after close(), or the interpreter's exit would
    # terminate GLFW under a thread still swapping buffers (an X error or a crash)
    viewer_threads = [t for t in threading.enumerate() if t not in before]
    frames = 0
    try:
        with handle.lock():
            cam = handle.cam
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = sim.model.body("hull").id
            cam.distance, cam.azimuth, cam.elevation = 4.5, 135.0, -20.0
        anchor_wall, anchor_step = time.perf_counter(), 0
        done_wall = None
        was_paused = False
        while handle.is_running():
            frame_start = time.perf_counter()
            with keys.lock:
                paused, requested = keys.paused, keys.steps_requested
                keys.steps_requested = 0
            if paused:
                target = loop.steps + requested * single
            else:
                if was_paused:  # resume: real time restarts from here
                    anchor_wall, anchor_step = frame_start, loop.steps
                target = anchor_step + int(round(speed * (frame_start - anchor_wall) / dt))
                if target - loop.steps > max_chunk:  # fell behind: drop real time
                    target = loop.steps + max_chunk
                    anchor_wall, anchor_step = frame_start, target
            was_paused = paused
            if end_step is not None:
                target = min(target, end_step)
            with handle.lock():
                transfer_perturbation(sim)
                loop.advance(target)
                if handle.user_scn is not None:
                    decorate(handle.user_scn, sim.model, sim.data, clear=True)
            handle.sync()
            frames += 1
            if on_frame is not None:
                on_frame(handle, sim)
            if end_step is not None and loop.steps >= end_step:
                if done_wall is None:
                    done_wall = time.perf_counter()
                if hold_s is not None and time.perf_counter() - done_wall >= hold_s:
                    break
            pause = 1.0 / FRAME_RATE_HZ - (time.perf_counter() - frame_start)
            if pause > 0:
                time.sleep(pause)
    finally:
        handle.close()
        for thread in viewer_threads:
            thread.join(timeout=CLOSE_TIMEOUT_S)
    d = sim.data
    return ViewResult(
        time=float(d.time),
        steps=loop.steps,
        state=sim.paper_state(),
        qpos=d.qpos.copy(),
        qvel=d.qvel.copy(),
        frames=frames,
    )
