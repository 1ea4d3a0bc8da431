"""The held DOFs' state ``[q; q̇]`` a controller (or a study) reads from a :class:`Measurement`.

For the paper's vertical plane ``(X, Z, theta)`` it is ``Measurement.state`` itself (with the
scenario's sensor noise). Other DOFs (a DP vessel's ``(X, Y, psi)``) need the 6-DOF pose
``eta = [X, Y, Z, phi, theta, psi]`` and its rate ``eta_dot``, read from
``Measurement.pose`` / ``Measurement.pose_rate`` where the plant provides them; a measurement
without them is refused with a message naming what is missing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odyssey_sim.errors import InputError
from odyssey_sim.interfaces import Measurement
from odyssey_sim.vehicles.spec import DOF_NAMES

VERTICAL_PLANE: tuple[str, ...] = ("X", "Z", "theta")


def held_state(measurement: Measurement, dofs: Sequence[str]) -> np.ndarray:
    """``[q; q̇]`` (2d,) of ``dofs`` from ``measurement`` (m, rad, m/s, rad/s)."""
    if tuple(dofs) == VERTICAL_PLANE:
        return np.asarray(measurement.state, dtype=float)
    pose = getattr(measurement, "pose", None)
    rate = getattr(measurement, "pose_rate", None)
    if pose is None or rate is None:
        raise InputError(
            f"holding {tuple(dofs)} needs the 6-DOF pose and its rate in the measurement "
            "(Measurement.pose, Measurement.pose_rate); this plant gives only the paper state"
        )
    idx = [DOF_NAMES.index(d) for d in dofs]
    return np.concatenate((np.asarray(pose, dtype=float)[idx], np.asarray(rate, dtype=float)[idx]))
