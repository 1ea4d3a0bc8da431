"""The pitching assembly: a slip ring (angle accumulates), thrust rotates with it, slew limit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from odyssey_plant import odyssey_command, odyssey_simulator

from odyssey_sim.conventions import FLIP
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.params import DEFAULT_PARAMS as P


def site_x_axis_body(sim: Simulator, name: str) -> np.ndarray:
    """Thruster site's x axis (its thrust direction) in the Fossen body frame."""
    sid = sim.model.site(name).id
    x_world = sim.data.site_xmat[sid].reshape(3, 3)[:, 0]
    return FLIP @ (sim.rotation().T @ x_world)


def test_ten_turns_accumulate_and_thrust_follows():
    """2 pi rad/s for 10 s: alpha = 20 pi +- 1 %, thrust along (cos a, 0, sin a) throughout."""
    sim = odyssey_simulator(thrust_lag=False)
    rate = 2 * np.pi
    thrust = 60.0
    sim.apply_command(odyssey_command(vectored_thrust=thrust, assembly_rate=rate))
    angles, worst_site, worst_force = [], 0.0, 0.0
    for _ in range(1000):
        sim.step(5)  # 10 ms
        mujoco.mj_forward(sim.model, sim.data)  # site frames and actuator forces at this pose
        alpha = sim.assembly_angle
        angles.append(alpha)
        want = np.array([np.cos(alpha), 0.0, np.sin(alpha)])
        for site in ("thruster_port", "thruster_starboard"):
            worst_site = max(worst_site, np.abs(site_x_axis_body(sim, site) - want).max())
        # the force MuJoCo actually applies to the vehicle (free-joint dofs are world frame)
        f_body = FLIP @ (sim.rotation().T @ sim.data.qfrc_actuator[:3])
        worst_force = max(worst_force, np.abs(f_body / thrust - want).max())
    angles = np.array(angles)
    print(
        f"final angle {angles[-1]:.4f} rad = {angles[-1] / (20 * np.pi):.5f} x 20 pi; "
        f"direction error: sites {worst_site:.2e}, force {worst_force:.2e}"
    )
    assert angles[-1] == pytest.approx(20 * np.pi, rel=0.01)
    assert np.all(np.diff(angles) > 0)  # no wrap: the slip ring accumulates
    assert worst_site < 1e-9
    assert worst_force < 1e-3  # the vehicle turns a little under the reaction; thrust follows


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("mode", ["rate", "angle"])
def test_servo_never_exceeds_slew_limit(sign, mode):
    """Commanded 3x above the limit (as a rate, or a far angle step): |rate| <= limit always,
    and it does reach the limit.

    The drive's rate command is clipped at the limit; the *actual* relative rate of the
    finite-stiffness velocity servo can differ from its command by ``I_axial * qdot_hull / kv``
    while the hull rocks in reaction to the spin-up (measured ~3e-4 rad/s, 2.3e-5 relative),
    hence the 1e-4 relative allowance.
    """
    sim = odyssey_simulator()
    limit = P.max_slew_rate
    if mode == "rate":
        cmd = odyssey_command(assembly_rate=sign * 3 * limit)
    else:
        cmd = odyssey_command(assembly_angle=sign * 50.0, assembly_rate=sign * 3 * limit)
    sim.apply_command(cmd)
    rates = []
    for _ in range(1500):  # 3 s
        sim.step()
        rates.append(sim.assembly_rate)
    rates = np.abs(np.array(rates))
    print(f"{mode} {sign:+}: max |rate| {rates.max():.6f} rad/s, limit {limit:.6f}")
    assert rates.max() <= limit * (1 + 1e-4)
    assert rates[-1] == pytest.approx(limit, rel=0.01)
