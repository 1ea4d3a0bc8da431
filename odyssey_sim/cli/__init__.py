"""The ``odyssey-sim`` command line: every argparse line of the project lives in this package.

:func:`main` is the console-script entry point. Before it imports anything heavy it sets
SIGINT/SIGTERM to end the process quietly (exit 130/143, one line on stderr): until
:func:`odyssey_sim.cli.app.main` installs its own handlers nothing has been written and no
worker started, so there is nothing to clean up — but Python's default would print a
``KeyboardInterrupt`` traceback from the middle of an import.

:func:`entry` (the console script, ``python -m odyssey_sim.cli``) is :func:`main` for a process
that ends with the command: once the command has completed, a signal that arrives while Python
tears down is ignored, so a finished command's complete output keeps its status instead of the
process dying of the signal's default action (status -2 / -15 with every file written).
In-process callers of :func:`main` get their own handlers back.

An interrupted command (status 130 or 143, its cleanup done) leaves with ``os._exit`` after
flushing its output: when the signal landed while a C extension was running Python code
(observed during the imports of the numerical stack), CPython remembers an "unhandled
KeyboardInterrupt" even though we handled it, and its normal shutdown would then kill the
process with SIGINT (status -2 instead of 130), in about 1 of 10 early interrupts.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Sequence

_EARLY = {
    signal.SIGINT: (b"odyssey-sim: interrupted\n", 130),
    signal.SIGTERM: (b"odyssey-sim: terminated\n", 143),
}


def _early_exit(signum: int, frame: object) -> None:
    text, code = _EARLY[signum]
    try:
        os.write(2, text)
    finally:
        os._exit(code)


#: Whether this interpreter ends when the command does (set by :func:`entry`).
_ENDS_PROCESS = False


def ends_process() -> bool:
    """Whether a completed command should leave SIGINT/SIGTERM ignored (module docstring)."""
    return _ENDS_PROCESS


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``odyssey-sim`` with ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    in_main = threading.current_thread() is threading.main_thread()
    old = {s: signal.signal(s, _early_exit) for s in _EARLY} if in_main else {}
    try:
        from odyssey_sim.cli.app import main as app_main

        code = app_main(argv)
    finally:
        for s, handler in old.items():
            signal.signal(s, signal.SIG_IGN if _ENDS_PROCESS else handler)
    if in_main and code in (130, 143):
        _stop_forkserver()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    return code


def _stop_forkserver() -> None:
    """SIGKILL multiprocessing's fork server, if this process started one (studies do), before
    an interrupted exit: it holds this process's stdout and stderr, and a server still busy
    with its preload imports would keep a pipe reading them open after we are gone. Its workers
    are already stopped (odyssey_sim.studies.parallel); it owns nothing else."""
    forkserver = sys.modules.get("multiprocessing.forkserver")
    pid = getattr(getattr(forkserver, "_forkserver", None), "_forkserver_pid", None)
    if not isinstance(pid, int):
        return
    try:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
    except OSError:
        pass


def entry() -> int:
    """The console script: :func:`main` in a process that ends with the command."""
    global _ENDS_PROCESS
    _ENDS_PROCESS = True
    return main()


__all__ = ["entry", "main"]
