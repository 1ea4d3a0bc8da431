"""Input validation shared by the numerical modules (one message style, one exception type)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from odyssey_sim.errors import InputError


def finite_matrix(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """``value`` as a finite real 2-D float array, else :class:`InputError` naming ``name``.

    A scalar becomes a 1x1 matrix and a vector a column; complex input is refused (casting
    would drop the imaginary part silently).
    """
    if np.iscomplexobj(value):
        raise InputError(f"{name} must be a real matrix, got complex entries")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a real numeric matrix: {exc}") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise InputError(f"{name} must be a 2-D matrix, got an array of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or inf entries")
    return arr
