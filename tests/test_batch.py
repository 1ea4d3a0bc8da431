"""Batched Monte Carlo runs equal the same runs one at a time, bit for bit."""

from __future__ import annotations

import json

import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.registry import make_controller
from odyssey_sim.studies import montecarlo as mc
from odyssey_sim.studies.uncertainty import UncertaintyModel
from odyssey_sim.vehicles.params import DEFAULT_PARAMS


def _jobs(names, n, duration=2.0, seed=4):
    unc = UncertaintyModel()
    samples = unc.sample(n, seed)
    return [
        mc.MonteCarloJob(
            name, s.index, tuple(s.changes(unc.nominal).items()), "noisy", duration, seed
        )
        for name in names
        for s in samples
    ]


@pytest.mark.slow
def test_batch_equals_one_at_a_time() -> None:
    """One design shared across a batch, compiled plant: each run is the plain single run
    (a fresh design, the Python step loop) of its own plant, controller and seed."""
    jobs = _jobs(("split-zoh", "direct-lqr", "nonlinear-thruster"), 3)
    batched = mc.run_batch(tuple(jobs))
    for job, got in zip(jobs, batched, strict=True):
        alone = run_closed_loop(
            make_controller(job.controller),
            job.scenario,
            params=DEFAULT_PARAMS.replace(**dict(job.changes)),
            duration=job.duration,
            seed=job.seed,
            compiled=False,
        ).metrics
        assert json.dumps(got, sort_keys=True) == json.dumps(alone, sort_keys=True)


def test_batches_keep_order_and_cover_all() -> None:
    jobs = _jobs(("split-zoh",), 11)
    parts = mc.batches(jobs, workers=2)
    assert [j for b in parts for j in b] == jobs
    assert [len(b) for b in parts] == [2, 2, 2, 2, 2, 1]  # ceil(11 / (4 workers x 2))
    assert max(len(b) for b in parts) <= mc.MAX_BATCH


@pytest.mark.slow
def test_parallel_batched_study_equals_serial() -> None:
    kwargs = {"duration": 2.0, "progress": False}
    serial = mc.run_monte_carlo(["split-zoh"], 5, 2, workers=1, **kwargs)
    parallel = mc.run_monte_carlo(["split-zoh"], 5, 2, workers=2, **kwargs)
    assert parallel.to_json() == serial.to_json()
