"""``odyssey-sim run --record-hz``: the recording's rate is an option (default 50 Hz, ``full``
possible) and the metrics never depend on it."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from odyssey_sim.cli import run as run_cli
from odyssey_sim.closed_loop import build
from odyssey_sim.errors import InputError


def test_default_rate_has_one_value():
    from odyssey_sim.io.recording.series import DEFAULT_MAX_RATE_HZ

    assert run_cli.DEFAULT_RECORD_HZ == build.DEFAULT_RECORD_HZ == DEFAULT_MAX_RATE_HZ
    assert run_cli.MAX_RECORD_HZ == build.MAX_RECORD_HZ
    assert build.RunOptions().record_hz == DEFAULT_MAX_RATE_HZ
    assert build.RunOptions(record_hz=None).record_hz is None
    for bad in (0.0, -5.0, float("nan"), "50", True):
        with pytest.raises(InputError, match="^record_hz must be"):
            build.RunOptions(record_hz=bad)


def _recorded_samples(path) -> int:
    from rerun.chunk import RrdReader

    for ch in RrdReader(path).store().stream().to_chunks():
        if ch.entity_path == "/__properties/run":
            rb = ch.to_record_batch()
            if "n_samples_recorded" in rb.schema.names:
                return int(np.ravel(rb.column("n_samples_recorded").to_pylist()[-1])[0])
    raise KeyError("n_samples_recorded")


def _run(tmp_path, tag, *flags):
    metrics, rrd = tmp_path / f"{tag}.json", tmp_path / f"{tag}.rrd"
    r = subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "run", "--controller", "split-zoh",
         "--duration", "3", "--metrics", str(metrics), "--rrd", str(rrd), *flags],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    return json.loads(metrics.read_text()), _recorded_samples(rrd)


@pytest.mark.slow
def test_metrics_do_not_depend_on_the_recording_rate(tmp_path):
    default, n50 = _run(tmp_path, "default")
    slow, n5 = _run(tmp_path, "slow", "--record-hz", "5")
    full, n_full = _run(tmp_path, "full", "--record-hz", "full")
    assert default == slow == full
    # 3 s at 2 ms = 1501 rows: every row, every 10th (50 Hz) plus the last, every 100th (5 Hz)
    assert n_full == 1501 and n50 == 151 and n5 == 16


def test_bad_record_rate_is_one_line_exit_2():
    r = subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", "run", "--record-hz", "0", "--no-rrd"],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "odyssey-sim: error: --record-hz must be a finite number in (0, 1e+06], got 0.0"
    ]
