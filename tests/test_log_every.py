"""``run --log-every N`` must not change the metrics (docs/design.md §9: metrics are computed on the
full-rate trajectory whatever is logged). Written as a strict xfail for the lead engineer
(who owns the runner); the runner of "Vehicles as data" computes the metrics on every physics
step, so it passes and is a plain test."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from odyssey_sim.cli import app as cli


def _metrics(tmp_path, log_every: int) -> dict:
    out = tmp_path / f"m{log_every}.json"
    argv = ["run", "--no-rrd", "--metrics", str(out), "--log-every", str(log_every)]
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(argv) == 0
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def full_rate(tmp_path_factory):
    return _metrics(tmp_path_factory.mktemp("full"), 1)


@pytest.mark.slow
@pytest.mark.parametrize("n", [1, 7, 1_000_000])
def test_log_every_does_not_change_the_metrics(n, full_rate, tmp_path):
    logged = _metrics(tmp_path, n)
    assert logged.pop("log_every", n) == n
    reference = dict(full_rate)
    reference.pop("log_every", None)
    assert logged == reference
