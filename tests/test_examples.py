"""The README's Python examples run as a user would run them, from a folder of their own."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((REPO / "examples").glob("*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.name)
@pytest.mark.slow
def test_example_runs_and_writes_its_recording(script, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    written = list(tmp_path.glob("*.rrd"))
    assert len(written) == 1 and written[0].stat().st_size > 0


@pytest.mark.slow
def test_user_controller_runs_from_the_command_line(tmp_path):
    """``--controller package.module:Class`` loads a user's controller from the working
    folder (README "Using it from Python")."""
    (tmp_path / "examples").mkdir()
    (tmp_path / "examples" / "custom_controller.py").write_text(
        (REPO / "examples" / "custom_controller.py").read_text()
    )
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys; from odyssey_sim.cli import main; sys.exit(main())",
            "run",
            "--controller",
            "examples.custom_controller:ProjectedPD",
            "--duration",
            "2",
            "--no-rrd",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    assert "projected-pd" in proc.stdout
