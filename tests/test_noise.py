"""Predicted vs measured noise rejection (odyssey_sim.studies.noise, odyssey-sim noise)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from odyssey_sim.closed_loop.scenarios import get_scenario
from odyssey_sim.registry import make_controller
from odyssey_sim.studies import noise


def test_truth_prediction_matches_linear_monte_carlo():
    """The Lyapunov std of the split-ZOH design loop equals that of a long simulation of the
    same discrete loop (x, delay state, held disturbance, state noise) within 5 %."""
    c = make_controller("split-zoh")
    sc = get_scenario("noisy")
    pred, bw, sens, h = noise.predict(c, "truth", sc, 5.0)
    Phi, Gamma, Gw, Kz, Kd, q, lifted = noise._design_loop(c, c.update_period)
    rng = np.random.default_rng(5)
    x, d = np.zeros(q), 0.0
    xs = []
    std_n = np.asarray(sc.noise_std)
    for _ in range(40000):
        u = -(Kz @ (x + std_n * rng.standard_normal(6))) - Kd[:, 0] * d
        x = Phi @ x + Gamma @ u + Gw @ (5.0 * rng.standard_normal(Gw.shape[1]))
        d = u[-1]
        xs.append(x[:3].copy())
    sim_std = np.std(np.array(xs[200:]), axis=0)
    np.testing.assert_allclose(sim_std, [pred[k] for k in noise.DOFS], rtol=0.05)
    assert h == 1.0 and 0.1 < bw < 2.0
    # a constant forward push moves the vehicle forward (no integral action): positive m/N
    assert sens["X"] > 0 and sens["Z"] > 0


def test_noise_cli_json_keys(tmp_path):
    out = tmp_path / "noise.json"
    r = subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "noise", "--duration", "45", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    for key in ("predicted_std", "measured_std"):
        assert set(data[key]) == {"X", "Z", "theta"}
        assert all(v > 0 for v in data[key].values())
    assert data["bandwidth_rad_s"] > 0 and data["disturbance_std_N"] == 5.0


def test_kalman_prediction_refused_for_continuous():
    c = make_controller("direct-lqr")
    with pytest.raises(ValueError, match="lifted"):
        noise.predict(c, "kalman", get_scenario("noisy"), 5.0)
