"""Scene decorations for MuJoCo's viewer and renderer: thrust arrows and the set-point.

Shared by the live viewer (``viewer.user_scn``) and the offscreen strips
(:mod:`odyssey_sim.io.frames`, ``Renderer.scene``). Everything is read from the compiled model,
so any vehicle works: every actuator with a *site* transmission and a force part in its gear
is a thruster whose world force is ::

    F = actuator_force * site_xmat @ gear[0:3]        (N, world frame, MuJoCo z up)

drawn as an arrow from the site of length ``|F| * THRUST_SCALE_M_PER_N``, pointing the way
the thruster pushes the vehicle. The set-point (the paper's hover at the origin, ``x = 0``)
is a translucent marker with a short arrow along the heading it holds (``+x``).
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np

#: Arrow length per newton (m/N) [G]: 100 N, one Odyssey IV thruster's full thrust, draws 1.5 m,
#: 3/4 of the 2 m hull: 20 N already clears the 0.3 m pod it starts in; it stays on screen.
THRUST_SCALE_M_PER_N = 0.015
#: Arrow shaft width (m) [G]: half the 0.06 m thruster pod radius drawn in the MJCF.
ARROW_WIDTH_M = 0.03
#: Forces below this (N) draw no arrow (a zero-length connector is degenerate).
MIN_DRAWN_N = 0.05
THRUST_RGBA = (1.0, 0.25, 0.1, 1.0)  # physical thrusters: red-orange
IDEAL_RGBA = (0.1, 0.8, 1.0, 1.0)  # ideal body-force actuators (direct LQR): cyan
SETPOINT_RGBA = (0.1, 0.9, 0.3, 0.2)  # set-point ghost hull: translucent green
#: Headlight of the rendered scene [G]: MuJoCo's default (ambient 0.1, diffuse 0.4) leaves a
#: model without lights nearly black; this is a visual setting only (no physics).
HEADLIGHT_AMBIENT = 0.35
HEADLIGHT_DIFFUSE = 0.75


def force_actuators(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the actuators that push at a site (a non-zero force part of the gear)."""
    site = model.actuator_trntype == mujoco.mjtTrn.mjTRN_SITE
    pushes = np.linalg.norm(model.actuator_gear[:, :3], axis=1) > 0
    return np.flatnonzero(site & pushes)


def thrust_vectors(
    model: mujoco.MjModel, data: mujoco.MjData, forces: Mapping[str, float] | None = None
) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(actuator name, site position, world force)`` of every site actuator (m, N).

    ``forces`` by actuator name overrides ``data.actuator_force`` (a replayed trajectory's
    logged thrust); actuators it leaves out use ``data.actuator_force``.
    """
    out = []
    for a in force_actuators(model):
        name = model.actuator(a).name
        level = data.actuator_force[a] if forces is None else forces.get(name, 0.0)
        site = model.actuator_trnid[a, 0]
        direction = data.site_xmat[site].reshape(3, 3) @ model.actuator_gear[a, :3]
        out.append((name, data.site_xpos[site].copy(), float(level) * direction))
    return out


def _add_geom(scene: mujoco.MjvScene) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None  # the scene is full: drop the decoration rather than fail the run
    geom = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return geom


def add_arrow(
    scene: mujoco.MjvScene, start: np.ndarray, end: np.ndarray, rgba: tuple[float, ...]
) -> None:
    """An arrow from ``start`` to ``end`` (world, m)."""
    geom = _add_geom(scene)
    if geom is None:
        return
    mujoco.mjv_initGeom(
        geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
        np.asarray(rgba, dtype=np.float32),
    )  # fmt: skip
    mujoco.mjv_connector(
        geom, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH_M, np.asarray(start, float),
        np.asarray(end, float),
    )  # fmt: skip


def add_thrust_arrows(
    scene: mujoco.MjvScene,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    forces: Mapping[str, float] | None = None,
    scale: float = THRUST_SCALE_M_PER_N,
) -> int:
    """Draw every thruster's force (:func:`thrust_vectors`); returns the arrows drawn."""
    drawn = 0
    for name, pos, force in thrust_vectors(model, data, forces):
        if np.linalg.norm(force) < MIN_DRAWN_N:
            continue
        rgba = IDEAL_RGBA if name.startswith("ideal_") else THRUST_RGBA
        add_arrow(scene, pos, pos + scale * force, rgba)
        drawn += 1
    return drawn


def add_setpoint(
    scene: mujoco.MjvScene, model: mujoco.MjModel, position: np.ndarray | None = None
) -> None:
    """The hover set-point (world, m; default the origin, level): a translucent ghost of the
    hull geom (an ellipsoid of its size) and an arrow along the heading it holds (+x)."""
    p = np.zeros(3) if position is None else np.asarray(position, dtype=float)
    geom = _add_geom(scene)
    try:
        size = model.geom("hull").size.copy()
        kind = mujoco.mjtGeom(int(model.geom("hull").type[0]))
    except KeyError:  # a model without a geom named hull: a 0.3 m sphere
        size, kind = np.array([0.3, 0.0, 0.0]), mujoco.mjtGeom.mjGEOM_SPHERE
    if geom is not None:
        mujoco.mjv_initGeom(
            geom, kind, size, p, np.eye(3).ravel(), np.asarray(SETPOINT_RGBA, dtype=np.float32)
        )
    add_arrow(scene, p, p + np.array([1.4 * size[0], 0.0, 0.0]), SETPOINT_RGBA)


def brighten(model: mujoco.MjModel) -> None:
    """Raise the headlight (:data:`HEADLIGHT_AMBIENT`, :data:`HEADLIGHT_DIFFUSE`): visual only."""
    model.vis.headlight.ambient[:] = HEADLIGHT_AMBIENT
    model.vis.headlight.diffuse[:] = HEADLIGHT_DIFFUSE


def decorate(
    scene: mujoco.MjvScene,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    *,
    forces: Mapping[str, float] | None = None,
    setpoint: np.ndarray | None = None,
    clear: bool = False,
) -> None:
    """Set-point and thrust arrows added to ``scene`` (``clear``: drop its geoms first, for a
    user scene redrawn every frame)."""
    if clear:
        scene.ngeom = 0
    add_setpoint(scene, model, setpoint)
    add_thrust_arrows(scene, model, data, forces)
