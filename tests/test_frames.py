"""Image strips: the replay puts the logged pose into MuJoCo, the arrows are the logged thrust,
and the PNG shows the vehicle in every frame."""

from __future__ import annotations

import ast
import io
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.conventions import FLIP
from odyssey_sim.errors import InputError
from odyssey_sim.io import frames
from odyssey_sim.registry import make_controller
from odyssey_sim.viewer.scene import thrust_vectors


@pytest.fixture(scope="module")
def run():
    return run_closed_loop(make_controller("split-zoh"), "default", duration=1.5)


def test_replay_row_puts_the_logged_pose_into_mujoco(run):
    traj, model = run.trajectory, run.model
    data = mujoco.MjData(model)
    hull = model.body("hull").id
    for k in (0, len(traj) // 2, len(traj) - 1):
        frames.replay_row(model, data, traj, k)
        np.testing.assert_allclose(data.xpos[hull], traj.pos_mj[k], atol=1e-12)
        rot = data.xmat[hull].reshape(3, 3)
        expected = np.zeros(9)
        mujoco.mju_quat2Mat(expected, traj.quat_mj[k] / np.linalg.norm(traj.quat_mj[k]))
        np.testing.assert_allclose(rot.ravel(), expected, atol=1e-12)


def test_arrows_sum_to_the_logged_applied_force(run):
    # Two computations of the force on the vehicle: the runner's applied_force (thrust levels
    # times the unit-turned thruster directions, body frame) and the sum of the drawn arrows
    # (the MJCF's site frames and gears, world frame) rotated into the body frame.
    traj, model = run.trajectory, run.model
    data = mujoco.MjData(model)
    hull = model.body("hull").id
    checked = 0
    for k in range(1, len(traj), 37):
        forces = frames.replay_row(model, data, traj, k)
        world = sum(f for _, _, f in thrust_vectors(model, data, forces))
        body_fossen = FLIP @ (data.xmat[hull].reshape(3, 3).T @ world)
        np.testing.assert_allclose(body_fossen, traj.applied_force[k], atol=1e-9)
        checked += np.linalg.norm(traj.applied_force[k]) > 1.0
    assert checked > 5  # not a comparison of zeros


@pytest.mark.requires_egl
@pytest.mark.slow
def test_strip_png_shows_the_vehicle_in_every_frame(run, tmp_path):
    from PIL import Image

    out = frames.render_strip(run, tmp_path / "strip.png", frames=4, title="test")
    img = np.asarray(Image.open(io.BytesIO(out.read_bytes())).convert("RGB")).astype(int)
    assert img.shape[1] == 4 * frames.FRAME_WIDTH
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    hull = (r > 120) & (g > 80) & (b < 0.4 * r) & (g < r)  # hull_yellow, lit
    for i in range(4):
        cols = slice(i * frames.FRAME_WIDTH, (i + 1) * frames.FRAME_WIDTH)
        assert hull[:, cols].sum() > 500, f"frame {i} shows no hull"


def test_frame_rows_even_and_inclusive():
    assert frames.frame_rows(751, 6).tolist() == [0, 150, 300, 450, 600, 750]
    assert frames.frame_rows(3, 6).tolist() == [0, 1, 2]


def test_bad_input_writes_nothing(run, tmp_path):
    with pytest.raises(InputError, match="^frames"):
        frames.render_strip(run, tmp_path / "a.png", frames=0)
    with pytest.raises(InputError):
        frames.render_strip(run, tmp_path)  # a folder, not a file
    with pytest.raises(InputError, match="^result"):
        frames.render_strip(object(), tmp_path / "b.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def _probe_in_child(env: dict[str, str]) -> str:
    script = "from odyssey_sim.io.frames import offscreen_unavailable as o; print(repr(o()))"
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
    )
    return out.stdout.strip().splitlines()[-1]


@pytest.mark.slow
def test_probe_reports_a_machine_without_egl_in_one_line():
    # libglvnd finds no EGL vendor library: what a machine without Mesa's EGL looks like
    env = {**os.environ, "__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/vendor.json"}
    env.pop("DISPLAY", None)
    reason = ast.literal_eval(_probe_in_child(env))
    assert reason.startswith("offscreen rendering needs EGL (apt-get install libegl1")
    assert "\n" not in reason  # one line


def test_strip_without_egl_raises_its_own_error_and_writes_nothing(run, tmp_path, monkeypatch):
    monkeypatch.setattr(frames, "offscreen_unavailable", lambda: "no EGL here")
    with pytest.raises(frames.OffscreenUnavailableError, match="no EGL here"):
        frames.render_strip(run, tmp_path / "strip.png")
    assert list(tmp_path.iterdir()) == []


def test_figures_without_egl_write_every_plot_and_say_so_once(tmp_path, monkeypatch):
    # make_figures asks the probe once; without EGL it leaves the strips out of the output set
    # (so nothing half-written) and warns once with the probe's reason
    import warnings

    from odyssey_sim.studies import sweep

    seen: dict[str, object] = {}

    def draw(files, workers, bar):  # the real drawing is the figures command's (CI runs it)
        seen.update(files)
        for target in files.values():
            target.staged.write_bytes(b"x")

    monkeypatch.setattr(frames, "offscreen_unavailable", lambda: "no EGL on this machine")
    monkeypatch.setattr(sweep, "_draw_figures", draw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        written = sweep.make_figures(tmp_path / "figs", workers=1)
    assert not any(name.endswith("-strip.png") for name in seen)
    assert {"fig2.png", "fig3.png", "fig4.png", "cycle_sweep.png"} <= set(seen)
    assert sorted(p.name for p in written) == sorted(seen)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1 and "no EGL on this machine" in messages[0]
