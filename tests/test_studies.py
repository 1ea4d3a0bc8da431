"""Sweep parsing, parallel sweep == serial sweep, and the figures command's files."""

from __future__ import annotations

import pytest

from odyssey_sim.errors import InputError
from odyssey_sim.studies.sweep import parse_cycle_range


def test_parse_cycle_range_inclusive():
    assert parse_cycle_range("0.6:1.6:0.1") == pytest.approx(
        [0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6]
    )
    assert parse_cycle_range("1.0,1.1") == [1.0, 1.1]


@pytest.mark.parametrize("text", ["", "a:b:c", "1:2", "1:2:0", "1:2:-0.1", "-1,1", "0", "nan"])
def test_parse_cycle_range_rejects(text):
    with pytest.raises(InputError):
        parse_cycle_range(text)


@pytest.mark.slow
def test_parallel_sweep_equals_serial():
    from odyssey_sim.closed_loop.runner import sweep_cycle_times
    from odyssey_sim.studies.sweep import parallel_sweep

    cycles = [0.9, 1.2]
    par = parallel_sweep("split-zoh", cycles, duration=4.0, workers=2, progress=False)
    ser = sweep_cycle_times("split-zoh", cycles, duration=4.0)
    assert par == ser
    assert [m["cycle_s"] for m in par] == cycles


def test_parallel_sweep_validates_before_running():
    from odyssey_sim.studies.sweep import parallel_sweep

    with pytest.raises(InputError):
        parallel_sweep("no-such-controller", [1.0], progress=False)
    with pytest.raises(InputError):
        parallel_sweep("split-zoh", [1.0], scenario="nowhere", progress=False)


def _cli(*args, cwd=None):
    import subprocess
    import sys

    return subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", *args], capture_output=True, text=True, cwd=cwd
    )


@pytest.mark.parametrize(
    "args",
    [
        ["sweep", "--cycle", "1:2:0"],
        ["sweep", "--controller", "nope", "--cycle", "1.0"],
        ["sweep", "--cycle", "1.0", "--scenario", "nowhere"],
        ["sweep", "--cycle", "1.0", "--workers", "0"],
        ["sweep", "--cycle", "1.0", "--metrics", "/no/such/dir/m.json"],
        ["figures", "--out", "/no/such/dir/figs"],
    ],
)
@pytest.mark.slow
def test_study_commands_bad_input_exit_2(args, tmp_path):
    out = _cli(*args, cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert "Traceback" not in out.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_sweep_command_writes_metrics(tmp_path):
    import json

    out = _cli("sweep", "--cycle", "1.0", "--duration", "3", "--metrics", "m.json", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    runs = json.loads((tmp_path / "m.json").read_text())
    assert [r["cycle_s"] for r in runs] == [1.0]
    assert "split-zoh" in out.stdout


def test_open_loop_of_fig4_runs_and_never_actuates():
    """Fig. 4's dashed open-loop response: a Controller that commands nothing (the plant's
    thrust stays exactly zero), so the pitch mode rings on its hydrostatics alone."""
    import numpy as np

    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.studies.sweep import OpenLoop

    r = run_closed_loop(OpenLoop(), "default", duration=3.0)
    assert not r.diverged
    assert np.all(r.trajectory.thrust_actual == 0.0)
    assert np.all(r.trajectory.applied_force == 0.0)
