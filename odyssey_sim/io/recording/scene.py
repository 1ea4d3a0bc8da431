"""The 3-D scene of a recording, generated from the compiled MuJoCo model and the trajectory.

Nothing here knows a particular vehicle: the hull is body ``hull``; each azimuth unit of
``traj.unit_names`` is the body and hinge joint of that name; each thruster of
``traj.thruster_names`` is the site and actuator of that name; the ideal wrench is site
``ideal_wrench`` with actuators ``ideal_X``, ``ideal_Y``, ``ideal_Z`` when the model has them
(:mod:`odyssey_sim.plant.mjcf` generates exactly these names).

Entities (MuJoCo world frame: ``x`` forward, ``y`` port, ``z`` up, ``rr.ViewCoordinates.FLU``)::

    /world                          ViewCoordinates FLU (static)
    /world/setpoint                 Points3D at the origin (static)
    /world/trail                    LineStrips3D of the CG path (static, sent at the end)
    /world/hull                     Transform3D columns: translation pos_mj, quaternion quat_mj
    /world/hull/geom/<geom>         the hull body's geoms at their MJCF size
    /world/hull/<unit>              Transform3D columns, relative to the parent body
    /world/hull/<unit>/geom/<geom>  the unit's geoms (they turn with it)
    /world/<body>/thrust/<thruster> Arrows3D: origin = site position (static), vector columns
    /world/hull/ideal_wrench        Arrows3D: the delivered ideal force (when the model has it)

Unit pose. With body position ``p_b``, orientation ``q_b`` (relative to the parent body), hinge
axis ``a`` through the anchor ``c`` (body frame) and hinge angle ``phi = alpha - qpos0``::

    q = q_b * q(a, phi),        p = p_b + R(q_b) (c - R(a, phi) c)

(rotation about an axis through ``c``, not through the body origin).

Force arrows. An actuator on a site applies ``f * gear[:3]`` in the site frame, so thruster
``j``'s arrow is ``ARROW_SCALE * f_j(t) * R(q_site) gear_j[:3]`` in its body's frame, drawn
from the site; as a child of its unit it turns with it. The ideal force is the sum of the
``ideal_X..Z`` actuators' ``f_k R(q_site) gear_k[:3]``. Arrow vectors are in MuJoCo body axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
import rerun as rr

from odyssey_sim.closed_loop.trajectory import Trajectory
from odyssey_sim.errors import InputError
from odyssey_sim.plant.mjcf import IDEAL_ACTUATORS

__all__ = ["ARROW_SCALE", "MAX_TRAIL_POINTS", "SceneLayout", "scene_layout"]

#: Thrust-arrow length per newton (m/N): 100 N draws a 1 m arrow.
ARROW_SCALE = 0.01
#: At most this many points in the static CG trail (evenly decimated, last point kept).
MAX_TRAIL_POINTS = 20_000
#: Child-entity folders of a body: no unit may take these names.
_RESERVED = ("geom", "thrust", "ideal_wrench")
_SETPOINT_COLOR = (140, 140, 140)
_IDEAL_COLOR = (220, 40, 220)
#: Arrow colours, cycled over the thrusters in column order.
_PALETTE = (
    (220, 40, 40),
    (40, 180, 60),
    (40, 90, 220),
    (240, 140, 20),
    (150, 60, 200),
    (20, 170, 170),
)


# ---- quaternions (MuJoCo order w, x, y, z) -------------------------------------------------------
def wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """MuJoCo ``[w, x, y, z]`` -> Rerun ``[x, y, z, w]``."""
    return np.asarray(q, dtype=float)[..., [1, 2, 3, 0]]


def quat_rotate(q_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector(s) ``v`` by unit quaternion(s) ``q`` (MuJoCo order), broadcasting."""
    q = np.asarray(q_wxyz, dtype=float)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of MuJoCo-order quaternions, broadcasting."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


# ---- geoms ---------------------------------------------------------------------------------------
def _rgb(model: mujoco.MjModel, gid: int) -> list[int]:
    mat = int(model.geom_matid[gid])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[gid]
    return [int(round(255 * float(c))) for c in rgba[:4]]


def geom_archetype(model: mujoco.MjModel, gid: int, fill_mode: Any) -> Any | None:
    """A Rerun archetype drawing MuJoCo geom ``gid`` in its body frame (None if unsupported)."""
    gtype = int(model.geom_type[gid])
    size = np.asarray(model.geom_size[gid], dtype=float)
    pos = np.asarray(model.geom_pos[gid], dtype=float)
    quat = np.asarray(model.geom_quat[gid], dtype=float)
    color = [_rgb(model, gid)]
    xyzw = [wxyz_to_xyzw(quat)]
    g = mujoco.mjtGeom
    if gtype in (g.mjGEOM_ELLIPSOID, g.mjGEOM_SPHERE):
        half = size if gtype == g.mjGEOM_ELLIPSOID else np.full(3, size[0])
        return rr.Ellipsoids3D(
            half_sizes=[half], centers=[pos], quaternions=xyzw, colors=color, fill_mode=fill_mode
        )
    if gtype == g.mjGEOM_BOX:
        return rr.Boxes3D(
            half_sizes=[size], centers=[pos], quaternions=xyzw, colors=color, fill_mode=fill_mode
        )
    if gtype == g.mjGEOM_CYLINDER:  # both: axis = local z, centred
        return rr.Cylinders3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            centers=[pos],
            quaternions=xyzw,
            colors=color,
            fill_mode=fill_mode,
        )
    if gtype == g.mjGEOM_CAPSULE:  # Rerun's capsule starts at its origin and extends along +z
        start = pos - quat_rotate(quat, np.array([0.0, 0.0, size[1]]))
        return rr.Capsules3D(
            lengths=[2 * size[1]],
            radii=[size[0]],
            translations=[start],
            quaternions=xyzw,
            colors=color,
        )
    return None


# ---- the layout ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class UnitPose:
    """What turns a unit's logged angle into its pose relative to its parent body."""

    name: str
    entity: str
    body_pos: np.ndarray
    body_quat: np.ndarray
    axis: np.ndarray  # unit vector, body frame
    anchor: np.ndarray
    qpos0: float
    column: int  # column of traj.unit_angle


@dataclass(frozen=True)
class Arrow:
    """One force arrow: drawn from ``origin`` in ``entity``'s parent body frame; its vector is
    ``ARROW_SCALE * force_columns @ directions`` of the trajectory's delivered forces."""

    entity: str
    label: str
    origin: np.ndarray
    directions: np.ndarray  # (c, 3): MuJoCo body-frame force per unit of each force column
    color: tuple[int, int, int]


@dataclass(frozen=True)
class SceneLayout:
    """Entities of the 3-D scene, resolved once from the model and the trajectory's names."""

    bodies: dict[int, str]  # body id -> entity path (hull and units)
    units: tuple[UnitPose, ...]
    thrusters: tuple[Arrow, ...]  # column j of thrust_actual -> thrusters[j]
    ideal: Arrow | None  # columns 0..2 of ideal_wrench_actual


def _obj_id(model: mujoco.MjModel, kind: str, name: str) -> int:
    try:
        return int(getattr(model, kind)(name).id)
    except KeyError:
        raise InputError(f"the MuJoCo model has no {kind} named {name!r}", "model") from None


def scene_layout(
    model: mujoco.MjModel, unit_names: Sequence[str], thruster_names: Sequence[str]
) -> SceneLayout:
    """Resolve the entities of every body, unit and thruster by name (:class:`InputError` if
    the model lacks one: the trajectory was not run on this model)."""
    hull = _obj_id(model, "body", "hull")
    bodies = {hull: "world/hull"}
    units: list[UnitPose] = []
    pending = list(enumerate(unit_names))
    while pending:  # parents first, so a unit carried by a unit nests under it
        progressed = False
        for item in list(pending):
            col, name = item
            if name in _RESERVED:
                raise InputError(f"azimuth unit name {name!r} is reserved in recordings", "model")
            bid = _obj_id(model, "body", name)
            parent = int(model.body_parentid[bid])
            if parent not in bodies:
                continue
            jid = _obj_id(model, "joint", name)
            if int(model.jnt_bodyid[jid]) != bid or (
                int(model.jnt_type[jid]) != mujoco.mjtJoint.mjJNT_HINGE
            ):
                raise InputError(f"joint {name!r} is not a hinge of body {name!r}", "model")
            axis = np.asarray(model.jnt_axis[jid], dtype=float)
            bodies[bid] = f"{bodies[parent]}/{name}"
            units.append(
                UnitPose(
                    name=name,
                    entity=bodies[bid],
                    body_pos=np.asarray(model.body_pos[bid], dtype=float),
                    body_quat=np.asarray(model.body_quat[bid], dtype=float),
                    axis=axis / np.linalg.norm(axis),
                    anchor=np.asarray(model.jnt_pos[jid], dtype=float),
                    qpos0=float(model.qpos0[model.jnt_qposadr[jid]]),
                    column=col,
                )
            )
            pending.remove(item)
            progressed = True
        if not progressed:
            names = ", ".join(n for _, n in pending)
            raise InputError(f"azimuth unit bodies {names} do not hang from body 'hull'", "model")
    thrusters = []
    for j, name in enumerate(thruster_names):
        site = _obj_id(model, "site", name)
        act = _obj_id(model, "actuator", name)
        body = int(model.site_bodyid[site])
        if body not in bodies:
            raise InputError(f"thruster site {name!r} is on neither the hull nor a unit", "model")
        thrusters.append(_site_arrow(model, site, [act], f"{bodies[body]}/thrust/{name}", name, j))
    ideal = None
    if _has(model, "site", "ideal_wrench"):
        site = _obj_id(model, "site", "ideal_wrench")
        acts = [_obj_id(model, "actuator", a) for a in IDEAL_ACTUATORS[:3]]
        body = int(model.site_bodyid[site])
        ideal = _site_arrow(
            model, site, acts, f"{bodies.get(body, 'world/hull')}/ideal_wrench", "ideal force", -1
        )
    return SceneLayout(bodies, tuple(units), tuple(thrusters), ideal)


def _has(model: mujoco.MjModel, kind: str, name: str) -> bool:
    try:
        getattr(model, kind)(name)
    except KeyError:
        return False
    return True


def _site_arrow(
    model: mujoco.MjModel, site: int, actuators: list[int], entity: str, label: str, j: int
) -> Arrow:
    q_site = np.asarray(model.site_quat[site], dtype=float)
    dirs = np.stack([quat_rotate(q_site, model.actuator_gear[a][:3]) for a in actuators])
    color = _IDEAL_COLOR if j < 0 else _PALETTE[j % len(_PALETTE)]
    return Arrow(entity, label, np.asarray(model.site_pos[site], dtype=float), dirs, color)


# ---- what is sent --------------------------------------------------------------------------------
def unit_transforms(unit: UnitPose, angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(translation (N, 3), quaternion wxyz (N, 4)) of ``unit`` relative to its parent body."""
    phi = np.asarray(angle, dtype=float) - unit.qpos0
    q_hinge = np.column_stack([np.cos(phi / 2), np.outer(np.sin(phi / 2), unit.axis)])
    quat = quat_mul(unit.body_quat[None, :], q_hinge)
    trans = unit.body_pos + quat_rotate(
        unit.body_quat, unit.anchor - quat_rotate(q_hinge, unit.anchor)
    )
    return trans, quat


def arrow_vectors(arrow: Arrow, forces: np.ndarray) -> np.ndarray:
    """(N, 3) arrow vectors (m) of (N, c) delivered forces (N)."""
    return ARROW_SCALE * np.asarray(forces, dtype=float).reshape(len(forces), -1) @ arrow.directions


def log_static_scene(rec: rr.RecordingStream, model: mujoco.MjModel, layout: SceneLayout) -> None:
    """View coordinates, set-point, every hull and unit geom, the arrows' fixed origins."""
    rec.log("world", rr.ViewCoordinates.FLU, static=True)  # right-handed, z up, x forward
    rec.log(
        "world/setpoint",
        rr.Points3D(
            [[0.0, 0.0, 0.0]], radii=0.04, colors=[_SETPOINT_COLOR], labels=["hover set-point"]
        ),
        static=True,
    )
    hull_id = next(iter(layout.bodies))
    see_through = rr.components.FillMode.TransparentFillMajorWireframe
    solid = rr.components.FillMode.Solid
    for gid in range(model.ngeom):
        body = int(model.geom_bodyid[gid])
        if body not in layout.bodies:
            continue
        # the hull shell is see-through so that the units inside it stay visible
        shell = body == hull_id and int(model.geom_type[gid]) == mujoco.mjtGeom.mjGEOM_ELLIPSOID
        arch = geom_archetype(model, gid, see_through if shell else solid)
        if arch is not None:
            name = model.geom(gid).name or f"geom_{gid}"
            rec.log(f"{layout.bodies[body]}/geom/{name}", arch, static=True)
    for arrow in (*layout.thrusters, *([layout.ideal] if layout.ideal else [])):
        rec.log(
            arrow.entity,
            rr.Arrows3D.from_fields(
                origins=[arrow.origin], radii=[0.015], colors=[arrow.color], labels=[arrow.label]
            ),
            static=True,
        )


def send_poses_and_arrows(
    rec: rr.RecordingStream, layout: SceneLayout, traj: Trajectory, idx: np.ndarray, index: list
) -> None:
    """Hull and unit transforms and every arrow's vectors at the samples ``idx``."""
    rec.send_columns(
        "world/hull",
        indexes=index,
        columns=rr.Transform3D.columns(
            translation=np.asarray(traj.pos_mj, dtype=float)[idx],
            quaternion=wxyz_to_xyzw(np.asarray(traj.quat_mj)[idx]),
        ),
    )
    angles = np.asarray(traj.unit_angle, dtype=float)
    for unit in layout.units:
        trans, quat = unit_transforms(unit, angles[idx, unit.column])
        rec.send_columns(
            unit.entity,
            indexes=index,
            columns=rr.Transform3D.columns(translation=trans, quaternion=wxyz_to_xyzw(quat)),
        )
    thrust = np.asarray(traj.thrust_actual, dtype=float)[idx]
    for j, arrow in enumerate(layout.thrusters):
        rec.send_columns(
            arrow.entity,
            indexes=index,
            columns=rr.Arrows3D.columns(vectors=arrow_vectors(arrow, thrust[:, j])),
        )
    if layout.ideal is not None:
        ideal = np.asarray(traj.ideal_wrench_actual, dtype=float)[idx, :3]
        rec.send_columns(
            layout.ideal.entity,
            indexes=index,
            columns=rr.Arrows3D.columns(vectors=arrow_vectors(layout.ideal, ideal)),
        )


def log_trail(rec: rr.RecordingStream, pos_mj: np.ndarray) -> None:
    """The static CG path (evenly decimated to :data:`MAX_TRAIL_POINTS`, non-finite dropped)."""
    trail = np.asarray(pos_mj, dtype=float)
    if len(trail) > MAX_TRAIL_POINTS:  # first and last points kept
        trail = trail[np.linspace(0, len(trail) - 1, MAX_TRAIL_POINTS).round().astype(int)]
    trail = trail[np.all(np.isfinite(trail), axis=1)]
    rec.log(
        "world/trail",
        rr.LineStrips3D([trail], radii=0.005, colors=[(60, 160, 255)], labels=["CG path"]),
        static=True,
    )
