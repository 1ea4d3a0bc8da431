"""Same seed -> bitwise-identical trajectories and metrics; another seed -> a different run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.registry import make_controller

FIELDS = ("t", "state", "nu", "assembly_angle", "thrust_cmd", "thrust_actual", "applied_force")


def _run(name: str, seed: int, **opts):
    return run_closed_loop(make_controller(name, **opts), "noisy", duration=6.0, seed=seed)


@pytest.mark.parametrize(
    ("name", "opts"),
    [("split-zoh", {}), ("nonlinear-thruster", {"cycle": 1.0}), ("direct-lqr", {})],
)
@pytest.mark.slow
def test_same_seed_bitwise_identical(name, opts):
    a, b = _run(name, 7, **opts), _run(name, 7, **opts)
    for f in FIELDS:
        x, y = getattr(a.trajectory, f), getattr(b.trajectory, f)
        assert x.tobytes() == y.tobytes(), f
    assert json.dumps(a.metrics, sort_keys=True) == json.dumps(b.metrics, sort_keys=True)


def test_other_seed_differs():
    a, b = _run("split-zoh", 7), _run("split-zoh", 8)
    assert not np.array_equal(a.trajectory.state, b.trajectory.state)
