"""Checks made before Rerun is imported, for what would otherwise abort the process.

Rerun's import starts its runtime (a tokio reactor: an epoll, an eventfd, signal pipes, about
6 file descriptors) and *panics* — SIGABRT, a Rust backtrace, status 134 — when it cannot open
them (measured: ``run --rrd`` under ``ulimit -n 8`` or ``9``; with 5 free it fails with
EMFILE, with 6 free it imports and writes). So the package refuses up front, with one line
(exit 1), when fewer are free; the writer's child process needs two more for its pipe, and
writes in this process when it cannot have them.
"""

from __future__ import annotations

from odyssey_sim.io import outputs

#: Free file descriptors Rerun's import and one recording need.
NEEDED_DESCRIPTORS = 6

outputs.require_descriptors(NEEDED_DESCRIPTORS, "a Rerun recording")
