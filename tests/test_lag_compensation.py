"""Split-ZOH lag compensation (not in the paper): the 68 ms thrust lag turns the force omega*tau
past the design's azimuth; locking the spin that much behind restores the design's directions.

Measured (default scenario, 30 s, lag on, units started on the design's phase, the plant's
damping no longer counted twice): settling X/Z/theta 13.5/10.7/24.5 s -> 8.5/11.7/16.4 s,
effort 456 -> 344 N s; RMS model-vs-MuJoCo gap in X over the first 20 cycles 9.8 % -> 1.6 % of
the offset. Heave settles 1 s later: the restored directions trade a little Z for X and theta.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.errors import InputError
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.params import DEFAULT_PARAMS

pytestmark = pytest.mark.slow


def _run(compensate: bool):
    c = make_controller("split-zoh", lag_compensation=compensate)
    r = run_closed_loop(c, "default", duration=30.0)
    xs = np.array([h[1] for h in c.history])
    pred = c.predict(xs[0], len(xs) - 1)
    rel = (pred - xs)[:21, :3] / np.array([0.3, 0.3, np.radians(5.0)])
    return r.metrics, np.sqrt(np.mean(rel**2, axis=0))


def test_compensation_restores_the_design_directions():
    plain, gap_plain = _run(False)
    comp, gap_comp = _run(True)
    assert gap_comp[0] < gap_plain[0] / 3, (gap_plain, gap_comp)
    for s in ("X", "theta"):
        assert comp["settling_time_s"][s] < 0.8 * plain["settling_time_s"][s], s
    # heave: 11.7 vs 10.7 s, slower but within 15 %
    assert comp["settling_time_s"]["Z"] < 1.15 * plain["settling_time_s"]["Z"]
    assert comp["thrust_effort_Ns"] < plain["thrust_effort_Ns"]


def test_phase_lag_is_omega_tau():
    c = make_controller("split-zoh", cycle=1.25, lag_compensation=True)
    assert c.phase_lag == pytest.approx(2 * math.pi / 1.25 * DEFAULT_PARAMS.thrust_time_constant)
    assert make_controller("split-zoh").phase_lag == 0.0


@pytest.mark.parametrize(
    "options", [{"lag_compensation": 1}, {"lag_compensation": True, "sweep_amplitude": 1.0}]
)
def test_bad_lag_compensation_options(options):
    with pytest.raises(InputError, match="lag_compensation"):
        make_controller("split-zoh", **options)
