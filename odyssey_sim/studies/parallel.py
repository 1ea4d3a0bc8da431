"""Run independent jobs over the machine's cores, with a progress bar on stderr.

Used by the cycle-time sweep, the Monte Carlo robustness study and the figures. Jobs must be
picklable top-level callables with picklable arguments (each worker builds its own MuJoCo
model). Results come back in input order, so a parallel run equals the serial one.

Workers are forked from this process when that is safe (Linux, and no other Python thread
running), so they start in milliseconds with everything already imported. Otherwise they come
from a ``forkserver`` that imports :data:`PRELOAD` once (~2 s) and forks each worker from there;
``spawn`` would pay that import in every worker.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_all_start_methods, get_context
from multiprocessing.context import BaseContext
from typing import TextIO, TypeVar

#: Modules the fork server imports once, before forking workers.
PRELOAD: tuple[str, ...] = (
    "odyssey_sim.closed_loop.runner",
    "controllers.registry",
    "odyssey_sim.studies.montecarlo",
)

T = TypeVar("T")
R = TypeVar("R")


class Progress:
    """A one-line text progress bar (``[#####-----] 5/10 label 3.2 s``) on a stream.

    Draws in place on a terminal; on a non-terminal stream (CI logs) it prints only the final
    line, so logs stay short.
    """

    def __init__(self, total: int, label: str = "", stream: TextIO | None = None) -> None:
        self.total = max(int(total), 0)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.done = 0
        self.start = time.perf_counter()
        self.interactive = bool(getattr(self.stream, "isatty", lambda: False)())

    def _line(self, width: int = 30) -> str:
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(width * frac))
        elapsed = time.perf_counter() - self.start
        return (
            f"[{'#' * filled}{'-' * (width - filled)}] {self.done}/{self.total} "
            f"{self.label} {elapsed:.1f} s"
        )

    def advance(self, n: int = 1) -> None:
        self.done = min(self.total, self.done + n)
        if self.interactive:
            self.stream.write("\r" + self._line())
            self.stream.flush()

    def close(self) -> None:
        if self.interactive:
            self.stream.write("\r" + self._line() + "\n")
        else:
            self.stream.write(self._line() + "\n")
        self.stream.flush()


def _worker_context() -> BaseContext:
    """``fork`` if this process is single-threaded on a platform that has it, else a
    ``forkserver`` preloaded with :data:`PRELOAD`."""
    if "fork" in get_all_start_methods() and threading.active_count() == 1:
        return get_context("fork")
    context = get_context("forkserver")
    context.set_forkserver_preload(list(PRELOAD))
    return context


def default_workers() -> int:
    """Number of worker processes: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def parallel_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    workers: int | None = None,
    label: str = "",
    progress: bool = True,
    stream: TextIO | None = None,
) -> list[R]:
    """``[fn(x) for x in items]`` over ``workers`` processes (default: all cores), in order.

    ``workers=1`` runs serially in this process (no pickling), which tests use to compare.
    """
    jobs: Sequence[T] = list(items)
    n_workers = default_workers() if workers is None else max(1, int(workers))
    bar = Progress(len(jobs), label, stream) if progress else None
    results: list[R] = []
    if n_workers == 1 or len(jobs) <= 1:
        for job in jobs:
            results.append(fn(job))
            if bar:
                bar.advance()
    else:
        context = _worker_context()
        with ProcessPoolExecutor(max_workers=min(n_workers, len(jobs)), mp_context=context) as pool:
            for result in pool.map(fn, jobs):
                results.append(result)
                if bar:
                    bar.advance()
    if bar:
        bar.close()
    return results
