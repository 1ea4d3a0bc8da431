"""A watchdog outside the interpreter: ends a command that a signal cannot reach.

The CLI turns SIGINT/SIGTERM into exceptions and a watchdog *thread* ends the process if its
cleanup takes longer than :data:`odyssey_sim.cli.app.WATCHDOG_S`. Both need the interpreter:
while a user's controller sits in C code that holds the GIL (a ``ctypes.PyDLL`` call, an
extension that does not release it), Python's C-level signal handler only records the signal,
no Python code runs, and Ctrl-C is ignored for as long as the call lasts.

What still runs then is the C handler itself, and it writes the signal number to the
*wakeup fd* (:func:`signal.set_wakeup_fd`) without the GIL. :func:`start` makes that fd a pipe
to a tiny child process (a separate interpreter, in its own process group so a Ctrl-C to the
terminal's group does not reach it). The child:

* exits when the pipe reaches end-of-file (the command is over, however it ended);
* on the first SIGINT/SIGTERM byte, waits ``deadline_s``; if the command is still alive then,
  it writes one line to the command's stderr, SIGKILLs the command's descendants (workers)
  and then the command. The exit status is then SIGKILL's (137 in a shell): a process stuck
  that way can run none of its own code to choose another.

The CLI's own exits come first (the watchdog thread's at ``WATCHDOG_S``): the child only acts
when the interpreter could not. Only a process that ends with its command starts one (the
console script, ``python -m odyssey_sim.cli``); an in-process caller of ``main`` is left alone.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

__all__ = ["start"]

#: The watchdog child (None until :func:`start`).
_CHILD: subprocess.Popen | None = None

_PROGRAM = r"""
import os, select, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
parent, fd, deadline = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
armed = None
while True:
    wait = None if armed is None else max(0.0, armed - time.monotonic())
    ready = select.select([fd], [], [], wait)[0]
    if ready:
        data = os.read(fd, 512)
        if not data:
            sys.exit(0)  # the command is over
        if armed is None and (signal.SIGINT in data or signal.SIGTERM in data):
            armed = time.monotonic() + deadline
        continue
    break
if os.getppid() != parent:
    sys.exit(0)


def children(pid):
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(entry))
            except (OSError, IndexError, ValueError):
                pass
    return out


tree, todo = [], [parent]
while todo:
    pid = todo.pop()
    kids = [k for k in children(pid) if k != os.getpid() and k not in tree]
    tree += kids
    todo += kids
try:
    os.write(2, (
        f"odyssey-sim: interrupted; the process did not stop within {deadline:g} s of the "
        "signal (user code stuck in C holding the interpreter?): killed\n"
    ).encode())
except OSError:
    pass
for pid in tree + [parent]:
    try:
        os.kill(pid, signal.SIGKILL)
    except OSError:
        pass
"""


def start(deadline_s: float) -> None:
    """Start the watchdog child for this process (once; in a process that ends with its
    command, main thread, Linux only; a wakeup fd someone else set is left in place and no
    child is started)."""
    global _CHILD
    from odyssey_sim.cli import ends_process

    if _CHILD is not None or not ends_process() or not sys.platform.startswith("linux"):
        return
    if threading.current_thread() is not threading.main_thread():
        return
    read_end, write_end = os.pipe()
    os.set_blocking(write_end, False)
    try:
        previous = signal.set_wakeup_fd(write_end, warn_on_full_buffer=False)
    except (ValueError, OSError):
        os.close(read_end)
        os.close(write_end)
        return
    if previous != -1:  # someone else's (an event loop): theirs stays
        signal.set_wakeup_fd(previous)
        os.close(read_end)
        os.close(write_end)
        return
    try:
        _CHILD = subprocess.Popen(
            [
                sys.executable,
                "-I",
                "-S",
                "-c",
                _PROGRAM,
                str(os.getpid()),
                str(read_end),
                repr(float(deadline_s)),
            ],  # fmt: skip
            pass_fds=(read_end,),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            process_group=0,
        )
    except OSError:  # no watchdog rather than no command (e.g. out of processes)
        signal.set_wakeup_fd(-1)
        os.close(write_end)
    finally:
        os.close(read_end)
