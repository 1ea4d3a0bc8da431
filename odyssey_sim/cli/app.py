"""``odyssey-sim``: the top-level parser, ``main()``, error handling and exit statuses.

Each command lives in its own module of this package (:data:`COMMAND_MODULES`), which adds its
parser (``add_parser(sub)``) and sets ``handler``; a module imports its heavy dependencies
(MuJoCo, Rerun, matplotlib, python-control) only inside the handler, so ``--help`` is fast
and needs none of them.

Exit status: 0 ok; 1 divergence, regression or a failure that is not the user's input (a
worker killed, out of memory, file descriptors or disk space, an output folder removed during
the run, standard output on a full device: one line, nothing partial); 2 bad input (one line
on stderr, no traceback, nothing written); 3 the user's own code failed (a controller or
vehicle module that raised, returned something unusable or exited; one line naming it, the
call and the simulated time); 130 on SIGINT and 143 on SIGTERM (within 2 s, no partial
output, no worker left).

Signals: SIGINT and SIGTERM become exceptions in the main thread, so every ``finally`` runs:
staged outputs are removed (:class:`odyssey_sim.io.outputs.OutputSet`) and worker processes
are terminated and joined (:mod:`odyssey_sim.studies.parallel`). Further signals are ignored
during that cleanup; an interrupt that surfaces inside a callback Python cannot propagate from
(a weakref finaliser) is raised again in the normal flow; and a watchdog thread ends the
process after :data:`WATCHDOG_S` should the cleanup itself be stuck (removing staged files
and killing workers first).

Resources: ``SIGXFSZ`` is ignored while a command runs, so a file size limit
(``ulimit -f``) makes a write fail with ``EFBIG`` (reported like a full disk) instead of
killing the process with a core dump. Standard output is written through :class:`_Stdout`,
which tells its own write errors from those of files.

Environment: the commands render nothing, so ``MUJOCO_GL`` is set to ``disable`` (an unusable
value would otherwise make ``import mujoco`` fail) and ``MPLBACKEND`` to ``Agg`` (figures are
written to files; a bad backend name would make ``import matplotlib`` fail). Text that the
terminal's encoding cannot show (``Δ`` on an ASCII terminal) is backslash-escaped, not an
error.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from odyssey_sim import __version__, interrupts, watchdog
from odyssey_sim.cli.common import CLIParser
from odyssey_sim.errors import DivergenceError, InputError, ResourceError, UserCodeError
from odyssey_sim.io import outputs

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2
EXIT_USER_CODE = 3
EXIT_SIGINT = 130
EXIT_SIGTERM = 143
#: Set (to anything) to let an internal error raise with its traceback instead of one line.
DEBUG_ENV = "ODYSSEY_SIM_DEBUG"
#: Seconds after the first signal by which the process has exited, cleanup or not.
WATCHDOG_S = 1.5

#: One module per command, each with ``add_parser(sub)``.
COMMAND_MODULES: tuple[str, ...] = (
    "odyssey_sim.cli.run",
    "odyssey_sim.cli.linearize",
    "odyssey_sim.cli.sweep",
    "odyssey_sim.cli.robustness",
    "odyssey_sim.cli.check",
    "odyssey_sim.cli.figures",
    "odyssey_sim.cli.noise",
    "odyssey_sim.cli.vehicles",
    "odyssey_sim.cli.view",
    "odyssey_sim.cli.timescale",
    "odyssey_sim.cli.failures",
)


class Terminated(BaseException):
    """SIGTERM, raised in the main thread (a BaseException like KeyboardInterrupt, so that
    ``except Exception`` blocks do not swallow it)."""


def build_parser() -> argparse.ArgumentParser:
    parser = CLIParser(
        prog="odyssey-sim",
        description="Odyssey IV hovering-control testbed (Hover, linearized hovering control "
        "with azimuthing thrusters) on MuJoCo. Run `odyssey-sim COMMAND --help` for a "
        "command's options.",
    )
    parser.add_argument("--version", action="version", version=f"odyssey-sim {__version__}")
    sub = parser.add_subparsers(
        dest="command", required=True, parser_class=CLIParser, metavar="COMMAND"
    )
    for module in COMMAND_MODULES:
        importlib.import_module(module).add_parser(sub)
    return parser


def _safe_streams() -> None:
    """Unencodable characters are escaped instead of raising UnicodeEncodeError."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError):  # a closed or detached stream
                pass


def _prepare_environment() -> None:
    os.environ["MUJOCO_GL"] = "disable"
    os.environ["MPLBACKEND"] = "Agg"


class _SignalState:
    def __init__(self) -> None:
        self.signum: int | None = None
        self.reported = threading.Lock()
        self.watchdog: threading.Timer | None = None


#: The signal state of the ``main`` running now (``None`` outside it).
_ACTIVE: _SignalState | None = None


def _signalled() -> bool:
    """Whether SIGINT/SIGTERM has arrived during the running ``main``: then whatever error a
    command reports is the interrupt's consequence, and the interrupt is what to report."""
    return _ACTIVE is not None and _ACTIVE.signum is not None


def _message(signum: int) -> tuple[str, int]:
    if signum == signal.SIGINT:
        return "odyssey-sim: interrupted", EXIT_SIGINT
    return "odyssey-sim: terminated", EXIT_SIGTERM


def _hard_exit(state: _SignalState) -> None:
    """The watchdog: the main thread did not finish its cleanup in time."""
    from odyssey_sim.io import outputs
    from odyssey_sim.studies import parallel

    outputs.discard_all()
    parallel.kill_all()
    from odyssey_sim.cli import _stop_forkserver

    _stop_forkserver()
    assert state.signum is not None
    text, code = _message(state.signum)
    if state.reported.acquire(blocking=False):
        try:
            os.write(2, (text + "\n").encode())
        except OSError:
            pass
    os._exit(code)


@contextmanager
def _signals() -> Iterator[_SignalState]:
    """SIGINT -> KeyboardInterrupt, SIGTERM -> :class:`Terminated` while ``main`` runs."""
    state = _SignalState()
    if threading.current_thread() is not threading.main_thread():
        yield state  # signal handlers can only be set from the main thread
        return

    def handler(signum: int, frame: object) -> None:
        # the first signal decides the exit status; later ones must not cut its cleanup short
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if state.signum is None:
            state.signum = signum
            state.watchdog = threading.Timer(WATCHDOG_S, _hard_exit, args=(state,))
            state.watchdog.daemon = True
            state.watchdog.start()
        exc = KeyboardInterrupt() if state.signum == signal.SIGINT else Terminated()
        if interrupts.active():  # a section that must finish first raises it at its end
            interrupts.postpone(exc)
            return
        raise exc

    def unraisable(info: Any) -> None:
        # The exception surfaced inside a callback that cannot propagate it (a weakref
        # finaliser, importlib's module-lock callback, a __del__): Python would print it as
        # "Exception ignored ..." and carry on. Raise it again at the next bytecode of the
        # normal flow instead: re-arm the handler and signal ourselves.
        if state.signum is not None and isinstance(info.exc_value, (KeyboardInterrupt, Terminated)):
            signal.signal(state.signum, handler)
            os.kill(os.getpid(), state.signum)
            return
        old_hook(info)

    global _ACTIVE
    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    watchdog.start(WATCHDOG_S + 0.4)  # when even the thread cannot run (odyssey_sim.watchdog)
    old_hook = sys.unraisablehook
    sys.unraisablehook = unraisable
    previous, _ACTIVE = _ACTIVE, state
    try:
        yield state
    finally:
        _ACTIVE = previous
        if state.watchdog is not None:
            state.watchdog.cancel()
        sys.unraisablehook = old_hook
        # a command that completed in a process that ends with it: a late signal must not turn
        # its finished output into a death by signal (odyssey_sim.cli.entry)
        from odyssey_sim.cli import ends_process

        done = state.signum is None and ends_process()
        for s, h in old.items():
            signal.signal(s, signal.SIG_IGN if done else h)


class StdoutError(Exception):
    """Writing standard output failed (a full device, an I/O error); ``cause`` is the
    ``OSError``."""

    def __init__(self, cause: OSError) -> None:
        super().__init__(str(cause))
        self.cause = cause


class _Stdout:
    """``sys.stdout`` for the time of a command: the same stream, whose write errors (other
    than a reader gone away) become :class:`StdoutError`."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise StdoutError(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise StdoutError(exc) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def _silence_stdout() -> None:
    """Point fd 1 at /dev/null, so that the interpreter's last flush of what is still
    buffered cannot fail again (and print an ``Exception ignored`` traceback)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


@contextmanager
def _guarded_streams() -> Iterator[None]:
    """:class:`_Stdout` and SIGXFSZ ignored while the command runs (module docstring)."""
    old_stdout = sys.stdout
    sys.stdout = _Stdout(old_stdout)
    old_xfsz = None
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "SIGXFSZ"):
        old_xfsz = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    try:
        yield
    finally:
        if sys.stdout is not old_stdout and isinstance(sys.stdout, _Stdout):
            sys.stdout = old_stdout
        if old_xfsz is not None:
            signal.signal(signal.SIGXFSZ, old_xfsz)


def _error(text: str) -> None:
    print(f"odyssey-sim: error: {text}", file=sys.stderr)


def _one_line_warning(message: Warning | str, *args: Any, **kwargs: Any) -> None:
    """A warning (the command goes on) as one line on stderr, like the errors."""
    print(f"odyssey-sim: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    _safe_streams()
    with _signals() as state:
        try:
            # a command that completed despite a signal some library swallowed keeps its
            # status: its outputs are committed and whole; one that failed because of the
            # signal reports the signal (_main)
            return _main(argv)
        except BaseException as exc:
            # After SIGINT/SIGTERM whatever surfaces is the interrupt: the signal can land
            # inside an extension module's import (``import mujoco``), which then fails with
            # an ImportError/SystemError of its own instead of our exception.
            if not isinstance(exc, (KeyboardInterrupt, Terminated)) and state.signum is None:
                raise
            signum = state.signum if state.signum is not None else signal.SIGINT
            text, code = _message(signum)
            if state.reported.acquire(blocking=False):
                print(text, file=sys.stderr)
            return code


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a parse error already printed
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    _prepare_environment()
    try:
        with _guarded_streams():
            return _handle(args)
    except StdoutError as exc:
        if _signalled():
            raise KeyboardInterrupt from exc
        res = outputs.resource_error(exc.cause, "cannot write to standard output")
        _silence_stdout()
        _error(str(res) if res is not None else f"cannot write to standard output: {exc}")
        return EXIT_FAILURE


def _handle(args: argparse.Namespace) -> int:
    """Run the command's handler; map its errors to one line and an exit status."""
    from odyssey_sim.studies.parallel import WorkerError

    try:
        with warnings.catch_warnings():
            # numerical libraries' RuntimeWarnings (overflow in a rejected design, ...) would
            # break the one-line error contract; real failures surface as exceptions
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.showwarning = _one_line_warning  # e.g. a design unstable on the plant
            code = int(args.handler(args))
            sys.stdout.flush()  # a full device on stdout fails here at the latest
            return code
    except (
        InputError,
        DivergenceError,
        WorkerError,
        UserCodeError,
        ResourceError,
        outputs.OutputError,
    ) as exc:
        if _signalled():  # the interrupt's consequence (main reports the interrupt)
            raise KeyboardInterrupt from exc
        if isinstance(exc, DivergenceError):
            print(f"odyssey-sim: diverged: {exc}", file=sys.stderr)
            return EXIT_FAILURE
        if isinstance(exc, UserCodeError):
            _error(str(exc))
            return EXIT_USER_CODE
        _error(str(exc))
        return EXIT_BAD_INPUT if isinstance(exc, InputError) else EXIT_FAILURE
    except MemoryError:
        if _signalled():
            raise KeyboardInterrupt from None
        _error("out of memory (ask for a smaller study or a shorter run)")
        return EXIT_FAILURE
    except BrokenPipeError:
        # the reader of stdout went away (`odyssey-sim ... | head`): nothing more to say
        _silence_stdout()
        return EXIT_FAILURE
    except Exception as exc:
        if _signalled():
            raise KeyboardInterrupt from exc
        if _out_of_memory(exc):
            _error(f"out of memory{_address_space_note()} ({type(exc).__name__}: {exc})"[:300])
            return EXIT_FAILURE
        if not isinstance(exc, OSError):
            if os.environ.get(DEBUG_ENV):
                raise  # a bug: its traceback is what to report (the test suite sets this)
            _error(
                f"internal error, a bug in odyssey-sim: {type(exc).__name__}: {exc}"[:400]
                + f" ({DEBUG_ENV}=1 shows the traceback)"
            )
            return EXIT_FAILURE
        # the machine's (files, descriptors, processes), not the input's
        name = f" {exc.filename}" if exc.filename else ""
        res = outputs.resource_error(exc, f"cannot continue{name}")
        _error(str(res) if res is not None else f"{exc.strerror or exc}{name}")
        return EXIT_FAILURE


#: How native libraries say they ran out of memory (MuJoCo's FatalError, the dynamic loader).
_NATIVE_OOM = ("could not allocate memory", "failed to map segment", "cannot allocate memory")


def _out_of_memory(exc: BaseException) -> bool:
    """Whether ``exc`` is a library's way of saying it ran out of memory."""
    if isinstance(exc, MemoryError):
        return True
    text = str(exc).lower()
    if any(s in text for s in _NATIVE_OOM):
        return True
    # a shared library that cannot be loaded under an address-space limit (ulimit -v)
    return isinstance(exc, (OSError, ImportError)) and "shared object" in text and _limited_as()


def _limited_as() -> bool:
    try:
        import resource

        return resource.getrlimit(resource.RLIMIT_AS)[0] != resource.RLIM_INFINITY
    except (ImportError, OSError, ValueError):
        return False


def _address_space_note() -> str:
    if not _limited_as():
        return ""
    import resource

    return f" (address space limited to {resource.getrlimit(resource.RLIMIT_AS)[0] >> 20} MiB)"


if __name__ == "__main__":
    from odyssey_sim.cli import entry

    sys.exit(entry())
