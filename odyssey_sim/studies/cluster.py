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

The progress bar is tqdm's (:class:`odyssey_sim.studies.parallel.ProgressBar`), advanced as
futures complete.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TypeVar

from distributed import Client, LocalCluster, as_completed

from odyssey_sim.errors import InputError
from odyssey_sim.studies.parallel import ProgressBar, one_blas_thread

T = TypeVar("T")
R = TypeVar("R")

#: Seconds to wait for the scheduler before giving up on an address.
CONNECT_TIMEOUT_S = 10.0


class _Job:
    """``fn`` wrapped to run with one BLAS thread on the worker (picklable)."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn

    def __call__(self, job: Any) -> Any:
        with one_blas_thread():
            return self.fn(job)


@contextlib.contextmanager
def connect(scheduler: str, workers: int | None = None) -> Iterator[Client]:
    """A :class:`distributed.Client` of ``scheduler`` (an address or ``"local"``), closed on
    exit (and the ``LocalCluster`` it started, if any)."""
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InputError(f"scheduler must be an address or 'local', got {scheduler!r}", "scheduler")
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(
                n_workers=workers or None,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(
                    f"scheduler: cannot reach a Dask scheduler at {scheduler!r} ({exc})",
                    "scheduler",
                ) from None
        try:
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def cluster_map(
    fn: Callable[[T], R],
    jobs: Sequence[T],
    *,
    scheduler: str,
    workers: int | None = None,
    bar: ProgressBar | None = None,
) -> list[R]:
    """``[fn(x) for x in jobs]`` on the Dask cluster at ``scheduler`` (module docstring), in
    order. A job's exception is raised here as itself (the first one to fail)."""
    with connect(scheduler, workers) as client:
        futures = client.map(_Job(fn), list(jobs), pure=False)
        try:
            for future in as_completed(futures):
                if future.status == "error":
                    future.result()  # raises the job's own exception
                if bar is not None:
                    bar.update(1)
            return client.gather(futures)
        finally:
            client.cancel(futures)
