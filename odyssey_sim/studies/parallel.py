"""Run independent jobs over the machine's cores, with a progress bar on stderr.

Used by the cycle-time sweep, the Monte Carlo robustness study, the regression check and the
figures. Jobs must be picklable top-level callables with picklable arguments (each worker
builds its own MuJoCo model). Results come back in input order, so a parallel run equals the
serial one.

Why not :class:`concurrent.futures.ProcessPoolExecutor`: after a SIGINT to the main process
alone (``timeout -s INT``), its ``shutdown`` and its ``atexit`` hook wait for the workers to
finish every queued job — the command hung for minutes after printing "interrupted". Here the
pool is a handful of processes, each with its own pipe, and the rules are:

* a worker ignores SIGINT (Ctrl-C goes to the whole process group; the main process decides)
  and dies on SIGTERM (default action). Signals are blocked from before the fork until the
  worker has set those dispositions, so no signal can reach the worker's Python code while it
  still has the default handler (which would print a ``KeyboardInterrupt`` traceback);
* when the main process leaves :func:`parallel_map` for any reason (an error, a signal turned
  into an exception), every worker is sent SIGTERM, joined for at most 0.5 s, then SIGKILLed:
  no worker outlives the call. :func:`kill_all` does the same from the interrupt watchdog;
* an exception in a job comes back to the main process and is raised there as the same type
  with the same message (an :class:`~odyssey_sim.errors.InputError` from a worker is the same
  one-line CLI error as in a serial run); a worker that dies raises :class:`WorkerError`.

Workers are forked from this process when that is safe (Linux, and no other Python thread
running), so they start in milliseconds with everything already imported. Otherwise they come
from a ``forkserver`` that imports :data:`PRELOAD` once (~2 s) and forks each worker from there.

File descriptors: each worker costs this process a few (:data:`FDS_PER_WORKER`, more for a Dask
``LocalCluster``), so before starting workers :func:`check_descriptors` compares the need with
``RLIMIT_NOFILE``, raises the soft limit up to the hard one if that is enough, and otherwise
refuses in one line (:class:`~odyssey_sim.errors.ResourceError`) instead of failing half-way
with ``EMFILE`` (which is also turned into that error).

The progress bar is `tqdm <https://tqdm.github.io>`_ on stderr: drawn live from the start on a
terminal; on a non-terminal stream (CI logs) only one final line, so logs stay short.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import pickle
import resource
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from multiprocessing import get_all_start_methods, get_context
from multiprocessing.connection import Connection, wait
from multiprocessing.context import BaseContext
from typing import Any, TextIO, TypeVar

from threadpoolctl import threadpool_limits

from odyssey_sim import interrupts
from odyssey_sim.errors import DivergenceError, InputError, ResourceError

#: Modules the fork server imports once, before forking workers.
PRELOAD: tuple[str, ...] = (
    "odyssey_sim.closed_loop.runner",
    "odyssey_sim.registry",
    "odyssey_sim.studies.montecarlo",
)

T = TypeVar("T")
R = TypeVar("R")

_SIGNALS = {signal.SIGINT, signal.SIGTERM}
#: Seconds a worker gets to exit after SIGTERM before SIGKILL.
TERMINATE_GRACE_S = 0.5
#: How often the main process wakes up while waiting (progress-bar refresh).
POLL_S = 0.25

#: Dask scheduler every :func:`parallel_map` uses when given none (:func:`studies_scheduler`),
#: and what errors call it (the CLI's ``--scheduler``).
_SCHEDULER: str | None = None
_SCHEDULER_NAME = "scheduler"

#: File descriptors this process holds per pool worker (its pipe end and its sentinel; measured
#: 2, one spare) and per Dask LocalCluster worker (measured 9 with its nanny's comms), plus a
#: margin for the command's own files (the interpreter, outputs, a recording, MuJoCo).
FDS_PER_WORKER = 3
FDS_PER_DASK_WORKER = 12
FDS_MARGIN = 64

#: Worker processes alive right now (for :func:`kill_all`).
_LIVE: dict[int, Any] = {}
_LIVE_LOCK = threading.Lock()


def one_blas_thread() -> Any:
    """A context in which BLAS/LAPACK use one thread: a study's matrices are 6x6 to 30x30,
    where a thread pool costs more than it saves and workers already fill the cores
    (``benchmarks/bench_design.py`` measures the design chain both ways)."""
    return threadpool_limits(limits=1, user_api="blas")


class WorkerError(RuntimeError):
    """A worker process died (killed, out of memory) or returned something unpicklable."""


@functools.cache
def _bar_class() -> type:
    """tqdm with no monitor thread (a second thread would make parallel_map use the slow
    forkserver). Imported on first use: a command that draws no live bar never loads tqdm."""
    from tqdm import tqdm

    class _Bar(tqdm):  # type: ignore[misc]
        monitor_interval = 0

    return _Bar


class ProgressBar:
    """A tqdm bar on ``stream`` (default stderr), live on a terminal; on another stream only a
    final line when the work completes. ``enabled=False`` shows nothing at all."""

    def __init__(
        self, total: float, label: str, *, enabled: bool = True, stream: TextIO | None = None
    ) -> None:
        from odyssey_sim.validation import boolean, real_number

        real_number(total, "total", low=0.0)
        if not isinstance(label, str):
            raise InputError(f"label must be a string, got {label!r}", "label")
        boolean(enabled, "enabled")
        if stream is not None and not callable(getattr(stream, "write", None)):
            raise InputError(f"stream must be a text stream or None, got {stream!r}", "stream")
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.interactive = enabled and bool(getattr(self.stream, "isatty", lambda: False)())
        self.label = label
        self.total = total
        self.n: float = 0
        self.start = time.monotonic()
        self._bar = (
            _bar_class()(
                total=total,
                desc=label,
                file=self.stream,
                leave=False,
                mininterval=POLL_S,
                dynamic_ncols=True,
            )
            if self.interactive
            else None
        )

    def update(self, n: float = 1) -> None:
        self.n += n
        if self._bar is not None:
            self._bar.update(n)

    def advance_to(self, value: float) -> None:
        """Set the count to ``value`` (e.g. simulated seconds) if it moved forward."""
        if value > self.n:
            self.update(value - self.n)

    def refresh(self) -> None:
        """Redraw (the elapsed time moves even when no job has finished)."""
        if self._bar is not None:
            self._bar.refresh()

    def close(self, completed: bool) -> None:
        if self._bar is not None:
            self._bar.close()
        if self.enabled and completed:
            line = _bar_class().format_meter(
                self.n, self.total, time.monotonic() - self.start, prefix=self.label, ascii=True
            )
            try:
                self.stream.write(line + "\n")
                self.stream.flush()
            except (OSError, ValueError):
                pass


@contextlib.contextmanager
def progress_bar(
    total: float, label: str, *, enabled: bool = True, stream: TextIO | None = None
) -> Iterator[ProgressBar]:
    """:class:`ProgressBar` as a context manager: the final line only on success."""
    bar = ProgressBar(total, label, enabled=enabled, stream=stream)
    completed = False
    try:
        yield bar
        completed = True
    finally:
        bar.close(completed)


@contextlib.contextmanager
def studies_scheduler(address: str | None, name: str = "--scheduler") -> Iterator[None]:
    """Within this context every :func:`parallel_map` that names no scheduler runs on the Dask
    cluster at ``address`` (``None``: the local process pool). The CLI's ``--scheduler``:
    ``name`` is what its errors call the address."""
    global _SCHEDULER, _SCHEDULER_NAME
    if address is not None and (not isinstance(address, str) or not address.strip()):
        raise InputError(f"{name} must be an address or 'local', got {address!r}", name)
    saved = _SCHEDULER, _SCHEDULER_NAME
    _SCHEDULER, _SCHEDULER_NAME = address, name
    try:
        yield
    finally:
        _SCHEDULER, _SCHEDULER_NAME = saved


def _open_descriptors() -> int:
    try:
        return len(os.listdir("/proc/self/fd"))
    except OSError:  # pragma: no cover - no procfs
        return 16


def check_descriptors(workers: int, *, dask: bool = False, name: str = "workers") -> None:
    """Make sure this process may open the file descriptors ``workers`` workers need (pool
    workers, or Dask LocalCluster workers with ``dask``): raise the soft ``RLIMIT_NOFILE``
    up to the hard limit if that suffices, else :class:`ResourceError` naming ``name`` (the
    CLI's ``--workers``), the need and the limit."""
    workers = _check_workers(workers, name)
    per = FDS_PER_DASK_WORKER if dask else FDS_PER_WORKER
    need = _open_descriptors() + FDS_MARGIN + per * workers
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY or need <= soft:
        return
    if hard == resource.RLIM_INFINITY or need <= hard:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_NOFILE, (need, hard))
            return
    raise ResourceError(
        f"{name} {workers} needs about {need} open files ({per} per worker); this process may "
        f"open {soft} (ulimit -n, hard limit {hard}): ask for fewer workers or raise ulimit -n"
    )


def _check_workers(workers: object, name: str) -> int:
    from odyssey_sim.validation import integer

    return integer(workers, name, low=1)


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


# ---- errors across the pipe ------------------------------------------------------------------
def _pack(exc: BaseException) -> tuple[Any, ...]:
    if isinstance(exc, InputError):
        return ("input", str(exc), exc.parameter)
    if isinstance(exc, DivergenceError):
        return ("divergence", str(exc), exc.time)
    try:
        return ("pickled", pickle.dumps(exc))
    except Exception:  # noqa: BLE001 - any unpicklable exception is reported by name
        return ("other", type(exc).__name__, str(exc))


def _unpack(packed: tuple[Any, ...]) -> BaseException:
    kind = packed[0]
    if kind == "input":
        return InputError(packed[1], packed[2])
    if kind == "divergence":
        return DivergenceError(packed[1], packed[2])
    if kind == "pickled":
        return pickle.loads(packed[1])
    return WorkerError(f"{packed[1]}: {packed[2]}")


def _worker_main(conn: Connection, fn: Callable[[Any], Any], filters: list[Any]) -> None:
    """Loop of one worker: ``(index, job)`` in, ``(index, ok, result or packed error)`` out."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)
    warnings.filters[:] = filters  # the caller's (the CLI silences RuntimeWarnings)
    one_blas_thread()  # for the rest of this worker's life (tiny matrices, cores taken)
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        index, job = message
        try:
            reply = (index, True, fn(job))
        except Exception as exc:  # noqa: BLE001 - every job error goes back to the caller
            reply = (index, False, _pack(exc))
        try:
            conn.send(reply)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            conn.send((index, False, ("other", "WorkerError", f"unpicklable result: {exc}")))
        except (BrokenPipeError, OSError):
            return


def _stop(procs: Sequence[Any], *, graceful: bool) -> None:
    """End ``procs``: graceful = they were told to exit; else SIGTERM. SIGKILL after the grace
    period; every process is joined (no zombie, no orphan)."""
    if not graceful:
        for p in procs:
            if p.is_alive():
                with contextlib.suppress(OSError):
                    p.terminate()
    deadline = time.monotonic() + TERMINATE_GRACE_S
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        if p.is_alive():
            with contextlib.suppress(OSError):
                p.kill()
            p.join(1.0)
    with _LIVE_LOCK:
        for p in procs:
            _LIVE.pop(p.pid, None)


def kill_all() -> None:
    """SIGKILL every worker still alive (the interrupt watchdog's last resort)."""
    with _LIVE_LOCK:
        pids = list(_LIVE)
    for pid in pids:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def _start_workers(
    context: BaseContext, fn: Callable[[Any], Any], count: int, into: list[Any]
) -> None:
    """Start ``count`` workers, appending ``(process, connection)`` to ``into`` as they start
    (the caller stops them whatever happens, a signal raised here included).

    The signals are blocked for the forks (a child must not die of one before it set its own
    handlers), and an interrupt that is already on its way is postponed to the end of the loop
    (:func:`odyssey_sim.interrupts.deferred`): raised between a fork and its ``into.append``,
    it would leave a worker nobody stops, holding the command's pipes after it exited."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        with interrupts.deferred():
            _start_each(context, fn, count, into)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a pending signal is raised here


def _start_each(
    context: BaseContext, fn: Callable[[Any], Any], count: int, into: list[Any]
) -> None:
    """Fork the workers of :func:`_start_workers` (its caller blocks the signals)."""
    for _ in range(count):
        mine, theirs = context.Pipe()
        proc = context.Process(
            target=_worker_main, args=(theirs, fn, list(warnings.filters)), daemon=True
        )
        try:
            proc.start()
        except OSError as exc:
            if exc.errno not in (errno.EMFILE, errno.ENFILE):
                raise
            raise ResourceError(
                f"out of file descriptors after starting {len(into)} of {count} workers "
                f"({exc.strerror}): ask for fewer workers or raise ulimit -n"
            ) from None
        finally:
            theirs.close()
        with _LIVE_LOCK:
            _LIVE[proc.pid] = proc
        into.append((proc, mine))


def _pool_map(fn: Callable[[T], R], jobs: Sequence[T], count: int, bar: ProgressBar) -> list[R]:
    workers: list[tuple[Any, Connection]] = []
    results: list[Any] = [None] * len(jobs)
    graceful = False
    try:
        _start_workers(_worker_context(), fn, count, workers)
        by_conn = {conn: proc for proc, conn in workers}
        busy: dict[Connection, int] = {}
        next_job = 0
        for conn in by_conn:
            if next_job < len(jobs):
                conn.send((next_job, jobs[next_job]))
                busy[conn] = next_job
                next_job += 1
        done = 0
        while done < len(jobs):
            ready = wait(list(busy), timeout=POLL_S)
            bar.refresh()
            for conn in ready:
                try:
                    index, ok, payload = conn.recv()  # type: ignore[union-attr]
                except (EOFError, OSError):
                    proc = by_conn[conn]  # type: ignore[index]
                    proc.join(0.2)
                    # a signal to the whole group kills the workers too: let this process's
                    # own handler (already pending) win over the "worker died" report
                    time.sleep(0.2)
                    code = proc.exitcode
                    how = f"killed by signal {-code}" if code and code < 0 else f"exit {code}"
                    raise WorkerError(
                        f"worker process {proc.pid} died ({how}) while running job "
                        f"{busy[conn] + 1} of {len(jobs)}"  # type: ignore[index]
                    ) from None
                if not ok:
                    raise _unpack(payload)
                results[index] = payload
                done += 1
                bar.update(1)
                del busy[conn]  # type: ignore[arg-type]
                if next_job < len(jobs):
                    conn.send((next_job, jobs[next_job]))  # type: ignore[union-attr]
                    busy[conn] = next_job  # type: ignore[index]
                    next_job += 1
        for conn in by_conn:
            with contextlib.suppress(OSError):
                conn.send(None)
        graceful = True
    finally:
        _stop([p for p, _ in workers], graceful=graceful)
        for _, conn in workers:
            conn.close()
    return results


def parallel_map(
    fn: Callable[[T], R],
    items: Iterable[T],
    *,
    workers: int | None = None,
    label: str = "",
    progress: bool = True,
    stream: TextIO | None = None,
    scheduler: str | None = None,
) -> list[R]:
    """``[fn(x) for x in items]`` over ``workers`` processes (default: all cores), in order.

    ``workers=1`` (or a single job) runs serially in this process (no pickling), which tests
    use to compare. ``progress`` shows a bar on ``stream`` (default stderr). ``scheduler``: run
    the jobs on a Dask cluster instead (an address, or ``"local"`` for a ``LocalCluster`` of
    ``workers`` processes; :func:`odyssey_sim.studies.cluster.cluster_map`).
    """
    if not callable(fn):
        raise InputError(f"fn must be a callable, got {fn!r}", "fn")
    try:
        jobs: Sequence[T] = list(items)
    except TypeError:
        raise InputError(f"items must be an iterable, got {items!r}", "items") from None
    if workers is not None:
        workers = _check_workers(workers, "workers")
    name = "scheduler"
    if scheduler is None:
        scheduler, name = _SCHEDULER, _SCHEDULER_NAME
    if scheduler is not None:
        from odyssey_sim.studies.cluster import cluster_map  # distributed: heavy, optional path

        if scheduler == "local":
            check_descriptors(workers or default_workers(), dask=True)
        with progress_bar(len(jobs), label, enabled=progress, stream=stream) as bar:
            return cluster_map(fn, jobs, scheduler=scheduler, workers=workers, bar=bar, name=name)
    n_workers = default_workers() if workers is None else workers
    with progress_bar(len(jobs), label, enabled=progress, stream=stream) as bar:
        if n_workers > 1 and len(jobs) > 1:
            check_descriptors(min(n_workers, len(jobs)))
        if n_workers == 1 or len(jobs) <= 1:
            results = []
            for job in jobs:
                results.append(fn(job))
                bar.update(1)
            return results
        return _pool_map(fn, jobs, min(n_workers, len(jobs)), bar)
