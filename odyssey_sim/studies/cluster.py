"""Run a study's independent jobs on a Dask distributed cluster, results in input order.

:func:`cluster_map` is ``[fn(x) for x in items]`` with every call a Dask future on the cluster
at ``scheduler``: a ``tcp://host:port`` address of a running ``dask scheduler`` (workers
started anywhere with ``dask worker tcp://host:port``; each needs this package installed), or
``"local"`` for a :class:`distributed.LocalCluster` of ``workers`` single-threaded processes
on this machine. Jobs are deterministic and gathered in submission order, so the result equals
the serial one (``tests/test_dask.py`` runs a real scheduler and two workers).

``odyssey_sim.studies.parallel.parallel_map`` calls this when given a ``scheduler``; without
one it keeps its own pipe pool, which starts its workers by ``fork`` in milliseconds against
~2-3 s for a ``LocalCluster`` (measured: ``benchmarks/bench_cluster.py``), so on one machine
it stays the default.

Interrupts: on any exception leaving :func:`cluster_map` (a signal turned into one by the CLI
included) the pending futures are cancelled and the client closed; a ``LocalCluster`` started
here is closed too (its worker processes end with it). Workers of an external cluster are not
ours and keep running. Each job runs with BLAS limited to one thread
(:func:`odyssey_sim.studies.parallel.one_blas_thread`): the matrices are tiny.

Every wait is bounded and ends in one line naming the cause (``name`` is what the message
calls the address: ``"scheduler"`` for the Python API, the CLI passes ``"--scheduler"``):

* connecting: a TCP connect and the Dask handshake within :data:`CONNECT_TIMEOUT_S`
  (:func:`probe`; ``distributed`` bounds the TCP connect but not the handshake read, so a service
  that accepts connections and never speaks would hang the client for ever, and one that
  answers with other bytes, e.g. an HTTP server, is misread as a huge frame and reported as
  "out of memory"). Unreachable or not a scheduler: :class:`~odyssey_sim.errors.InputError`;
* during the study: no worker connected to the scheduler for :data:`NO_WORKERS_S` seconds, or
  the connection to the scheduler lost (the scheduler killed): :class:`WorkerError
  <odyssey_sim.studies.parallel.WorkerError>` (exit status 1 on the command line).

The progress bar is tqdm's (:class:`odyssey_sim.studies.parallel.ProgressBar`), advanced as
futures complete.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import logging
import socket
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from odyssey_sim.errors import InputError
from odyssey_sim.studies.parallel import ProgressBar, WorkerError, one_blas_thread

T = TypeVar("T")
R = TypeVar("R")

#: Seconds for the TCP connect plus the Dask handshake with the scheduler.
CONNECT_TIMEOUT_S = 10.0
#: Seconds a study waits with no worker connected to the scheduler before it gives up.
NO_WORKERS_S = 60.0
#: How often the study checks on the scheduler and its workers while waiting (s).
POLL_S = 1.0


class _Job:
    """``fn`` wrapped to run with one BLAS thread on the worker (picklable)."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn

    def __call__(self, job: Any) -> Any:
        with one_blas_thread():
            return self.fn(job)


def _host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a ``tcp://`` address (``None`` for other schemes)."""
    from distributed.comm import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    scheme, location = parse_address(address)
    get_backend(scheme)  # ValueError naming the known schemes
    if scheme != "tcp":
        return None
    host, port = parse_host_port(location)
    return host.strip("[]"), int(port)


def probe(address: str, *, name: str = "scheduler", timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Check that a Dask scheduler answers at ``address`` within ``timeout`` seconds: a TCP
    connection, then the Dask handshake (both bounded). :class:`InputError` naming ``name``
    and the cause otherwise."""
    try:
        where = _host_port(address)
    except (ValueError, TypeError) as exc:
        raise InputError(
            f"{name} must be tcp://host:port (or another Dask address) or 'local', got "
            f"{address!r} ({exc})",
            name,
        ) from None
    if where is not None:
        try:
            with socket.create_connection(where, timeout=timeout):
                pass
        except OSError as exc:
            reason = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or exc)
            raise InputError(
                f"{name} {address}: cannot reach a Dask scheduler ({reason})", name
            ) from None
    outcome: dict[str, BaseException | None] = {}

    async def handshake() -> None:
        from distributed.comm import connect

        comm = await connect(address, timeout=timeout)
        await comm.close()

    def attempt() -> None:
        try:
            asyncio.run(asyncio.wait_for(handshake(), timeout))
            outcome["error"] = None
        except BaseException as exc:  # noqa: BLE001 - reported below, whatever it is
            outcome["error"] = exc

    # a thread of its own: asyncio.run in the main thread would replace the SIGINT handler
    thread = threading.Thread(target=attempt, name="dask-probe", daemon=True)
    thread.start()
    thread.join(timeout + 2.0)
    if "error" not in outcome or isinstance(outcome["error"], (TimeoutError, asyncio.TimeoutError)):
        raise InputError(
            f"{name} {address}: no Dask scheduler answered within {timeout:g} s (something "
            "accepts connections there but does not speak the Dask protocol)",
            name,
        )
    error = outcome["error"]
    if error is not None:
        raise InputError(
            f"{name} {address}: what answered there is not a Dask scheduler "
            f"({type(error).__name__}: {str(error)[:80] or 'no detail'})",
            name,
        )


@contextlib.contextmanager
def _quiet_logs() -> Iterator[None]:
    """Dask's own loggers silenced: what goes wrong is reported once, in one line, by us (its
    client logs a traceback at ERROR when the scheduler goes away)."""
    names = ["distributed", "tornado", "asyncio"] + [
        n for n in logging.root.manager.loggerDict if n.startswith(("distributed.", "tornado."))
    ]
    saved = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for n, level in saved.items():
            logging.getLogger(n).setLevel(level)


@contextlib.contextmanager
def connect(
    scheduler: str, workers: int | None = None, *, name: str = "scheduler"
) -> Iterator[Any]:
    """A :class:`distributed.Client` of ``scheduler`` (an address or ``"local"``), closed on
    exit (and the ``LocalCluster`` it started, if any). ``name`` is what errors call the
    address (the CLI's ``--scheduler``)."""
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InputError(f"{name} must be an address or 'local', got {scheduler!r}", name)
    from distributed import Client, LocalCluster

    cluster = None
    try:
        if scheduler == "local":
            try:
                cluster = LocalCluster(
                    n_workers=workers or None,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
                client = Client(cluster)
            except (OSError, RuntimeError, TimeoutError) as exc:  # e.g. "Nanny failed to start"
                raise WorkerError(
                    f"{name} local: the Dask LocalCluster did not start ({type(exc).__name__}: "
                    f"{' '.join(str(exc).split())[:80]})"
                ) from None
        else:
            probe(scheduler, name=name)
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(
                    f"{name} {scheduler}: cannot connect to the Dask scheduler ({exc})", name
                ) from None
        try:
            yield client
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=CONNECT_TIMEOUT_S)
    finally:
        if cluster is not None:
            cluster.close()


def _lost(name: str, scheduler: str, exc: BaseException | None = None) -> WorkerError:
    text = " ".join(str(exc).split()) if exc is not None else ""
    detail = f" ({type(exc).__name__}: {text[:80]})" if text else ""
    return WorkerError(
        f"{name} {scheduler}: lost the connection to the Dask scheduler during the study{detail}"
    )


def _worker_count(client: Any, name: str, scheduler: str) -> int:
    """Workers connected to the scheduler now (a bounded round trip)."""
    try:
        info = client.sync(
            client.scheduler.identity, n_workers=-1, callback_timeout=CONNECT_TIMEOUT_S
        )
    except Exception as exc:  # noqa: BLE001 - any failure to ask is a lost scheduler
        raise _lost(name, scheduler, exc) from None
    return len(info.get("workers", {}))


def cluster_map(
    fn: Callable[[T], R],
    jobs: Sequence[T],
    *,
    scheduler: str,
    workers: int | None = None,
    bar: ProgressBar | None = None,
    name: str = "scheduler",
) -> list[R]:
    """``[fn(x) for x in jobs]`` on the Dask cluster at ``scheduler`` (module docstring), in
    order. A job's exception is raised here as itself (the first one to fail); no worker for
    :data:`NO_WORKERS_S` or the scheduler gone: :class:`WorkerError`."""
    from distributed import wait

    if not callable(fn):
        raise InputError(f"fn must be a callable, got {fn!r}", "fn")
    if isinstance(jobs, (str, bytes)) or not isinstance(jobs, Sequence):
        raise InputError(f"jobs must be a sequence, got {type(jobs).__name__}", "jobs")
    with _quiet_logs(), connect(scheduler, workers, name=name) as client:
        futures = client.map(_Job(fn), list(jobs), pure=False)
        pending = set(futures)
        idle_since: float | None = None
        try:
            while pending:
                try:
                    done, pending = wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for future in done:
                    if future.status == "error":
                        future.result()  # raises the job's own exception
                    if future.status == "cancelled":
                        raise _lost(name, scheduler)
                    if bar is not None:
                        bar.update(1)
                if bar is not None:
                    bar.refresh()
                if done:
                    idle_since = None
                    continue
                if client.status not in ("running", "connecting", "newly-created"):
                    raise _lost(name, scheduler)
                if _worker_count(client, name, scheduler) > 0:
                    idle_since = None
                    continue
                now = time.monotonic()
                idle_since = now if idle_since is None else idle_since
                if now - idle_since >= NO_WORKERS_S:
                    raise WorkerError(
                        f"{name} {scheduler}: no Dask worker connected to the scheduler for "
                        f"{NO_WORKERS_S:g} s; {len(pending)} of {len(futures)} jobs not done"
                    )
            try:
                return client.gather(futures)
            except (OSError, concurrent.futures.CancelledError) as exc:
                raise _lost(name, scheduler, exc) from None
        except (OSError, concurrent.futures.CancelledError) as exc:  # CommClosedError: OSError
            raise _lost(name, scheduler, exc) from None
        finally:
            with contextlib.suppress(Exception):
                client.cancel(futures)
