"""Shared fixtures and markers of the test suite.

Markers (``pyproject.toml`` declares them; ``--strict-markers`` refuses any other):

* ``slow``: a test over about 2 s (closed-loop runs, real processes); ``pytest -m "not slow"``
  is the fast loop.
* ``requires_egl``: renders offscreen with MuJoCo (the env's ``rgb_array``, image strips). Where
  offscreen OpenGL does not work (no libEGL), the test is skipped with the probe's reason
  instead of letting MuJoCo abort the test process.
"""

from __future__ import annotations

import os
import socket

import pytest

# An internal error (a bug) prints one line for users; under test it raises with its
# traceback, in this process and in every command the tests start, so that a test that checks
# "no traceback" still catches bugs.
os.environ["ODYSSEY_SIM_DEBUG"] = "1"


def pytest_runtest_setup(item: pytest.Item) -> None:
    if item.get_closest_marker("requires_egl") is not None:
        from odyssey_sim.io.frames import offscreen_unavailable

        reason = offscreen_unavailable()
        if reason is not None:
            pytest.skip(reason)


@pytest.fixture
def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listened on a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])
