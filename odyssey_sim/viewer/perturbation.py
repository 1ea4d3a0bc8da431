"""A viewer's mouse perturbation moved into the hydrodynamics, so the added mass resists it.

MuJoCo's viewer applies a mouse drag as ``data.xfrc_applied[b] = [f; tau]``: a world-frame
force ``f`` (N) at body ``b``'s centre of mass ``xipos[b]`` and a world-frame moment ``tau``
(N m). MuJoCo adds ``J_b^T [f; tau]`` to the generalized force *after* our added-mass solve
(docs/design.md §3), so the vehicle would react with its dry mass only. Instead, every step
the perturbation of every body of the vehicle is summed into one wrench about the hull
body's origin ``p_h = xpos[hull]`` (the point the hydrodynamic wrench acts at; the free
joint's translational coordinates are that point's) ::

    F = sum_b f_b,            M = sum_b tau_b + (xipos[b] - p_h) x f_b          (world)
    external_wrench = [R^T F; R^T M]                          (MuJoCo hull body frame)

with ``R`` the hull's world-from-body rotation, written into
:attr:`~odyssey_sim.plant.hydrodynamics.Hydrodynamics.external_wrench` (what
:meth:`~odyssey_sim.plant.simulator.Simulator.set_body_wrench` writes), and ``xfrc_applied``
is zeroed. On a rigid vehicle this is the same wrench; a moment about an azimuth unit's own
shaft would turn the unit against its servo instead, and is given to the hull (the servo holds
the unit to the hull at low frequency).
"""

from __future__ import annotations

import mujoco
import numpy as np


def vehicle_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the hull and every body below it (world excluded)."""
    hull = model.body("hull").id
    return np.array([b for b in range(model.nbody) if model.body_rootid[b] == hull], dtype=int)


def perturbation_wrench(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The vehicle's ``xfrc_applied`` as one ``[force; moment]`` about the hull origin, MuJoCo
    hull body frame (N, N m).

    When any is non-zero the kinematics are first recomputed from the current ``qpos``
    (``mj_kinematics``; after ``mj_step`` the stored ``xpos``/``xipos`` are one step behind),
    so the lever arms and ``R`` are those of the pose the next step starts from.
    """
    bodies = vehicle_bodies(model)
    xfrc = data.xfrc_applied[bodies]
    if not xfrc.any():
        return np.zeros(6)
    mujoco.mj_kinematics(model, data)
    hull = model.body("hull").id
    force = xfrc[:, :3].sum(axis=0)
    lever = data.xipos[bodies] - data.xpos[hull]
    moment = xfrc[:, 3:].sum(axis=0) + np.cross(lever, xfrc[:, :3]).sum(axis=0)
    rot = data.xmat[hull].reshape(3, 3)
    return np.concatenate((rot.T @ force, rot.T @ moment))


def transfer_perturbation(sim, base_wrench: np.ndarray | None = None) -> np.ndarray:
    """Move ``sim.data.xfrc_applied`` into ``sim.hydro.external_wrench`` (module docstring).

    ``sim`` is a :class:`~odyssey_sim.plant.simulator.Simulator`. The external wrench becomes
    ``base_wrench`` (default zero; MuJoCo hull body frame) plus the perturbation, and every
    body's ``xfrc_applied`` is zeroed, so MuJoCo applies nothing outside the added-mass solve.
    Returns the perturbation wrench.
    """
    model, data = sim.model, sim.data
    wrench = perturbation_wrench(model, data)
    base = np.zeros(6) if base_wrench is None else np.asarray(base_wrench, dtype=float)
    sim.hydro.external_wrench[:] = base + wrench
    data.xfrc_applied[:] = 0.0
    return wrench
