"""Postponing the command line's interrupt exception over a section that must not be cut.

The CLI turns SIGINT/SIGTERM into an exception raised in the main thread at the next bytecode
(:mod:`odyssey_sim.cli.app`). Blocking the signals with ``pthread_sigmask`` stops new
deliveries, but not one whose C handler already ran (or ran in another thread): its Python
handler still fires at any bytecode of the section. A section that must finish once begun —
a worker process forked but not yet recorded for cleanup, which would otherwise outlive the
command — runs inside :func:`deferred`; the handler then hands its exception to
:func:`postpone`, and the section raises it when it ends, with its bookkeeping complete.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

_depth = 0
_pending: list[BaseException] = []


def active() -> bool:
    """Whether a :func:`deferred` section is running (then the handler must not raise)."""
    return _depth > 0


def postpone(exc: BaseException) -> None:
    """Keep the first interrupt exception for the end of the running section."""
    if not _pending:
        _pending.append(exc)


@contextmanager
def deferred() -> Iterator[None]:
    """Run the body with interrupt exceptions postponed to its end (outermost section)."""
    global _depth
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0 and _pending:
            exc = _pending.pop()
            _pending.clear()
            raise exc
