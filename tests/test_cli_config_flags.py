"""The command line's controller flags come from the controllers' config dataclasses: one
place per option ("controllers as configs")."""

from __future__ import annotations

import dataclasses
import json

import pytest

from odyssey_sim.cli import app as cli
from odyssey_sim.cli import run as run_cli
from odyssey_sim.registry import controller_config, controller_options, list_controllers


def test_every_cli_field_of_every_config_is_a_flag_with_its_default(capsys):
    assert cli.main(["run", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split()).replace("- ", "-")  # argparse wraps at -
    for name in list_controllers():
        cli_fields = [f for f in dataclasses.fields(controller_config(name)) if f.metadata["cli"]]
        specs = {s.name: s for s in controller_options(name)}
        for f in cli_fields:
            if f.name not in specs:  # a matrix-valued field has no flag
                continue
            assert specs[f.name].flag in text, f.name
            assert run_cli.CONTROLLER_FLAGS[specs[f.name].flag] == f.name
            if f.default is not None:
                assert f"default {f.default}" in text or f"{name} {f.default}" in text, f.name


def test_an_option_the_controller_lacks_names_the_flags_it_has(capsys):
    status = cli.main(["run", "--controller", "direct-lqr", "--n", "4", "--no-rrd"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1
    assert "--n is not an option of controller direct-lqr" in err
    assert "--force-limit" in err and "vehicle" not in err


def test_bounds_from_the_config_reach_the_flag(capsys):
    status = cli.main(["run", "--a", "1e308", "--no-rrd"])
    err = capsys.readouterr().err
    assert status == 2 and "--a must be a finite number in (0, 1e+06]" in err


def test_set_reaches_a_config_field_without_a_flag(tmp_path, capsys):
    out = tmp_path / "m.json"
    argv = ["run", "--controller", "split-zoh", "--set", "b=0", "--duration", "2"]
    assert cli.main([*argv, "--no-rrd", "--metrics", str(out)]) == 0
    assert json.loads(out.read_text())["controller"] == "split-zoh"
    assert cli.main(["run", "--set", "nope=1", "--no-rrd"]) == 2
    assert "--set nope is not an option of controller split-zoh" in capsys.readouterr().err
    assert cli.main(["run", "--set", "b", "--no-rrd"]) == 2


@pytest.mark.parametrize("vehicle", ["odyssey4-twin"])
def test_vehicle_flag_designs_for_and_runs_that_vehicle(vehicle, tmp_path):
    out = tmp_path / "m.json"
    argv = ["run", "--vehicle", vehicle, "--duration", "3", "--no-rrd", "--metrics", str(out)]
    assert cli.main(argv) == 0
    assert json.loads(out.read_text())["controller"] == "split-zoh"


def test_each_vehicle_runs_its_own_default_scenario(tmp_path):
    """Without --scenario a vehicle runs its own default (csad: surface-dp, a surface DP
    offset; Odyssey IV's heave/pitch offsets mean nothing to a surface vessel)."""
    from odyssey_sim.vehicles.catalog import get_vehicle

    assert get_vehicle("csad").default_scenario == "surface-dp"
    assert get_vehicle("odyssey4").default_scenario == "default"
    out = tmp_path / "m.json"
    argv = ["run", "--vehicle", "csad", "--controller", "dp-allocation", "--duration", "2"]
    assert cli.main([*argv, "--no-rrd", "--metrics", str(out)]) == 0
    assert set(json.loads(out.read_text())["settling_time_s"]) == {"X", "Y", "psi"}


def test_dofs_without_theta_runs_and_scores_the_held_set(tmp_path):
    """``--dofs X,Z``: a design on surge and heave that settles both (it ended in a traceback
    while the split-ZOH design assumed a six-entry state)."""
    out = tmp_path / "m.json"
    argv = ["run", "--controller", "split-zoh", "--dofs", "X,Z", "--no-rrd", "--metrics"]
    assert cli.main([*argv, str(out)]) == 0
    metrics = json.loads(out.read_text())
    assert set(metrics["settling_time_s"]) == {"X", "Z"}
    assert all(t is not None for t in metrics["settling_time_s"].values())


@pytest.mark.parametrize("controller", ["split-zoh", "dp-allocation"])
def test_a_held_set_no_actuator_reaches_is_one_line_naming_the_flag(controller, capsys):
    status = cli.main(["run", "--controller", controller, "--dofs", "phi", "--no-rrd"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1
    assert err.startswith("odyssey-sim: error: --dofs phi: no actuator of vehicle 'odyssey4'")


def test_numeric_flags_leave_the_bounds_to_the_config(capsys):
    """A flag parses its number only; the config's ``option()`` metadata words the refusal
    (integers refuse ``2.5``, the sweep amplitude its bound ``pi``)."""
    assert cli.main(["run", "--n", "2.5", "--no-rrd"]) == 2
    assert "--n must be an integer in [1, 1000], got 2.5" in capsys.readouterr().err
    assert cli.main(["run", "--sweep-amplitude", "4", "--no-rrd"]) == 2
    assert "--sweep-amplitude must be a finite number in (0, 3.14159]" in capsys.readouterr().err
    assert cli.main(["run", "--cycle", "fast", "--no-rrd"]) == 2
    assert "--cycle must be a finite number in (0, 100], got 'fast'" in capsys.readouterr().err
