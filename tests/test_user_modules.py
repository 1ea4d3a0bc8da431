"""A user's own modules (``--controller mod:Class``, ``--vehicle mod:function``) that fail, and
wrong types at the public entry points: one line, the right exit status, nothing written.

Exit 3 for user code that ran and failed (a syntax error, an exception or ``sys.exit`` at
import or in ``__init__``, a vehicle function that raises or returns something else), 2 for a
name that does not resolve. The CLI cases run real processes in a folder holding the modules.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from odyssey_sim.errors import InputError, UserCodeError

CLI = [sys.executable, "-m", "odyssey_sim.cli"]

MODULES = {
    "syntax_bad.py": "def broken(:\n",
    "raises_at_import.py": "raise RuntimeError('boom at import')\n",
    "exits_at_import.py": "import sys\nsys.exit(5)\n",
    "needs_missing.py": "import no_such_dependency_xyz\n",
    "ctrls.py": """
        import dataclasses
        import sys

        from odyssey_sim.controllers.direct_lqr import DirectLQR
        from odyssey_sim.vehicles import catalog
        from odyssey_sim.vehicles.odyssey4 import odyssey4
        from odyssey_sim.vehicles.params import DEFAULT_PARAMS


        class RaisesInInit(DirectLQR):
            def __init__(self, config):
                raise ValueError("bad gains")


        class ExitsInInit(DirectLQR):
            def __init__(self, config):
                sys.exit(4)


        class Plain(DirectLQR):
            pass


        def mine(params):
            return dataclasses.replace(odyssey4(params), name="mine")


        catalog.register("mine", mine, DEFAULT_PARAMS)  # registered by the user's own module


        def boat():
            return dataclasses.replace(odyssey4(DEFAULT_PARAMS), name="boat")


        def not_a_spec():
            return 42


        def raises():
            raise KeyError("nope")
        """,
}


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("usermods")
    for name, text in MODULES.items():
        (path / name).write_text(textwrap.dedent(text))
    return path


def _run(folder: Path, *argv: str) -> tuple[int, str, str]:
    out = folder / "out"
    out.mkdir(exist_ok=True)
    proc = subprocess.run([*CLI, *argv], cwd=folder, capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


CONTROLLER_CASES = [
    ("syntax_bad:X", 3, "importing module 'syntax_bad' raised SyntaxError"),
    ("raises_at_import:X", 3, "importing module 'raises_at_import' raised RuntimeError: boom"),
    ("exits_at_import:X", 3, "importing module 'exits_at_import' called sys.exit(5)"),
    ("needs_missing:X", 3, "raised ModuleNotFoundError: No module named 'no_such_dependency_xyz'"),
    ("ctrls:RaisesInInit", 3, "controller 'ctrls:RaisesInInit': __init__ raised ValueError: bad"),
    ("ctrls:ExitsInInit", 3, "controller 'ctrls:ExitsInInit': __init__ called sys.exit(4)"),
    ("no_such_module_xyz:X", 2, "--controller 'no_such_module_xyz:X': cannot import"),
    ("ctrls:Nope", 2, "--controller 'ctrls:Nope': 'Nope' in 'ctrls' is not a"),
]


@pytest.mark.slow
@pytest.mark.parametrize("controller, code, message", CONTROLLER_CASES)
def test_bad_controller_module(folder, controller, code, message) -> None:
    rc, out, err = _run(
        folder, "run", "--controller", controller, "--duration", "0.5", "--rrd", "out/r.rrd"
    )
    assert rc == code, err
    assert message in _one_line(err)
    assert list((folder / "out").iterdir()) == []


VEHICLE_CASES = [
    ("ctrls:not_a_spec", 3, "vehicle 'ctrls:not_a_spec': not_a_spec() returned int 42, not an"),
    ("ctrls:raises", 3, "vehicle 'ctrls:raises': raises() raised KeyError: 'nope'"),
    ("raises_at_import:boat", 3, "importing module 'raises_at_import' raised RuntimeError"),
    ("ctrls:nothere", 2, "--vehicle 'ctrls:nothere': 'nothere' in 'ctrls' is not a function"),
    ("no_such_module_xyz:f", 2, "--vehicle 'no_such_module_xyz:f': cannot import"),
    ("odyssey9", 2, "--vehicle must be one of odyssey4"),
]


@pytest.mark.slow
@pytest.mark.parametrize("vehicle, code, message", VEHICLE_CASES)
def test_bad_vehicle_function(folder, vehicle, code, message) -> None:
    rc, out, err = _run(folder, "linearize", "--vehicle", vehicle)
    assert rc == code, err
    assert message in _one_line(err)


@pytest.mark.slow
def test_vehicle_registered_by_the_controller_module_is_accepted(folder) -> None:
    rc, out, err = _run(
        folder, "run", "--controller", "ctrls:Plain", "--vehicle", "mine", "--duration", "0.5",
        "--no-rrd",
    )  # fmt: skip
    assert rc == 0, err
    assert "Plain" in out or "direct-lqr" in out


@pytest.mark.slow
def test_vehicle_function_on_linearize_and_sweep(folder) -> None:
    rc, out, err = _run(folder, "linearize", "--json", "--vehicle", "ctrls:boat")
    assert rc == 0, err
    assert '"vehicle": "boat"' in out
    rc, out, err = _run(
        folder, "sweep", "--vehicle", "ctrls:boat", "--cycle", "1.0", "--duration", "1",
        "--workers", "1",
    )  # fmt: skip
    assert rc == 0, err


# ---- in process: the registry and the catalog ---------------------------------------------------
def test_registry_classifies_user_module_failures(folder, monkeypatch) -> None:
    from odyssey_sim.registry import controller_class

    monkeypatch.chdir(folder)
    monkeypatch.syspath_prepend(str(folder))
    with pytest.raises(UserCodeError) as info:
        controller_class("raises_at_import:X")
    assert info.value.call == "import" and "boom at import" in str(info.value)
    with pytest.raises(InputError, match="cannot import 'no_such_module_xyz'"):
        controller_class("no_such_module_xyz:X")
    with pytest.raises(InputError, match="controller must be a registered name"):
        controller_class("ctrls:")


def test_catalog_types_are_checked(folder, monkeypatch) -> None:
    from odyssey_sim.vehicles import catalog

    with pytest.raises(InputError, match="builder must be a callable"):
        catalog.register("v", None, None)
    with pytest.raises(InputError, match="name must be a non-empty vehicle name"):
        catalog.register(None, lambda p: p, 1)
    with pytest.raises(InputError, match="parameters must be"):
        catalog.register("v", lambda p: p, None)
    with pytest.raises(InputError, match="builder must return a VehicleSpec named 'v', got int"):
        catalog.register("v", lambda p: 3, 1)
    with pytest.raises(UserCodeError, match=r"builder\(parameters\) raised ZeroDivisionError"):
        catalog.register("v", lambda p: 1 / 0, 1)
    with pytest.raises(InputError, match="vehicle must be one of"):
        catalog.get_vehicle(None)
    with pytest.raises(InputError, match="vehicle must be a VehicleSpec"):
        catalog.rebuild("odyssey4", None)
    assert "v" not in catalog.vehicle_names()


def test_tables_types_are_checked() -> None:
    from odyssey_sim.io.tables import format_metrics_table, format_summary

    with pytest.raises(InputError, match="runs must be a sequence of metrics mappings"):
        format_metrics_table(None)
    with pytest.raises(InputError, match=r"runs\[0\] must be a metrics mapping, got int"):
        format_metrics_table([1])
    with pytest.raises(InputError, match=r"runs\[0\] lacks the metrics controller"):
        format_metrics_table([{}])
    with pytest.raises(InputError, match="result must be a MonteCarloResult"):
        format_summary(None)


def test_recording_types_are_checked(tmp_path) -> None:
    from odyssey_sim.io.recording import live, save_recording

    with pytest.raises(InputError, match="traj must be an odyssey_sim.closed_loop"):
        save_recording(None, tmp_path / "x.rrd")
    with pytest.raises(InputError, match="vehicle must be an odyssey_sim.vehicles.spec"):
        live.LiveStream(None, serve=True)
    with pytest.raises(InputError, match="connect URL must look like"):
        live.check_connect_url(None)
    assert list(tmp_path.iterdir()) == []


def test_noise_warns_when_the_samples_are_too_few() -> None:
    from odyssey_sim.cli.noise import MIN_SAMPLES, sample_warning

    text = sample_warning(14, 1.0, 30.0)
    assert text is not None and "only 14 samples" in text and "19%" in text
    assert f"--duration {30 + MIN_SAMPLES}" in text and "\n" not in text
    assert sample_warning(MIN_SAMPLES, 1.0, 30.0) is None
