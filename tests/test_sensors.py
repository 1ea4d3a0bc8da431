"""The navigation sensor suite (odyssey_sim.closed_loop.sensors) against the true state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.sensors import (
    CHANNEL_STATES,
    NAV_SUITE,
    NavigationSensors,
    SensorSuite,
)
from odyssey_sim.plant.simulator import Simulator


@pytest.fixture()
def sim():
    return Simulator("odyssey4")


def test_noise_free_channels_are_the_paper_state(sim):
    """sensordata converted to paper units equals paper_state (computed from qpos/qvel)."""
    x = np.array([0.3, -0.2, math.radians(7.0), 0.05, -0.04, 0.03])
    sim.reset(x)
    sim.step(25)
    nav = NavigationSensors(sim.model)
    import mujoco

    mujoco.mj_forward(sim.model, sim.data)
    truth = nav.truth(sim.data)
    state = sim.paper_state()
    for name, rows in CHANNEL_STATES.items():
        np.testing.assert_allclose(truth[name], state[list(rows)], atol=1e-12, err_msg=name)


def test_rates_latency_and_seed(sim):
    sim.reset(np.zeros(6))
    nav = NavigationSensors(sim.model, seed=4)
    counts = dict.fromkeys(CHANNEL_STATES, 0)
    deliveries = []
    for k in range(1001):  # 2 s of reads at the 500 Hz control rate
        sim.data.time = k * 0.002
        r = nav.read(sim.data)
        for n in r.values:
            counts[n] += 1
        if r.usbl_epoch is not None:
            deliveries.append((r.t, r.usbl_epoch))
    # samples at t = 0 .. 2 s inclusive: rate * 2 + 1 for the fast channels
    assert counts["depth"] == 21 and counts["attitude"] == 201 and counts["gyro"] == 201
    assert counts["dvl"] == 11
    # USBL triggered at 0, 1, 2 s; delivered 0.3 s later (the 2 s fix not yet)
    assert deliveries == [pytest.approx((0.3, 0.0)), pytest.approx((1.3, 1.0))]
    a = NavigationSensors(sim.model, seed=4).read(sim.data).values["depth"]
    b = NavigationSensors(sim.model, seed=4).read(sim.data).values["depth"]
    assert a == b


def test_noise_levels_are_the_suite_std(sim):
    sim.reset(np.zeros(6))
    nav = NavigationSensors(sim.model, seed=1)
    vals = {n: [] for n in ("depth", "attitude", "gyro", "dvl")}
    for k in range(3000):
        sim.data.time = k * 1.0  # every channel due every read
        r = nav.read(sim.data)
        for n in vals:
            vals[n].append(r.values[n])
    for n, v in vals.items():
        std = np.std(np.array(v), axis=0)
        assert np.allclose(std, NAV_SUITE.channel(n).std, rtol=0.08), (n, std)


def test_suite_scaled_and_missing_sensor():
    s = NAV_SUITE.scaled(0.0)
    assert isinstance(s, SensorSuite) and s.usbl.std == 0.0 and s.usbl.latency_s == 0.3
    import mujoco

    bare = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ValueError, match="navigation sensor"):
        NavigationSensors(bare)


def test_next_due_is_the_next_sample_or_fix(sim):
    """next_due names the earliest new sample (100 Hz IMU) or pending USBL delivery (0.3 s)."""
    sim.reset(np.zeros(6))
    nav = NavigationSensors(sim.model, seed=0)
    assert nav.next_due() == 0.0  # every channel is due at the start
    sim.data.time = 0.0
    nav.read(sim.data)
    assert nav.next_due() == pytest.approx(0.01)
    nav2 = NavigationSensors(sim.model, suite=SensorSuite(attitude=_slow(), gyro=_slow()))
    nav2.read(sim.data)
    # with the IMU at 1 Hz the 10 Hz depth is next; with depth and DVL slowed too, the USBL
    # fix triggered at t = 0 (delivered at 0.3 s)
    assert nav2.next_due() == pytest.approx(0.1)
    nav3 = NavigationSensors(
        sim.model,
        suite=SensorSuite(attitude=_slow(), gyro=_slow(), depth=_slow(), dvl=_slow()),
    )
    nav3.read(sim.data)
    assert nav3.next_due() == pytest.approx(0.3)


def _slow():
    from odyssey_sim.closed_loop.sensors import Channel

    return Channel(1.0, 0.001)
