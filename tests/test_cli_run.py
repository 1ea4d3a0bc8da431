"""`odyssey-sim run`: metrics JSON, recording, bad input (exit 2, nothing written), divergence."""

from __future__ import annotations

import dataclasses
import json

import pytest

from odyssey_sim.cli import app as cli
from odyssey_sim.closed_loop.metrics import METRIC_KEYS


@pytest.mark.parametrize(
    "argv",
    [
        ["--controller", "pid"],
        ["--cycle", "0"],
        ["--cycle", "-1"],
        ["--duration", "-2"],
        ["--n", "0"],
        ["--scenario", "nowhere"],
        ["--metrics", "missing-folder/m.json"],
        ["--rrd", "missing-folder/r.rrd"],
        ["--metrics", "."],
    ],
)
@pytest.mark.slow
def test_bad_input_exit_2_nothing_written(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    if "--rrd" not in argv:
        argv = [*argv, "--no-rrd"] if "--metrics" not in argv else argv
    assert (
        cli.main(["run", *argv, "--duration", "1"] if "--duration" not in argv else ["run", *argv])
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("odyssey-sim: error:")
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_run_writes_metrics_json_atomically(tmp_path, capsys):
    out = tmp_path / "m.json"
    rc = cli.main(["run", "--duration", "2", "--no-rrd", "--metrics", str(out)])
    assert rc == 0
    metrics = json.loads(out.read_text())
    assert tuple(metrics) == METRIC_KEYS and metrics["controller"] == "split-zoh"
    assert metrics["cycle_s"] == 1.0
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]  # no temp file left
    assert "Ts_X" in capsys.readouterr().out


def test_default_run_writes_recording(tmp_path, monkeypatch, capsys):
    pytest.importorskip("odyssey_sim.io.recording")
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "--duration", "1"]) == 0
    assert (tmp_path / "odyssey-run.rrd").stat().st_size > 0
    assert "rerun odyssey-run.rrd" in capsys.readouterr().out


def test_divergence_exit_1(tmp_path, monkeypatch, capsys):
    import odyssey_sim.closed_loop.runner as runner

    real = runner.run_closed_loop

    def diverging(*args, **kwargs):
        r = real(*args, **kwargs)
        m = dict(r.metrics, diverged=True)
        return dataclasses.replace(r, metrics=m, diverged=True)

    monkeypatch.setattr(runner, "run_closed_loop", diverging)
    out = tmp_path / "m.json"
    rc = cli.main(
        ["run", "--controller", "direct-lqr", "--duration", "1", "--no-rrd", "--metrics", str(out)]
    )
    assert rc == 1
    assert json.loads(out.read_text())["diverged"] is True
    assert "diverged" in capsys.readouterr().err
