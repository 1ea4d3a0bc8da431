"""Error messages name the flag the user typed and the accepted range, in one wording
(:mod:`odyssey_sim.validation`), and are checked before any work starts."""

from __future__ import annotations

import pytest

from odyssey_sim.cli import app as cli


@pytest.fixture
def no_work(monkeypatch):
    # imported first, so that a module importing parallel_map by name binds the real one (a
    # first import while it is patched would keep the patch after the test)
    import odyssey_sim.studies.montecarlo
    import odyssey_sim.studies.timescale  # noqa: F401

    def boom(*a, **k):
        raise AssertionError("work started")

    monkeypatch.setattr("odyssey_sim.closed_loop.runner.run_closed_loop", boom)
    monkeypatch.setattr("odyssey_sim.studies.parallel.parallel_map", boom)
    monkeypatch.setattr("odyssey_sim.studies.montecarlo.parallel_map", boom)
    monkeypatch.setattr("odyssey_sim.studies.timescale.parallel_map", boom)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["run", "--controller", "direct-lqr", "--n", "4"],
            "--n is not an option of controller direct-lqr; its options: ",
        ),
        (
            ["run", "--controller", "nonlinear-thruster", "--a", "1"],
            "--a is not an option of controller nonlinear-thruster; its options: --cycle",
        ),
        (["run", "--cycle", "1e300"], "--cycle must be a finite number in (0, 100], got 1e+300"),
        (["run", "--cycle", "50"], "--cycle must be a finite number in (0, 30] (at least one"),
        (["run", "--cycle", "nan"], "--cycle must be a finite number in (0, 100], got nan"),
        (["run", "--a", "nan"], "--a must be a finite number in (0, 1e+06], got nan"),
        (["run", "--duration", "inf"], "--duration must be a finite number in (0, inf), got inf"),
        (["sweep", "--duration", "nan"], "--duration must be a finite number in (0, inf), got nan"),
        (["robustness", "--duration", "-1"], "--duration must be a finite number in (0, inf)"),
        (["run", "--n", "0"], "--n must be an integer in [1, 1000], got 0"),
        (["run", "--seed", "1.5"], "--seed must be an integer in [0, 4294967295], got '1.5'"),
        (
            ["robustness", "--samples", "1000000000"],
            "--samples must be an integer in [1, 10000], got 1000000000",
        ),
        (["sweep", "--workers", "0"], "--workers must be an integer in [1, 256], got 0"),
        (["run", "--duration", "1e308"], "--duration 1e+308 s at a 0.002 s physics step is inf"),
        (["run", "--scenario", "moon"], "--scenario must be one of default, "),
        (["run", "--controller", "pid"], "--controller must be one of direct-lqr, "),
        (["robustness", "--controllers", "pid"], "--controllers must be one of direct-lqr, "),
        (["robustness", "--vehicle", "csad"], "--vehicle must be one of odyssey4, odyssey4-twin"),
        (
            ["robustness", "--vehicle", "odyssey4-twin"],
            "--vehicle 'odyssey4-twin' has 2 azimuth units; controller 'nonlinear-thruster'",
        ),
        (
            ["run", "--controller", "nonlinear-thruster", "--vehicle", "odyssey4-twin"],
            "--vehicle 'odyssey4-twin' has 2 azimuth units",
        ),
        (["sweep", "--cycle", "0.001:1000:0.000001"], "limit"),
        (["figures", "--out", ""], "--out must name a file or folder, got ''"),
        (["check", "--case", "nope"], "--case must be one of direct-lqr, "),
    ],
)
@pytest.mark.slow
def test_message_names_the_flag_and_range(argv, message, no_work, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main([*argv, "--no-rrd"] if argv[0] == "run" else argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("odyssey-sim: error: ") and err.count("\n") == 1, err
    assert message in err, err
    assert "Phi" not in err and "'n'" not in err
    assert list(tmp_path.iterdir()) == []


def test_a_design_unstable_on_the_exact_model_warns_in_one_line(tmp_path, capsys):
    """``--design quarter --phase start`` is unstable on the exact rotating model (spectral
    radius 1.021): the run goes on, with one warning line naming it."""
    from odyssey_sim.cli import app as cli

    argv = ["run", "--design", "quarter", "--phase", "start", "--duration", "1", "--no-rrd"]
    cli.main(argv)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("odyssey-sim: warning: split-zoh")
    assert "unstable on the exact rotating model" in lines[0]
    radius = float(lines[0].rsplit("spectral radius ", 1)[1].rstrip(")"))
    assert radius > 1.0  # measured 1.021 on the design model


def test_an_internal_error_is_one_line_for_users_and_a_traceback_under_test(monkeypatch, capsys):
    # a bug (an exception no check anticipated) must not print a traceback at a user: one
    # line naming it and how to see the traceback, exit 1; the suite sets ODYSSEY_SIM_DEBUG
    # so that every "no traceback" test still catches bugs
    import odyssey_sim.cli.vehicles as vehicles_cli
    from odyssey_sim.cli import app

    def broken(args):
        raise ValueError("something no check anticipated")

    monkeypatch.setattr(vehicles_cli, "handle", broken)
    with pytest.raises(ValueError, match="no check anticipated"):
        app.main(["vehicles"])
    capsys.readouterr()
    monkeypatch.delenv(app.DEBUG_ENV)
    assert app.main(["vehicles"]) == app.EXIT_FAILURE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "internal error" in err[0] and "no check anticipated" in err[0]
    assert f"{app.DEBUG_ENV}=1" in err[0]
