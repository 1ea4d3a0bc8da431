"""Odyssey IV held in six DOFs on station-keeping: the held-DOF option and the run."""

from __future__ import annotations

import pytest

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.errors import InputError
from odyssey_sim.linear.lifted import ALL_DOFS, held_dofs_option
from odyssey_sim.registry import make_controller


def test_dofs_option() -> None:
    assert held_dofs_option(None, ("X", "Z", "theta")) == ("X", "Z", "theta")
    assert held_dofs_option("all", ()) == ALL_DOFS
    assert held_dofs_option("psi,X", ()) == ("X", "psi")  # pose order
    for bad in ("", "X,X", "roll", "all,X"):
        with pytest.raises(InputError):
            held_dofs_option(bad, ())


def test_six_dof_design_uses_the_cross_body_thrusters() -> None:
    c = make_controller("split-zoh", dofs="all")
    # the bow and stern thrusters push along y: they act on sway and yaw only
    assert c.fixed_names == ("cross_bow", "cross_stern")
    assert c.held_dofs == ALL_DOFS
    assert c.exact_model_radius < 1.0


def test_split_zoh_holds_the_controllable_dofs() -> None:
    result = run_closed_loop(make_controller("split-zoh", dofs="all"), "station-keeping")
    ts = result.metrics["settling_time_s"]
    assert not result.metrics["diverged"]
    for dof in ("X", "Y", "Z", "theta", "psi"):
        assert ts[dof] is not None, ts
    # roll has no actuator: only the hydrostatics restore it; it stays bounded by its start
    assert result.metrics["holding_rms"]["phi"] < 0.0873  # 5 deg
