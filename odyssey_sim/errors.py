"""Exception types of the testbed.

* :class:`InputError` (a :class:`ValueError`): bad user input — the CLI prints its message on one
  line and exits with status 2.
* :class:`DivergenceError` (a :class:`RuntimeError`): the simulation blew up (NaN/inf state or a
  MuJoCo warning) — the CLI exits with status 1.
"""

from __future__ import annotations


class InputError(ValueError):
    """Invalid user input (parameter, name, path, matrix)."""


class DivergenceError(RuntimeError):
    """The simulated plant diverged (non-finite state, or MuJoCo reported instability)."""

    def __init__(self, message: str, time: float | None = None) -> None:
        super().__init__(message)
        self.time = time
