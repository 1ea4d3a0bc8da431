"""parallel_map: same results as serial, in order; errors come back as the same type and
message; the progress bar (tqdm) prints one final line on a non-terminal stream."""

from __future__ import annotations

import io

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.studies.parallel import ProgressBar, WorkerError, parallel_map


def _square(x: int) -> int:
    return x * x


def _fail_on_three(x: int) -> int:
    if x == 3:
        raise InputError("x must be a finite number in (0, 3), got 3", "x")
    return x


def _die_on_two(x: int) -> int:
    import os

    if x == 2:
        os._exit(7)
    return x


def test_parallel_equals_serial_in_order():
    items = list(range(7))
    assert parallel_map(_square, items, workers=2, progress=False) == [x * x for x in items]
    assert parallel_map(_square, items, workers=1, progress=False) == [x * x for x in items]


def test_worker_error_comes_back_as_the_same_error():
    with pytest.raises(InputError) as info:
        parallel_map(_fail_on_three, range(6), workers=2, progress=False)
    assert str(info.value) == "x must be a finite number in (0, 3), got 3"
    assert info.value.parameter == "x"


def test_dead_worker_is_reported_not_waited_for():
    with pytest.raises(WorkerError, match="exit 7"):
        parallel_map(_die_on_two, range(5), workers=2, progress=False)


def test_progress_final_line_on_non_tty():
    stream = io.StringIO()
    assert parallel_map(_square, range(4), workers=1, label="jobs", stream=stream) == [0, 1, 4, 9]
    text = stream.getvalue()
    assert text.count("\n") == 1 and "\r" not in text
    assert text.startswith("jobs: 100%") and "4/4" in text


def test_progress_nothing_when_interrupted():
    stream = io.StringIO()
    bar = ProgressBar(4, "jobs", stream=stream)
    bar.update(1)
    bar.close(completed=False)
    assert stream.getvalue() == ""


def test_an_interrupt_during_the_forks_waits_until_every_started_worker_is_recorded():
    """A signal whose Python handler fires inside ``proc.start()`` (the C handler ran before the
    mask was set, or in another thread) must not surface before the worker is in the caller's
    list: the caller stops exactly that list, and a worker missing from it outlived the command
    (CI: robustness exited 143 while a forked worker held its pipes for 30 s)."""
    import os
    import signal

    from odyssey_sim import interrupts
    from odyssey_sim.studies import parallel

    class Conn:
        def close(self) -> None:
            pass

    class FakeProcess:
        def __init__(self, pid: int) -> None:
            self.pid = pid

        def start(self) -> None:
            os.kill(os.getpid(), signal.SIGUSR1)  # its handler runs at the next bytecode

    class FakeContext:
        def __init__(self) -> None:
            self.n = 0

        def Pipe(self):  # noqa: N802 - multiprocessing's name
            return Conn(), Conn()

        def Process(self, target, args, daemon):  # noqa: N802
            self.n += 1
            return FakeProcess(-self.n)

    def handler(signum, frame):  # what the CLI's handler does (odyssey_sim.cli.app)
        if interrupts.active():
            interrupts.postpone(KeyboardInterrupt())
            return
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGUSR1, handler)
    into: list = []
    try:
        with pytest.raises(KeyboardInterrupt):
            parallel._start_workers(FakeContext(), len, 3, into)
    finally:
        signal.signal(signal.SIGUSR1, old)
        with parallel._LIVE_LOCK:
            for proc, _ in into:
                parallel._LIVE.pop(proc.pid, None)
    assert [p.pid for p, _ in into] == [-1, -2, -3]
    assert not interrupts.active()
