"""``--help`` and ``--version``: fast, light (no MuJoCo, Rerun, matplotlib, python-control),
complete (scenario and controller names, every default), and robust to the environment
(unusable ``MUJOCO_GL``/``MPLBACKEND``, an ASCII-only terminal)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from odyssey_sim import __version__
from odyssey_sim.cli import app as cli
from odyssey_sim.cli import common

COMMANDS = [
    "run",
    "linearize",
    "sweep",
    "robustness",
    "check",
    "figures",
    "noise",
    "vehicles",
    "view",
    "timescale",
    "failures",
]
HEAVY = ("mujoco", "rerun", "matplotlib", "control")


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, **env},
    )


@pytest.mark.slow
def test_help_of_every_command_imports_nothing_heavy():
    code = (
        "import sys, contextlib, io\n"
        "from odyssey_sim.cli.app import main\n"
        f"for cmd in {COMMANDS!r} + [None]:\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        assert main([cmd, '--help'] if cmd else ['--help']) == 0\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    res = _python(code)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_command_modules_are_the_commands():
    assert [m.rsplit(".", 1)[1] for m in cli.COMMAND_MODULES] == COMMANDS
    for module in cli.COMMAND_MODULES:
        __import__(module)


def test_no_study_or_io_module_imports_argparse():
    """Every argparse line lives in odyssey_sim/cli/ (one module per command)."""
    import pathlib

    import odyssey_sim

    root = pathlib.Path(odyssey_sim.__file__).parent
    offenders = [
        str(p.relative_to(root))
        for folder in ("studies", "io")
        for p in (root / folder).rglob("*.py")
        if "argparse" in p.read_text(encoding="utf-8")
    ]
    assert offenders == []


def test_light_constants_match_the_sources():
    from odyssey_sim.closed_loop.runner import MAX_STEPS
    from odyssey_sim.plant.simulator import DEFAULT_TIMESTEP
    from odyssey_sim.registry import list_controllers
    from odyssey_sim.studies.montecarlo import DEFAULT_CONTROLLERS

    assert common.controller_names() == tuple(list_controllers())
    # the robustness study's default set is the paper's three designs
    assert DEFAULT_CONTROLLERS == ("direct-lqr", "nonlinear-thruster", "split-zoh")
    assert common.DEFAULT_TIMESTEP == DEFAULT_TIMESTEP
    assert common.MAX_STEPS == MAX_STEPS


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"odyssey-sim {__version__}"


def test_run_help_lists_names_and_defaults(capsys):
    from odyssey_sim.closed_loop.scenarios import list_scenarios

    assert cli.main(["run", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for name in (*common.controller_names(), *list_scenarios()):
        assert name in text.replace("- ", "-"), name
    for default in (
        "(default: the vehicle's, see `odyssey-sim vehicles`: split-zoh for odyssey4",
        "(default: the vehicle's",
        "(default: 0)",
        "(default: 0.002)",
        "(default: 1)",
        "default odyssey-run.rrd",
        "Ts_<dof>",
        "the last 10 % of the run",  # the settling dwell
    ):
        assert default in text, default


@pytest.mark.parametrize("command", COMMANDS)
def test_every_option_with_a_default_shows_it(command):
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    help_text = sub.format_help()
    for action in sub._actions:
        shown = action.default not in (None, "==SUPPRESS==") and action.default is not False
        if shown and action.help:
            assert "default" in (action.help + help_text), action.dest
    assert "(default: None)" not in help_text


@pytest.mark.parametrize(
    "env",
    [
        {"MUJOCO_GL": "bogus"},
        {"MPLBACKEND": "bogus"},
        {"PYTHONIOENCODING": "ascii"},
        {"LC_ALL": "C", "LANG": "C", "PYTHONIOENCODING": ""},
    ],
    ids=["mujoco-gl", "mplbackend", "ascii", "c-locale"],
)
@pytest.mark.slow
def test_help_and_a_command_survive_the_environment(env, tmp_path):
    for argv in (["run", "--help"], ["run", "--duration", "0.05", "--no-rrd"]):
        res = subprocess.run(
            [sys.executable, "-m", "odyssey_sim.cli", *argv],
            capture_output=True,
            cwd=tmp_path,
            timeout=120,
            env={**os.environ, **env},
        )
        assert res.returncode == 0, res.stderr.decode(errors="replace")
        assert b"Traceback" not in res.stderr
        assert b"Ts_X" in res.stdout or b"usage" in res.stdout


@pytest.mark.slow
def test_figures_with_a_bad_backend_refuses_cleanly(tmp_path):
    """MPLBACKEND is forced to Agg: a bad value reaches only the usual input checks."""
    res = subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "figures", "--out", "afile/figs"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
        env={**os.environ, "MPLBACKEND": "bogus"},
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert res.stderr.startswith("odyssey-sim: error: ") and res.stderr.count("\n") == 1
