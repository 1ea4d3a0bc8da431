"""The live viewer: perturbations through the added mass, the loop's schedule, and a real window.

* the frame conversion of a mouse perturbation (``xfrc_applied``) into the hydrodynamics'
  external wrench is checked against MuJoCo's own handling of ``xfrc_applied`` (added mass
  off, where both must agree) and against ``set_body_wrench`` (exactly the same step);
* the viewer loop, driven by a fake viewer, reproduces the headless run bitwise and honours
  pause / single-step;
* under Xvfb the real passive viewer runs 2 s of the split-ZOH loop: the screenshot shows the
  hull and the final state equals the headless ``run_closed_loop``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.conventions import FLIP
from odyssey_sim.plant.hydrodynamics import HydroSwitches
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.registry import make_controller
from odyssey_sim.viewer import live, scene
from odyssey_sim.viewer.perturbation import perturbation_wrench, transfer_perturbation

TILTED = np.array([0.2, -0.1, 0.3, 0.05, -0.02, 0.1])  # X, Z, theta (17 deg), rates


def _sim(**kwargs) -> Simulator:
    sim = Simulator(**kwargs)
    sim.reset(TILTED, assembly_angle=0.7, assembly_rate=2.0)
    return sim


def _push(sim: Simulator) -> None:
    """A world-frame push on the hull (force + moment) and a force on the assembly body."""
    m, d = sim.model, sim.data
    d.xfrc_applied[m.body("hull").id] = [30.0, -12.0, 45.0, 4.0, -9.0, 2.5]
    d.xfrc_applied[m.body("assembly").id] = [-8.0, 5.0, 20.0, 0.0, 0.0, 0.0]


def _step_native(sim: Simulator) -> np.ndarray:
    """One step with MuJoCo applying ``xfrc_applied`` itself (``J_b^T`` per body)."""
    sim.step(1)
    return np.concatenate((sim.data.qpos, sim.data.qvel))


def test_transfer_equals_mujoco_xfrc_without_added_mass():
    # With added mass off the hydrodynamic solve is just M^-1, so moving the push into the
    # external wrench must give MuJoCo's own response to xfrc_applied: an independent check of
    # the lever arms and the frame rotation.
    dry = HydroSwitches(added_mass=False)
    a, b = _sim(hydro=dry), _sim(hydro=dry)
    _push(a)
    native = _step_native(a)
    _push(b)
    transfer_perturbation(b)
    assert not b.data.xfrc_applied.any()
    ours = _step_native(b)
    np.testing.assert_allclose(ours, native, rtol=0, atol=1e-12)
    # and the push did something (the comparison is not of two unperturbed steps)
    c = _sim(hydro=dry)
    assert np.abs(_step_native(c) - native).max() > 1e-5


def test_transfer_equals_set_body_wrench_exactly():
    # The same wrench through Simulator.set_body_wrench (Fossen body frame at the CG): the hull
    # push is a pure force at the hull body's own CoM, so the moment about the origin is
    # lever x force, computed here by hand from the hull's inertial offset.
    a, b = _sim(), _sim()
    m = a.model
    hull = m.body("hull").id
    force_w = np.array([30.0, -12.0, 45.0])
    a.data.xfrc_applied[hull, :3] = force_w
    transfer_perturbation(a)
    mujoco.mj_kinematics(m, b.data)
    rot = b.data.xmat[hull].reshape(3, 3)
    lever_body = m.body_ipos[hull]  # CoM offset in the hull frame (MuJoCo axes)
    f_body = rot.T @ force_w
    m_body = np.cross(lever_body, f_body)
    b.set_body_wrench(tuple(FLIP @ f_body), tuple(FLIP @ m_body))
    np.testing.assert_allclose(a.hydro.external_wrench, b.hydro.external_wrench, atol=1e-12)
    np.testing.assert_allclose(_step_native(a), _step_native(b), rtol=1e-12, atol=1e-14)


def test_added_mass_resists_a_push():
    # Sign/size: a heave push accelerates the vehicle less with the added mass (heave added
    # mass ~0.9x the body mass) than MuJoCo's native xfrc_applied (dry mass only) does.
    def heave_acc(transfer: bool) -> float:
        sim = Simulator()
        sim.reset()
        before = sim.data.qvel[2]
        sim.data.xfrc_applied[sim.model.body("hull").id, 2] = 200.0
        if transfer:
            transfer_perturbation(sim)
        sim.step(1)
        return (sim.data.qvel[2] - before) / sim.dt

    wet, dry = heave_acc(True), heave_acc(False)
    spec = Simulator().vehicle
    m_total = spec.hull.mass
    z_wdot = spec.hull.added_mass_matrix()[2, 2]
    assert 0 < wet < dry
    # ratio of the inertias, to the few per cent the heave/pitch cross terms move it
    assert wet / dry == pytest.approx(m_total / (m_total + z_wdot), rel=0.05)


def test_no_perturbation_no_kinematics_call():
    sim = _sim()
    assert not perturbation_wrench(sim.model, sim.data).any()


def test_thrust_vectors_follow_the_assembly():
    # A unit at alpha = pi/2 pushes down (paper z down = MuJoCo -z): the arrow points to -z.
    from odyssey_sim.interfaces import PlantCommand, UnitCommand

    sim = Simulator(thrust_lag=False)
    sim.reset(assembly_angle=np.pi / 2)
    sim.apply_command(PlantCommand(units={"assembly": UnitCommand(thrust=(40.0, 40.0))}))
    sim.step(1)
    vecs = {name: f for name, _, f in scene.thrust_vectors(sim.model, sim.data)}
    for name in ("thruster_port", "thruster_starboard"):
        assert vecs[name][2] == pytest.approx(-40.0, rel=1e-3)
    assert np.linalg.norm(vecs["cross_bow"]) == 0.0


# ---- the viewer loop with a fake viewer (no display) ----------------------------------------
class FakeViewer:
    """The passive-viewer handle's surface that :func:`live.view` uses."""

    def __init__(self, model, data, key_callback=None, show_left_ui=True, show_right_ui=True):
        self.model, self.data, self.keys = model, data, key_callback
        self.cam = mujoco.MjvCamera()
        self.user_scn = mujoco.MjvScene(model, 1000)
        self.syncs = 0
        self.running = True
        self.script = {}  # sync number -> callable(self)

    def lock(self):
        return contextlib.nullcontext()

    def sync(self):
        self.syncs += 1
        action = self.script.get(self.syncs)
        if action is not None:
            action(self)

    def is_running(self):
        return self.running

    def close(self):
        self.running = False


def _launcher(script=None):
    made = []

    def launch(model, data, **kwargs):
        v = FakeViewer(model, data, **kwargs)
        v.script = script or {}
        made.append(v)
        return v

    return launch, made


def test_view_loop_reproduces_the_headless_run():
    launch, made = _launcher()
    res = live.view(
        make_controller("split-zoh"), "default", speed=live.MAX_SPEED, duration=1.5, launch=launch
    )
    ref = run_closed_loop(make_controller("split-zoh"), "default", duration=1.5).trajectory
    assert res.steps == 750 and res.time == pytest.approx(1.5)
    np.testing.assert_array_equal(res.qpos[0:3], ref.pos_mj[-1])
    np.testing.assert_array_equal(res.qpos[3:7], ref.quat_mj[-1])
    np.testing.assert_array_equal(res.state, ref.state[-1])
    viewer = made[0]
    assert viewer.cam.type == mujoco.mjtCamera.mjCAMERA_TRACKING
    assert viewer.user_scn.ngeom >= 2  # set-point ghost + heading arrow (+ thrust arrows)


def test_view_moves_a_mouse_push_into_the_hydrodynamics():
    seen = {}

    def push(v):  # what the viewer's sync writes for a Ctrl + right drag upwards
        v.data.xfrc_applied[v.model.body("hull").id, 2] = 100.0

    def look(v):
        seen["xfrc"] = v.data.xfrc_applied.copy()

    def run(script):
        launch, _ = _launcher(script)
        sims = []
        live.view(
            None,
            "default",
            speed=live.MAX_SPEED,
            duration=0.2,
            launch=launch,
            on_frame=lambda h, s: sims.append(s),
        )
        return sims[-1]

    pushed, free = run({1: push, 2: look}), run({})
    # the frame after the push moved it out of xfrc_applied (MuJoCo applies nothing itself)
    assert not seen["xfrc"].any()
    # and it acted through the hydrodynamics: an upward (MuJoCo +z) push raises the vehicle
    assert pushed.data.qvel[2] > free.data.qvel[2] + 1e-3


def test_pause_and_single_step():
    def pause(v):
        v.keys(live.KEY_SPACE)

    def step(v):
        v.keys(live.KEY_RIGHT)
        v.keys(live.KEY_RIGHT)

    def stop(v):
        v.running = False

    launch, _ = _launcher({1: pause, 3: step, 6: stop})
    ctrl = make_controller("split-zoh")  # period 0.25 s = 125 physics steps
    steps = []
    live.view(
        ctrl,
        "default",
        speed=1e-3,
        launch=launch,
        on_frame=lambda h, s: steps.append(round(s.time / s.dt)),
    )
    # frame 1 steps ~0 (speed 1e-3), then paused: two single steps of one period each at frame 4
    assert steps[1] == steps[0] == steps[2]
    assert steps[3] == steps[2] + 2 * 125
    assert steps[4] == steps[3]


def test_view_rejects_bad_input():
    from odyssey_sim.errors import InputError

    launch, _ = _launcher()
    with pytest.raises(InputError, match="^speed"):
        live.view(None, speed=0.0, launch=launch)
    with pytest.raises(InputError, match="^duration"):
        live.view(None, duration=-1.0, launch=launch)


def test_cli_max_speed_pinned():
    from odyssey_sim.cli import view as view_cli

    assert view_cli.MAX_SPEED == live.MAX_SPEED


def test_cli_view_without_display_is_bad_input(monkeypatch, capsys):
    from odyssey_sim.cli import main

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["odyssey-sim: error: the viewer needs a display (DISPLAY is not set)"]
    assert main(["view", "--cycle", "2"]) == 2
    assert "--cycle needs --controller" in capsys.readouterr().err


# ---- the real viewer under Xvfb ---------------------------------------------------------------
def read_xwd(path: Path) -> np.ndarray:
    """An (H, W, 3) uint8 image from an X window dump (Xvfb's ``-fbdir`` frame buffer file)."""
    raw = path.read_bytes()
    h = struct.unpack(">25I", raw[:100])
    header_size, version, pixmap_format, _, width, height = h[:6]
    byte_order, bits_per_pixel, bytes_per_line = h[7], h[11], h[12]
    masks, ncolors = h[14:17], h[19]
    assert version == 7 and pixmap_format == 2 and bits_per_pixel == 32
    dtype = "<u4" if byte_order == 0 else ">u4"
    count = height * bytes_per_line // 4
    px = np.frombuffer(raw, dtype=dtype, count=count, offset=header_size + 12 * ncolors)
    px = px.reshape(height, bytes_per_line // 4)[:, :width]
    chans = [((px & m) >> ((m & -m).bit_length() - 1)).astype(np.uint8) for m in masks]
    return np.dstack(chans)


VIEW_SCRIPT = textwrap.dedent(
    """
    import faulthandler, json, shutil, sys, time
    faulthandler.dump_traceback_later(60, exit=True)  # a hung viewer shows where it hangs
    from odyssey_sim.registry import make_controller
    from odyssey_sim.viewer.live import view

    fb, shot = sys.argv[1], sys.argv[2]
    info = {}

    def on_frame(handle, sim):
        if sim.time >= 2.0 - 1e-9 and not info:
            time.sleep(0.5)  # let the viewer thread render the last synced frame
            shutil.copyfile(fb, shot)
            vp = handle.viewport
            info["viewport"] = [vp.left, vp.bottom, vp.width, vp.height]

    r = view(make_controller("split-zoh"), "default", speed=4.0, duration=2.0, hold_s=0.2,
             on_frame=on_frame)
    print(json.dumps({"t": r.time, "qpos": r.qpos.tolist(), "qvel": r.qvel.tolist(), **info}))
    """
)


@pytest.fixture
def xvfb(tmp_path):
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb; .ci/run installs it)")
    fbdir = tmp_path / "fb"
    fbdir.mkdir()
    proc = subprocess.Popen(
        [exe, "-displayfd", "1", "-screen", "0", "1024x768x24", "-fbdir", str(fbdir),
         "-nolisten", "tcp"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        display = proc.stdout.readline().decode().strip()
        assert display.isdigit(), f"Xvfb did not report a display: {display!r}"
        yield f":{display}", fbdir / "Xvfb_screen0"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.slow
def test_viewer_under_xvfb(xvfb, tmp_path):
    display, framebuffer = xvfb
    shot = tmp_path / "viewer.xwd"
    env = {**os.environ, "DISPLAY": display, "MUJOCO_GL": "glfw"}
    out = subprocess.run(
        [sys.executable, "-c", VIEW_SCRIPT, str(framebuffer), str(shot)],
        env=env, capture_output=True, text=True, timeout=90,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])

    # the plant state equals the headless run of the same scenario and controller
    ref = run_closed_loop(make_controller("split-zoh"), "default", duration=2.0).trajectory
    qpos = np.array(got["qpos"])
    assert got["t"] == pytest.approx(2.0, abs=1e-9)
    np.testing.assert_allclose(qpos[0:3], ref.pos_mj[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(qpos[3:7], ref.quat_mj[-1], rtol=0, atol=1e-9)
    np.testing.assert_allclose(qpos[7:], ref.unit_angle[-1], rtol=0, atol=1e-9)

    # the screenshot shows the yellow hull in the middle of the viewer window
    img = read_xwd(shot).astype(int)
    from PIL import Image

    Image.fromarray(img.astype(np.uint8)).save(tmp_path / "viewer.png")
    print(f"viewer screenshot: {tmp_path / 'viewer.png'}")
    _, _, width, height = got["viewport"]
    window = img[:height, :width]  # the GLFW window sits at the screen's top-left corner
    r, g, b = window[..., 0], window[..., 1], window[..., 2]
    hull = (r > 120) & (g > 80) & (b < 0.4 * r) & (g < r)  # hull_yellow (0.95, 0.75, 0.1), lit
    assert hull.sum() > 0.01 * width * height
    ys, xs = np.nonzero(hull)
    assert abs(xs.mean() - width / 2) < width / 4
    assert abs(ys.mean() - height / 2) < height / 4
    background = window[:20, :20].reshape(-1, 3)
    assert (np.abs(window[hull] - background.mean(axis=0)).sum(axis=1) > 60).all()
