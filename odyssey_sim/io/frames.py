"""Image strips of a run: its trajectory replayed into MuJoCo and rendered offscreen.

:func:`render_strip` picks ``frames`` evenly spaced logged rows of a
:class:`~odyssey_sim.closed_loop.runner.RunResult` (first and last included), writes each
row's pose into ``qpos`` (hull position ``pos_mj``, orientation ``quat_mj`` and every unit's
accumulated angle ``unit_angle``), recomputes the kinematics (``mj_kinematics``: a replay, no
dynamics) and renders it with ``mujoco.Renderer`` from one fixed camera, with the logged
delivered thrust of every thruster (``thrust_actual``, plus the ideal wrench of an ideal-force
run) drawn as arrows and the set-point ghost (:mod:`odyssey_sim.viewer.scene`). The frames are
placed side by side in one PNG with their times (matplotlib), written atomically
(:mod:`odyssey_sim.io.outputs`).

Offscreen OpenGL: MuJoCo's ``Renderer`` takes its backend from ``MUJOCO_GL`` when ``mujoco`` is
first imported (GLFW by default, which needs a display; the CLI sets ``disable``). This module
therefore makes its own headless context, Mesa's surfaceless EGL (``mujoco.egl.GLContext``),
and renders with MuJoCo's C API (``mjv_updateScene``, ``mjr_render``, ``mjr_readPixels``); only
where EGL cannot be loaded does it fall back to ``mujoco.Renderer``.

Whether offscreen rendering works at all is found once per process by
:func:`offscreen_unavailable`, in a child process: without a usable OpenGL (no libEGL, GLFW
without a display) MuJoCo may abort the process that tries, so nothing here tries in-process
before the probe has said yes.
"""

from __future__ import annotations

import copy
import functools
import io
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from odyssey_sim.errors import InputError
from odyssey_sim.io.outputs import OutputSet
from odyssey_sim.plant.mjcf import IDEAL_ACTUATORS
from odyssey_sim.validation import integer
from odyssey_sim.viewer.scene import brighten, decorate

#: Seconds the offscreen probe may take (importing MuJoCo and making one GL context).
PROBE_TIMEOUT_S = 60.0
#: What to install where the probe fails (Debian/Ubuntu package names).
EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri"

_PROBE = """
import mujoco
from odyssey_sim.io.frames import OffscreenRenderer
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="0.1"/></worldbody></mujoco>')
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
r = OffscreenRenderer(m, 32, 32)
cam = mujoco.MjvCamera()
r.update(m, d, cam)
assert r.render().shape == (32, 32, 3)
r.close()
"""

#: Frames in a strip, and each frame's size in pixels.
DEFAULT_FRAMES = 6
FRAME_WIDTH = 320
FRAME_HEIGHT = 240


class OffscreenUnavailableError(RuntimeError):
    """MuJoCo cannot render offscreen on this machine (no usable EGL); the message says why."""


def require_offscreen() -> None:
    """Raise :class:`OffscreenUnavailableError` unless :func:`offscreen_unavailable` is ``None``."""
    reason = offscreen_unavailable()
    if reason is not None:
        raise OffscreenUnavailableError(reason)


@functools.cache
def offscreen_unavailable() -> str | None:
    """``None`` if MuJoCo can render offscreen here, else the reason, in one line.

    Tried once per process in a child process with this process's environment (a failed
    OpenGL set-up can abort the process that tries it), bounded by :data:`PROBE_TIMEOUT_S`.
    """
    try:
        probe = subprocess.run(
            [sys.executable, "-c", _PROBE],
            capture_output=True,
            text=True,
            timeout=PROBE_TIMEOUT_S,
            env=dict(os.environ),
            check=False,
        )
    except subprocess.TimeoutExpired:
        return f"the offscreen OpenGL probe did not finish within {PROBE_TIMEOUT_S:g} s"
    except OSError as exc:
        return f"the offscreen OpenGL probe could not start ({exc.strerror or exc})"
    if probe.returncode == 0:
        return None
    lines = [line.strip() for line in probe.stderr.splitlines() if line.strip()]
    cause = lines[-1] if lines else f"the probe ended with status {probe.returncode}"
    return f"offscreen rendering needs EGL (apt-get install {EGL_PACKAGES}): {cause[:200]}"


class OffscreenRenderer:
    """An offscreen OpenGL context and MuJoCo render context of ``width`` x ``height``."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        self.renderer = None
        self.ctx = None
        try:
            from mujoco.egl import GLContext  # headless; sets PyOpenGL's platform to EGL

            self.ctx = GLContext(width, height)
            self.ctx.make_current()
        except Exception:  # no EGL here (or PyOpenGL bound to another platform)
            self.ctx = None
            self.renderer = mujoco.Renderer(model, height, width)
            self.scene = self.renderer.scene
            return
        self.scene = mujoco.MjvScene(model, maxgeom=2000)
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()
        self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.mjr)
        self.rect = mujoco.MjrRect(0, 0, width, height)

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, cam: mujoco.MjvCamera) -> None:
        """Fill :attr:`scene` from ``data`` (decorations may then be added)."""
        if self.renderer is not None:
            self.renderer.update_scene(data, cam)
            return
        mujoco.mjv_updateScene(
            model, data, self.option, self.perturb, cam, mujoco.mjtCatBit.mjCAT_ALL.value,
            self.scene,
        )  # fmt: skip

    def render(self) -> np.ndarray:
        """The scene as an (H, W, 3) uint8 image, top row first."""
        if self.renderer is not None:
            return self.renderer.render().copy()
        self.ctx.make_current()
        rect = self.rect
        mujoco.mjr_render(rect, self.scene, self.mjr)
        rgb = np.empty((rect.height, rect.width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, rect, self.mjr)
        return np.flipud(rgb).copy()  # OpenGL's first row is the bottom one

    def close(self) -> None:
        if self.renderer is not None:
            self.renderer.close()
            return
        self.mjr.free()
        self.ctx.free()


def replay_camera(model: mujoco.MjModel) -> mujoco.MjvCamera:
    """A fixed camera on the set-point (origin), from the port quarter and slightly above, far
    enough (1.6x the model's extent) that half a metre of drift stays in view."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.0)
    cam.distance = 1.6 * float(model.stat.extent)
    cam.azimuth, cam.elevation = 120.0, -15.0
    return cam


def frame_rows(n_rows: int, frames: int) -> np.ndarray:
    """``frames`` row indices evenly spaced over ``n_rows`` (first and last included)."""
    return np.unique(np.round(np.linspace(0, n_rows - 1, frames)).astype(int))


def replay_row(model: mujoco.MjModel, data: mujoco.MjData, traj: Any, k: int) -> dict[str, float]:
    """Put logged row ``k`` of ``traj`` into ``data`` (pose and unit angles; kinematics only)
    and return that row's delivered force of every site actuator by name (N)."""
    data.qpos[0:3] = traj.pos_mj[k]
    data.qpos[3:7] = traj.quat_mj[k]
    for col, name in enumerate(traj.unit_names):
        data.qpos[int(model.joint(name).qposadr[0])] = traj.unit_angle[k, col]
    mujoco.mj_kinematics(model, data)
    forces = dict(zip(traj.thruster_names, map(float, traj.thrust_actual[k]), strict=True))
    for i, name in enumerate(IDEAL_ACTUATORS):
        if _has_actuator(model, name):
            forces[name] = float(traj.ideal_wrench_actual[k, i])
    return forces


def render_frames(
    result: Any, frames: int = DEFAULT_FRAMES, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The replayed frames of ``result``: ``(times (s), [H x W x 3 uint8 images])``."""
    frames = integer(frames, "frames", low=1, high=100)
    width = integer(width, "width", low=16, high=4096)
    height = integer(height, "height", low=16, high=4096)
    model, traj = getattr(result, "model", None), getattr(result, "trajectory", None)
    if model is None or traj is None or len(traj) == 0:
        raise InputError("result must be a RunResult with its model and a non-empty trajectory")
    require_offscreen()
    vis = copy.copy(model)  # brightened for rendering: the run's model keeps MuJoCo's defaults
    brighten(vis)
    data = mujoco.MjData(vis)
    rows = frame_rows(len(traj), frames)
    cam = replay_camera(model)
    images = []
    renderer = OffscreenRenderer(vis, width, height)
    try:
        for k in rows:
            forces = replay_row(vis, data, traj, int(k))
            renderer.update(vis, data, cam)
            decorate(renderer.scene, vis, data, forces=forces)
            images.append(renderer.render())
    finally:
        renderer.close()
    return traj.t[rows], images


def _has_actuator(model: mujoco.MjModel, name: str) -> bool:
    try:
        model.actuator(name)
    except KeyError:
        return False
    return True


def strip_png(times: np.ndarray, images: list[np.ndarray], title: str | None = None) -> bytes:
    """The frames side by side, each labelled with its time, as PNG bytes."""
    from matplotlib.figure import Figure  # no pyplot: no global state, no GUI backend

    h, w = images[0].shape[:2]
    dpi = 100
    fig = Figure(figsize=(len(images) * w / dpi, h / dpi + (0.45 if title else 0.25)), dpi=dpi)
    for i, (t, img) in enumerate(zip(times, images, strict=True)):
        ax = fig.add_axes((i / len(images), 0.0, 1.0 / len(images), h / dpi / fig.get_figheight()))
        ax.imshow(img, interpolation="nearest")
        ax.set_axis_off()
        ax.text(
            0.03, 0.95, f"t = {t:.1f} s", color="white", fontsize=9, va="top",
            transform=ax.transAxes,
        )  # fmt: skip
    if title:
        fig.suptitle(title, fontsize=10, y=0.99)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", facecolor="black" if not title else "white")
    return buf.getvalue()


def render_strip(
    result: Any,
    path: str | Path,
    *,
    frames: int = DEFAULT_FRAMES,
    width: int = FRAME_WIDTH,
    height: int = FRAME_HEIGHT,
    title: str | None = None,
) -> Path:
    """Write the image strip of ``result`` (a ``RunResult``) to ``path`` (PNG); returns it.

    ``path`` may also be an :class:`~odyssey_sim.io.outputs.OutputFile` of a caller's output set
    (e.g. ``odyssey-sim figures``), which then commits it with its other files.
    """
    if hasattr(path, "write_bytes") and hasattr(path, "target"):
        times, images = render_frames(result, frames, width, height)
        path.write_bytes(strip_png(times, images, title))
        return Path(path.target)
    with OutputSet() as out:
        target = out.file(path, "strip")
        times, images = render_frames(result, frames, width, height)
        target.write_bytes(strip_png(times, images, title))
        out.commit()
    return Path(path)
