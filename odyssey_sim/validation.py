"""Input checks, one module and one wording for the whole project.

Every check raises :class:`~odyssey_sim.errors.InputError` whose message starts with the name
of what was checked and states the accepted range, in one form:

* ``"<name> must be a finite number in (0, 10], got nan"``
* ``"<name> must be an integer in [1, 1000], got 2.5"``
* ``"<name> must be a finite real matrix, got NaN or inf entries"``

The error also carries ``parameter=<name>``, so the command line can replace a Python name
(``n``) by the flag the user typed (``--n``) without re-wording the message
(:meth:`~odyssey_sim.errors.InputError.for_flag`).
"""

from __future__ import annotations

import math
from numbers import Integral, Real

import numpy as np
from numpy.typing import ArrayLike, NDArray

from odyssey_sim.errors import InputError


def _bound(value: float | None, unbounded: str) -> str:
    if value is None:
        return unbounded
    return str(value) if isinstance(value, Integral) else f"{value:g}"  # 4294967295, not 4.3e9


def _interval_text(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    lo, hi = _bound(low, "-inf"), _bound(high, "inf")
    left = "(" if (low is None or low_open) else "["
    right = ")" if (high is None or high_open) else "]"
    return f"{left}{lo}, {hi}{right}"


def real_number(
    value: object,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """``float(value)`` if it is a finite real number inside the interval, else InputError.

    ``low``/``high`` are the bounds (``None`` = unbounded); ``low_open``/``high_open`` exclude
    them. Booleans, strings and complex numbers are refused.
    """
    rng = _interval_text(low, high, low_open, high_open)
    if isinstance(value, bool) or not isinstance(value, (Real, np.floating, np.integer)):
        raise InputError(f"{name} must be a finite number in {rng}, got {value!r}", name)
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{name} must be a finite number in {rng}, got {x!r}", name)
    below = low is not None and (x <= low if low_open else x < low)
    above = high is not None and (x >= high if high_open else x > high)
    if below or above:
        raise InputError(f"{name} must be a finite number in {rng}, got {value!r}", name)
    return x


def positive_number(value: object, name: str, *, allow_zero: bool = False) -> float:
    """A finite number ``> 0`` (``>= 0`` with ``allow_zero``)."""
    return real_number(value, name, low=0.0, low_open=not allow_zero)


def integer(
    value: object,
    name: str,
    *,
    low: int | None = None,
    high: int | None = None,
    allow_integral_float: bool = False,
) -> int:
    """``int(value)`` for an integer within ``[low, high]`` (an integral float such as ``4.0``
    only with ``allow_integral_float``: counts read from JSON)."""
    rng = _interval_text(low, high, False, False)
    if isinstance(value, bool):
        raise InputError(f"{name} must be an integer in {rng}, got {value!r}", name)
    if isinstance(value, (Integral, np.integer)):
        n = int(value)
    elif (
        allow_integral_float
        and isinstance(value, (float, np.floating))
        and math.isfinite(value)
        and value.is_integer()
    ):
        n = int(value)
    else:
        raise InputError(f"{name} must be an integer in {rng}, got {value!r}", name)
    if (low is not None and n < low) or (high is not None and n > high):
        raise InputError(f"{name} must be an integer in {rng}, got {value!r}", name)
    return n


def boolean(value: object, name: str) -> bool:
    """``value`` if it is exactly ``True`` or ``False``."""
    if not isinstance(value, bool):
        raise InputError(f"{name} must be True or False, got {value!r}", name)
    return value


def choice(value: object, name: str, choices: tuple[str, ...]) -> str:
    """``value`` if it is one of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise InputError(f"{name} must be one of {', '.join(choices)}; got {value!r}", name)
    return value


def finite_vector(value: object, name: str, length: int | None = None) -> tuple[float, ...]:
    """A tuple of finite floats (of ``length`` entries when given)."""
    shape = f"{length} finite numbers" if length is not None else "finite numbers"
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be {shape}, got {value!r}", name) from None
    if np.iscomplexobj(value) or arr.ndim != 1 or (length is not None and arr.size != length):
        raise InputError(f"{name} must be {shape}, got {value!r}", name)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be {shape}, got NaN or inf entries", name)
    return tuple(float(v) for v in arr)


def finite_matrix(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """``value`` as a finite real 2-D float array, else :class:`InputError` naming ``name``.

    A scalar becomes a 1x1 matrix and a vector a column; complex input is refused (casting
    would drop the imaginary part silently).
    """
    if np.iscomplexobj(value):
        raise InputError(f"{name} must be a finite real matrix, got complex entries", name)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be a finite real matrix: {exc}", name) from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise InputError(f"{name} must be a finite real matrix, got shape {arr.shape}", name)
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite real matrix, got NaN or inf entries", name)
    return arr


def weight_matrix(value: ArrayLike, size: int, name: str) -> NDArray[np.float64]:
    """A ``size × size`` weight from a full matrix, a length-``size`` diagonal or a scalar.

    Definiteness is checked by :mod:`odyssey_sim.linear.design`.
    """
    if np.iscomplexobj(value):
        raise InputError(f"{name} must be a finite real matrix, got complex entries", name)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"{name} must be a {size}-vector (diagonal) or a {size}x{size} matrix, got {value!r}",
            name,
        ) from None
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape == (size,):
        arr = np.diag(arr)
    if arr.shape != (size, size):
        raise InputError(
            f"{name} must be a {size}-vector (diagonal) or a {size}x{size} matrix, "
            f"got shape {arr.shape}",
            name,
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be a finite real matrix, got NaN or inf entries", name)
    return arr
