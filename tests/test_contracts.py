"""The Python contracts other code relies on keep their public paths (the design notes)."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from odyssey_sim.discretize import split_zoh
from odyssey_sim.robustness import stability_radius


def test_split_zoh_contract_is_exact_for_uneven_widths():
    """x[k+1] = Phi x[k] + Gamma u[k] with two inputs held over 0.3 s and 0.7 s, against the
    matrix exponential of the whole cycle computed independently."""
    A = np.array([[0.0, 1.0], [-2.0, -0.3]])
    B1, B2 = np.array([[0.0], [1.0]]), np.array([[1.0], [0.5]])
    Phi, Gamma = split_zoh(A, [B1, B2], [0.3, 0.7])
    np.testing.assert_allclose(Phi, scipy.linalg.expm(A * 1.0), rtol=1e-12)

    def held(B, w):  # integral_0^w e^{A s} ds B, by Van Loan
        M = np.zeros((3, 3))
        M[:2, :2], M[:2, 2:] = A, B
        return scipy.linalg.expm(M * w)[:2, 2:]

    g1 = scipy.linalg.expm(A * 0.7) @ held(B1, 0.3)  # first input, then carried over 0.7 s
    g2 = held(B2, 0.7)
    np.testing.assert_allclose(Gamma, np.hstack((g1, g2)), rtol=1e-10, atol=1e-14)


def test_stability_radius_contract_on_a_normal_matrix():
    """For a normal G the radius is 1 - max|eig(G)| (the distance of the spectrum to |z| = 1)."""
    G = np.diag([0.5, -0.3, 0.8])
    assert abs(stability_radius(G) - 0.2) < 1e-9


def test_linearize_json_for_every_vehicle(capsys):
    """``odyssey-sim linearize --json --vehicle V``: analytic vs MuJoCo-identified (A, B)
    within 1 % for every registered vehicle (the paper's model for Odyssey IV, the held DOFs
    with the thrusters as inputs for the surface vessel); REMUS 100, which cannot hover, about
    its cruise trim, checked against the plant's fin-step response instead."""
    import json

    from odyssey_sim.cli import app as cli
    from odyssey_sim.vehicles.catalog import vehicle_names

    for name in vehicle_names():
        if name == "remus100":  # no analytic model about cruise (tests/test_linearize_cruise.py)
            assert cli.main(["linearize", "--json", "--vehicle", name]) == 0
            result = json.loads(capsys.readouterr().out)
            assert result["about"] == "cruise" and result["analytic"] is None
            assert max(c["max_rel_error"] for c in result["step_check"].values()) < 0.03
            continue
        assert cli.main(["linearize", "--json", "--vehicle", name]) == 0
        result = json.loads(capsys.readouterr().out)
        assert result["vehicle"] == name
        assert result["max_rel_diff"]["A"] < 0.01 and result["max_rel_diff"]["B"] < 0.01
        n = len(result["state"])
        assert np.shape(result["analytic"]["A"]) == (n, n) == np.shape(result["mujoco"]["A"])
        assert np.shape(result["analytic"]["B"]) == (n, len(result["inputs"]))
