"""The assembly's spin-up reacts on the hull (angular momentum), and the runner starts
split-ZOH in its steady cycle unless asked to spin up from rest."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from odyssey_plant import odyssey_command, odyssey_simulator

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.plant.hydrodynamics import HydroSwitches
from odyssey_sim.registry import make_controller


def test_spin_up_reaction_conserves_angular_momentum():
    """No external torque (gravity, buoyancy, damping off): spinning the assembly up to omega
    leaves the hull pitching the other way. With the composite mass matrix (rigid + added, in
    body coordinates) M, momentum conservation from rest gives the hull velocities
    xi_6 = -M[:6,:6]^-1 M[:6,6] omega — nose-up for a positive (MuJoCo +y) spin."""
    sim = odyssey_simulator(hydro=HydroSwitches(damping=False, buoyancy=False, fin_lift=False))
    sim.model.opt.gravity[:] = 0.0
    omega = 2 * math.pi
    sim.apply_command(odyssey_command(assembly_rate=omega))
    sim.step(100)  # 0.2 s: the 10 ms velocity servo has converged
    m = sim.hydro.m_body + sim.hydro.m_added_full
    expected = -np.linalg.solve(m[:6, :6], m[:6, 6] * sim.assembly_rate)
    theta_dot = sim.paper_state()[5]
    assert sim.assembly_rate == pytest.approx(omega, rel=1e-3)
    assert theta_dot == pytest.approx(-expected[4], rel=1e-2)  # Fossen q = -w_y (MuJoCo)
    assert theta_dot > 0  # reaction of a +y (port) spin pitches the nose up


def test_runner_starts_split_zoh_in_its_steady_cycle():
    c = make_controller("split-zoh", cycle=1.0)
    assert c.steady_unit_rates == {"assembly": pytest.approx(2 * math.pi)}
    steady = run_closed_loop(c, "default", duration=0.5)
    assert steady.trajectory.assembly_rate[0] == pytest.approx(2 * math.pi)
    c2 = make_controller("split-zoh", cycle=1.0)
    rest = run_closed_loop(c2, "default", duration=0.5, spin_up=True)
    assert rest.trajectory.assembly_rate[0] == 0.0
    assert make_controller("nonlinear-thruster").steady_unit_rates == {}


def test_spin_up_transient_spoils_the_discrete_prediction():
    """At 1/10 of the default offset (linear regime, lag off) the discrete model predicts the
    MuJoCo samples of theta to ~0.5 % RMS of the offset from a steady spin, but spinning up
    from rest pitches the hull by a comparable amount (measured ~23 %)."""
    sc = get_scenario("default")
    sc = sc.replace(initial_state=tuple(0.1 * np.asarray(sc.initial_state)))

    def theta_gap(spin_up: bool) -> float:
        c = make_controller("split-zoh", phase="start")
        run_closed_loop(c, sc, duration=20.0, thrust_lag=False, spin_up=spin_up)
        xs = np.array([h[1] for h in c.history])
        pred = c.predict(xs[0], len(xs) - 1)
        return float(np.sqrt(np.mean((pred[:, 2] - xs[:, 2]) ** 2)) / abs(xs[0, 2]))

    steady, rest = theta_gap(False), theta_gap(True)
    assert steady < 0.02
    assert rest > 5 * steady


def test_mass_matrix_used_is_mujocos():
    """The hydrodynamics' body-coordinate mass matrix is MuJoCo's at an arbitrary attitude
    after the rotation S (a check on the cached factorisation)."""
    sim = odyssey_simulator()
    d = sim.data
    d.qpos[3:7] = [0.9, 0.1, -0.3, 0.2]
    d.qpos[3:7] /= np.linalg.norm(d.qpos[3:7])
    d.qpos[7] = 1.3
    mujoco.mj_forward(sim.model, d)
    full = np.zeros((sim.model.nv, sim.model.nv))
    mujoco.mj_fullM(sim.model, d, full)
    rot = d.xmat[1].reshape(3, 3)
    s = np.eye(sim.model.nv)
    s[:3, :3] = rot.T
    np.testing.assert_allclose(s @ full @ s.T, sim.hydro.m_body, atol=1e-9)
