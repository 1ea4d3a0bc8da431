"""Exception types of the testbed.

* :class:`InputError` (a :class:`ValueError`): bad user input — the CLI prints its message on one
  line and exits with status 2. ``parameter`` names what was checked (a Python name such as
  ``n``), so the CLI can report the flag the user typed instead (:meth:`InputError.for_flag`).
* :class:`DivergenceError` (a :class:`RuntimeError`): the simulation blew up (NaN/inf state or a
  MuJoCo warning) — the CLI exits with status 1.
* :class:`UserCodeError` (a :class:`RuntimeError`): code the user supplied (a controller class,
  its module, a vehicle builder) raised, returned something unusable or a non-finite command,
  or called ``sys.exit`` — the CLI prints one line naming the code, the call and the simulated
  time, and exits with status 3.
* :class:`ResourceError` (a :class:`RuntimeError`): the machine ran out of something (memory,
  file descriptors, disk space) — one line, status 1, nothing partial left behind.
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


class UserCodeError(RuntimeError):
    """User-supplied code failed: it raised, returned something unusable, or exited.

    Parameters
    ----------
    message : one line naming the code (e.g. ``controller 'mymod:MyCtrl'``), the call
        (``update``) and, inside a run, the simulated time.
    owner : who the code is (``"controller 'mymod:MyCtrl'"``), for callers that reword.
    call : the method or hook that failed (``"update"``, ``"__init__"``, ``"import"``).
    time : simulated time (s) of the failing call, ``None`` outside a run.
    """

    def __init__(
        self,
        message: str,
        owner: str | None = None,
        call: str | None = None,
        time: float | None = None,
    ) -> None:
        super().__init__(message)
        self.owner = owner
        self.call = call
        self.time = time

    def __reduce__(self):  # keep the fields across processes (worker errors are pickled)
        return (type(self), (str(self), self.owner, self.call, self.time))


class ResourceError(RuntimeError):
    """The machine ran out of a resource (memory, file descriptors, disk space)."""
