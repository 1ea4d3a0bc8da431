"""Property test: any argument list, any command — exit status in {0, 1, 2, 130}, no
traceback, and nothing left behind when the input is refused (exit 2).

Driven in-process through :func:`odyssey_sim.cli.app.main`. The property is about parsing,
validation and output handling, so the expensive work is kept tiny or replaced: ``run`` runs
for real but at most 0.1 s of simulated time; for the study commands (sweep, robustness,
check, figures, linearize) the function that would start the work raises :class:`_WorkStarted`
— by then every input check has passed, and the test checks that nothing has been written.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from odyssey_sim.cli import app as cli

FLAGS = {
    "run": [
        "--controller", "--duration", "--scenario", "--seed", "--metrics", "--rrd", "--no-rrd",
        "--cycle", "--n", "--a", "--b", "--design", "--phase", "--sweep-amplitude",
        "--lag-compensation", "--width", "--signum", "--timestep", "--no-lag", "--spin-up",
        "--log-every",
    ],
    "sweep": [
        "--controller", "--cycle", "--scenario", "--duration", "--seed", "--workers", "--metrics",
    ],
    "robustness": [
        "--controllers", "--samples", "--seed", "--duration", "--scenario", "--workers", "--json",
    ],
    "check": ["--baseline", "--update", "--case", "--workers", "--verbose"],
    "figures": ["--out", "--workers"],
    "linearize": ["--json"],
}  # fmt: skip
VALUES = [
    "nan", "inf", "-inf", "-1", "0", "0.5", "1", "4", "1e308", "1e-300", "abc", "", " ",
    "2:1:0.1", "0.9,1.1", "1:2:0", "split-zoh", "direct-lqr", "nonlinear-thruster",
    "direct-lqr,split-zoh", "default", "noisy", "exact", "tanh", "direct-lqr-x", "adir", "afile",
    "afile/x", "missing/x", "/dev/null", "apipe", "out.json", "Δ", "--help",
]  # fmt: skip


class _WorkStarted(BaseException):
    """Raised where a study would start its runs (all input checks passed)."""


def _stop(*args, **kwargs):
    raise _WorkStarted


@st.composite
def _argv(draw):
    command = draw(st.sampled_from(sorted(FLAGS)))
    argv = [command]
    for flag in draw(st.lists(st.sampled_from(FLAGS[command]), max_size=4)):
        argv.append(flag)
        if draw(st.integers(0, 4)):  # mostly with a value, sometimes without
            argv.append(draw(st.sampled_from(VALUES)))
    return argv


@pytest.fixture(scope="module")
def patched():
    import odyssey_sim.cli.linearize
    import odyssey_sim.closed_loop.runner as runner
    import odyssey_sim.studies.montecarlo as mc
    import odyssey_sim.studies.regression as regression
    import odyssey_sim.studies.sweep as sweep

    real = runner.run_closed_loop

    def tiny(controller, scenario, **kwargs):
        kwargs["duration"] = min(kwargs.get("duration") or 0.1, 0.1)
        return real(controller, scenario, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "run_closed_loop", tiny)
        mp.setattr(sweep, "parallel_sweep", _stop)
        mp.setattr(sweep, "make_figures", _checked_figures)
        mp.setattr(mc, "run_monte_carlo", _stop)
        mp.setattr(regression, "_run_jobs", _stop)
        mp.setattr(odyssey_sim.cli.linearize, "handle", _stop)  # main() rebuilds the parser
        yield


def _checked_figures(out_dir, *, workers=None, what="figures folder"):
    """make_figures up to its output checks (the folder and a file in it), then stop."""
    from odyssey_sim.io.outputs import OutputSet

    with OutputSet() as outputs:
        outputs.folder(out_dir, what).file("fig2.png")
        raise _WorkStarted


def _prepare(folder: Path) -> set[str]:
    (folder / "afile").write_text("x\n")
    (folder / "adir").mkdir()
    os.mkfifo(folder / "apipe")
    return {p.name for p in folder.iterdir()}


@settings(
    max_examples=120,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(argv=_argv())
@pytest.mark.slow
def test_any_argument_list(patched, argv):
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        before = _prepare(folder)
        os.chdir(folder)
        out, err = io.StringIO(), io.StringIO()
        started = False
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = cli.main(argv)
        except _WorkStarted:
            started, code = True, None
        finally:
            os.chdir(old)
        after = {p.name for p in folder.iterdir()}
        stderr = err.getvalue()
        assert "Traceback" not in stderr, (argv, stderr)
        if started:  # every check passed; nothing may be written before the work
            assert after == before, (argv, after - before)
            return
        assert code in (0, 1, 2, 130), (argv, code, stderr)
        if code == 2:
            assert after == before, (argv, after - before)
            lines = stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("odyssey-sim: error: "), (argv, stderr)
