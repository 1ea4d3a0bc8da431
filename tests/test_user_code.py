"""A controller is user code: whatever goes wrong inside its reset/update is a UserCodeError that
names the controller, the call and the simulated time (the CLI: one line, exit status 3), and a
real plant blow-up stays a DivergenceError."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from odyssey_plant import odyssey_command

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.errors import UserCodeError
from odyssey_sim.interfaces import Controller, PlantCommand, UnitCommand
from odyssey_sim.registry import make_controller


class Scripted(Controller):
    """Calls ``behaviour(t)`` in update from ``t >= at`` (else a constant thrust)."""

    name = "scripted"

    def __init__(self, behaviour, at=0.5, in_reset=False):
        super().__init__()
        self.update_period = 0.1
        self.behaviour, self.at, self.in_reset = behaviour, at, in_reset

    def reset(self, measurement):
        if self.in_reset:
            return self.behaviour(measurement.t)

    def update(self, measurement):
        if measurement.t >= self.at - 1e-9:
            return self.behaviour(measurement.t)
        return odyssey_command(vectored_thrust=10.0)


def _raise(t):
    raise ZeroDivisionError("division by zero\nsecond line")


def _exit(t):
    sys.exit(0)


def _unit(thrust):
    return lambda t: PlantCommand(units={"assembly": UnitCommand(thrust=thrust)})


CASES = [
    (_raise, False, "update", r"raised ZeroDivisionError: division by zero second line"),
    (_raise, True, "reset", r"raised ZeroDivisionError"),
    (_exit, False, "update", r"called sys\.exit\(0\)"),
    (lambda t: None, False, "update", r"returned None, not a PlantCommand"),
    (lambda t: {"thrust": 1}, False, "update", r"not a PlantCommand"),
    (_unit(("10", 10.0)), False, "update", r"thrust for unit 'assembly' that is not a sequence"),
    (_unit(10.0), False, "update", r"not a sequence of numbers"),
    (_unit((True, 1.0)), False, "update", r"not a sequence of numbers"),
    (_unit((float("inf"), 1.0)), False, "update", r"non-finite command"),
    (
        lambda t: PlantCommand(fixed={"cross_bow": float("nan")}),
        False,
        "update",
        "non-finite command",
    ),
]


@pytest.mark.parametrize(("behaviour", "in_reset", "call", "what"), CASES)
def test_user_code_failures_are_user_code_errors(behaviour, in_reset, call, what):
    with pytest.raises(UserCodeError) as info:
        run_closed_loop(Scripted(behaviour, in_reset=in_reset), "default", duration=2.0)
    err = info.value
    text = str(err)
    assert "\n" not in text
    assert text.startswith("controller 'scripted' (test_user_code.Scripted): " + call)
    assert err.call == call
    t = 0.0 if in_reset else 0.5
    assert err.time == pytest.approx(t) and text.endswith(f"at t = {t:.3f} s")
    assert re.search(what, text), text


@pytest.mark.parametrize("compiled", [False, True])
def test_registered_controllers_go_through_the_same_path(compiled, monkeypatch):
    ctrl = make_controller("direct-lqr")  # its law runs inside the compiled loop when compiled

    def broken(measurement):
        raise RuntimeError("sensor table missing")

    monkeypatch.setattr(ctrl, "update", broken)
    with pytest.raises(UserCodeError, match=r"^controller 'direct-lqr' .*update raised "
                       r"RuntimeError: sensor table missing at t = 0\.000 s$"):  # fmt: skip
        run_closed_loop(ctrl, "default", duration=1.0, compiled=compiled)


@pytest.mark.slow
def test_cli_exit_status_3_and_one_line(tmp_path):
    (tmp_path / "quitter.py").write_text(
        textwrap.dedent(
            """
            import sys
            from odyssey_sim.interfaces import Controller, PlantCommand

            class Quitter(Controller):
                name = "quitter"
                def reset(self, measurement):
                    pass
                def update(self, measurement):
                    if measurement.t > 0.25:
                        sys.exit(0)
                    return PlantCommand()

            class NaNs(Quitter):
                name = "nans"
                def update(self, measurement):
                    return PlantCommand(fixed={"cross_bow": float("nan")})
            """
        )
    )
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    for cls, what in (("Quitter", "called sys.exit(0)"), ("NaNs", "non-finite command")):
        r = subprocess.run(
            [sys.executable, "-m", "odyssey_sim.cli", "run", "--controller", f"quitter:{cls}",
             "--duration", "1", "--no-rrd"],
            capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path,
        )  # fmt: skip
        assert r.returncode == 3, (r.returncode, r.stderr)
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
        assert what in lines[0] and "update" in lines[0] and "at t = " in lines[0], lines[0]
        assert not list(tmp_path.glob("*.rrd"))


def test_numpy_thrust_vectors_are_numbers_too():
    ok = Scripted(_unit(np.array([10.0, 10.0])))
    r = run_closed_loop(ok, "default", duration=1.0)
    assert not r.diverged and r.trajectory.thrust_cmd[-1, :2].tolist() == [10.0, 10.0]
    with pytest.raises(UserCodeError, match="not a sequence of numbers"):
        run_closed_loop(Scripted(_unit(np.ones((2, 1)))), "default", duration=1.0)
