"""CSAD closed loops on the surface-DP scenario: both designs hold X, Y, psi."""

from __future__ import annotations

import math

import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.controllers.split_zoh import SPIN_HEADROOM, default_cycle
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.catalog import get_vehicle


def test_default_cycle_fits_the_rate_limit() -> None:
    # CSAD's 2 rad/s drive cannot spin one turn per second: 2 pi / (0.8 * 2) = 3.93 -> 4.0 s
    assert default_cycle(get_vehicle("csad")) == 4.0
    assert 2 * math.pi / 4.0 <= SPIN_HEADROOM * 2.0
    assert default_cycle(get_vehicle("odyssey4")) == 1.0  # the paper's Fig. 4 cycle


@pytest.mark.parametrize("name", ["split-zoh", "dp-allocation"])
@pytest.mark.slow
def test_csad_holds_station(name: str) -> None:
    result = run_closed_loop(make_controller(name, vehicle="csad"), "surface-dp")
    m = result.metrics
    assert not m["diverged"]
    assert set(m["settling_time_s"]) == {"X", "Y", "psi"}
    assert all(t is not None for t in m["settling_time_s"].values()), m["settling_time_s"]
    # the standing error in the 0.01 m/s current stays inside the 1 cm / 0.2 deg bands
    assert m["holding_rms"]["X"] < 0.01 and m["holding_rms"]["Y"] < 0.01
    assert m["holding_rms"]["psi"] < math.radians(0.2)
