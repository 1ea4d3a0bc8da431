"""Exception types of the testbed.

* :class:`InputError` (a :class:`ValueError`): bad user input — the CLI prints its message on one
  line and exits with status 2. ``parameter`` names what was checked (a Python name such as
  ``n``), so the CLI can report the flag the user typed instead (:meth:`InputError.for_flag`).
* :class:`DivergenceError` (a :class:`RuntimeError`): the simulation blew up (NaN/inf state or a
  MuJoCo warning) — the CLI exits with status 1.
"""

from __future__ import annotations


class InputError(ValueError):
    """Invalid user input (parameter, name, path, matrix).

    Parameters
    ----------
    message : one line, starting with the name of what was checked.
    parameter : that name, when the message starts with it (``None`` otherwise).
    """

    def __init__(self, message: str, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter

    def __reduce__(self):  # keep ``parameter`` across processes (worker errors are pickled)
        return (type(self), (str(self), self.parameter))

    def for_flag(self, flag: str) -> InputError:
        """The same error worded for the command line: the leading parameter name becomes
        ``flag`` (e.g. ``"n must be ..."`` -> ``"--n must be ..."``)."""
        text = str(self)
        if self.parameter and text.startswith(self.parameter):
            text = flag + text[len(self.parameter) :]
        return InputError(text, flag)


class DivergenceError(RuntimeError):
    """The simulated plant diverged (non-finite state, or MuJoCo reported instability)."""

    def __init__(self, message: str, time: float | None = None) -> None:
        super().__init__(message)
        self.time = time
