"""Hardening: bad input (CLI and API), property-based input tests, divergence, SIGINT.

CLI contract (docs/design.md §11): bad input -> exactly one line on stderr, exit status 2, no
traceback, nothing written (not even the default ``odyssey-run.rrd``); divergence -> exit 1.

Cost: a ``python -m odyssey_sim.cli`` process spends ~2 s importing python-control, MuJoCo and
Rerun before it can reject anything, so ~45 subprocesses would take over a minute on 2 cores.
The bad-input matrix therefore runs through one *fork server*: a process that imports those
dependencies once (never ``odyssey_sim.cli.app`` itself), then per case forks, ``chdir``s into the
case's own empty folder, redirects fd 1/2 to files and runs ``odyssey_sim.cli.app`` exactly as
``python -m`` does (``runpy.run_module(..., run_name="__main__")``; an uncaught exception
prints its traceback and exits 1, as the interpreter would). ``test_fork_server_matches_real_cli``
checks, on a sample of cases, that real ``python -m odyssey_sim.cli`` processes give the same
exit status and stderr. The SIGINT test uses a real process.
"""

from __future__ import annotations

import json
import math
import os
import signal
import stat
import subprocess
import sys
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from odyssey_sim.errors import InputError

IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0

# ---- the fork server ------------------------------------------------------------------------
_FORK_SERVER = r"""
import json, os, runpy, sys, traceback
import odyssey_sim.registry, odyssey_sim.closed_loop.runner, odyssey_sim.studies.sweep
import odyssey_sim.closed_loop.metrics
try:
    import odyssey_sim.io.recording
except ImportError:
    pass
assert "odyssey_sim.cli.app" not in sys.modules
cases = json.load(sys.stdin)
concurrency = max(1, len(os.sched_getaffinity(0)))
running, results = {}, {}

def child(case):
    code = 1
    try:
        os.chdir(case["cwd"])
        for fd, name in ((1, "out"), (2, "err")):
            f = os.open(case[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            os.dup2(f, fd)
            os.close(f)
        sys.argv = ["odyssey_sim", *case["argv"]]
        try:
            runpy.run_module("odyssey_sim.cli", run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exc:
            if exc.code is None:
                code = 0
            elif isinstance(exc.code, int):
                code = exc.code
            else:
                print(exc.code, file=sys.stderr)
                code = 1
        except BaseException:
            traceback.print_exc()
            code = 1
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(code)

def reap():
    pid, status = os.wait()
    results[running.pop(pid)] = os.waitstatus_to_exitcode(status)

sys.stdout.flush()
sys.stderr.flush()
for i, case in enumerate(cases):
    while len(running) >= concurrency:
        reap()
    pid = os.fork()
    if pid == 0:
        child(case)
    running[pid] = i
while running:
    reap()
print(json.dumps([results[i] for i in range(len(cases))]))
"""

#: Files every case folder starts with (to aim paths at): a regular file, a folder, a FIFO and
#: a symlink to /dev/null.
FIXTURE_FILE, FIXTURE_DIR, FIXTURE_FIFO, FIXTURE_LINK_TO_NULL = "afile", "adir", "apipe", "anull"


def _snapshot(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def _prepare(folder: Path) -> set[str]:
    folder.mkdir()
    (folder / FIXTURE_FILE).write_text("not a folder\n")
    (folder / FIXTURE_DIR).mkdir()
    os.mkfifo(folder / FIXTURE_FIFO)
    (folder / FIXTURE_LINK_TO_NULL).symlink_to("/dev/null")
    return _snapshot(folder)


def run_cli_batch(cases: dict[str, list[str]], root: Path) -> dict[str, dict]:
    """Run each ``argv`` of ``cases`` as ``odyssey_sim.cli`` in its own folder under ``root``."""
    capture = root / "_capture"
    capture.mkdir()
    jobs, before = [], {}
    for i, (case_id, argv) in enumerate(cases.items()):
        cwd = root / f"case{i:02d}"
        before[case_id] = _prepare(cwd)
        jobs.append(
            {
                "argv": argv,
                "cwd": str(cwd),
                "out": str(capture / f"{i}.out"),
                "err": str(capture / f"{i}.err"),
            }
        )
    proc = subprocess.run(
        [sys.executable, "-c", _FORK_SERVER],
        input=json.dumps(jobs),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    codes = json.loads(proc.stdout.strip().splitlines()[-1])
    out = {}
    for (case_id, _), job, code in zip(cases.items(), jobs, codes, strict=True):
        cwd = Path(job["cwd"])
        out[case_id] = {
            "rc": code,
            "stdout": Path(job["out"]).read_text(),
            "stderr": Path(job["err"]).read_text(),
            "cwd": cwd,
            "new_files": sorted(_snapshot(cwd) - before[case_id]),
        }
    return out


def real_cli(argv: list[str], cwd: Path, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "odyssey_sim.cli", *argv],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        **kwargs,
    )


# ---- the bad-input matrix ----------------------------------------------------------------------
def _bug(reason: str, condition: bool = True):
    return pytest.mark.xfail(condition=condition, strict=True, reason=f"BUG: {reason}")


# Each: (id, argv, marks). Duplicates of tests/test_cli_run.py and tests/test_studies.py left out
# (--controller pid, --cycle 0/-1, --duration -2, --n 0, --scenario nowhere, missing-folder
# --metrics/--rrd, --metrics ., sweep 1:2:0 / nope / nowhere / --workers 0 / missing folder,
# figures into /no/such/dir). "Q" = a --no-rrd run unless the case is about --rrd.
BAD_INPUT = [
    # controller and its options
    ("controller-empty", ["run", "--controller", ""], ()),
    ("controller-case", ["run", "--controller", "Split-ZOH"], ()),
    ("cycle-nan", ["run", "--cycle", "nan"], ()),
    ("cycle-inf", ["run", "--cycle", "inf"], ()),
    ("cycle-minus-inf", ["run", "--cycle", "-inf"], ()),
    ("cycle-not-a-number", ["run", "--cycle", "one"], ()),
    ("cycle-shorter-than-step", ["run", "--cycle", "0.001"], ()),
    ("cycle-overflows-design", ["run", "--cycle", "1e300"], ()),
    ("n-negative", ["run", "--n", "-1"], ()),
    ("n-fraction", ["run", "--n", "1.5"], ()),
    ("a-zero", ["run", "--a", "0"], ()),
    ("a-nan", ["run", "--a", "nan"], ()),
    ("b-negative", ["run", "--b", "-1"], ()),
    ("sweep-amplitude-zero", ["run", "--sweep-amplitude", "0"], ()),
    ("sweep-amplitude-above-pi", ["run", "--sweep-amplitude", "3.2"], ()),
    ("design-choice", ["run", "--design", "eighth"], ()),
    ("phase-choice", ["run", "--phase", "middle"], ()),
    ("signum-choice", ["run", "--controller", "nonlinear-thruster", "--signum", "sign"], ()),
    ("width-zero", ["run", "--controller", "nonlinear-thruster", "--width", "0"], ()),
    ("option-not-for-controller", ["run", "--controller", "direct-lqr", "--n", "4"], ()),
    ("option-not-for-nonlinear", ["run", "--controller", "nonlinear-thruster", "--a", "1"], ()),
    # run length, seed, physics
    ("duration-zero", ["run", "--duration", "0"], ()),
    ("duration-nan", ["run", "--duration", "nan"], ()),
    ("duration-overflow", ["run", "--duration", "1e400"], ()),
    ("seed-negative", ["run", "--seed", "-1"], ()),
    ("seed-fraction", ["run", "--seed", "1.5"], ()),
    ("seed-word", ["run", "--seed", "zero"], ()),
    ("scenario-empty", ["run", "--scenario", ""], ()),
    ("timestep-zero", ["run", "--timestep", "0"], ()),
    ("timestep-negative", ["run", "--timestep", "-0.002"], ()),
    ("timestep-nan", ["run", "--timestep", "nan"], ()),
    ("timestep-inf", ["run", "--timestep", "inf"], ()),
    ("log-every-zero", ["run", "--log-every", "0"], ()),
    ("log-every-negative", ["run", "--log-every", "-5"], ()),
    # output paths
    ("rrd-is-folder", ["run", "--rrd", FIXTURE_DIR], ()),
    ("rrd-parent-is-file", ["run", "--rrd", f"{FIXTURE_FILE}/r.rrd"], ()),
    ("rrd-dot", ["run", "--rrd", "."], ()),
    ("rrd-unwritable-folder", ["run", "--rrd", "/proc/r.rrd"], ()),
    ("metrics-is-folder", ["run", "--metrics", FIXTURE_DIR], ()),
    ("metrics-parent-is-file", ["run", "--metrics", f"{FIXTURE_FILE}/m.json"], ()),
    ("metrics-unwritable-with-rrd", ["run", "--metrics", "/proc/m.json"], ()),
    ("metrics-empty", ["run", "--metrics", ""], ()),
    (
        "sweep-metrics-unwritable",
        ["sweep", "--cycle", "1.0", "--duration", "0.2", "--workers", "1", "--metrics", "/proc/m"],
        (),
    ),
    (
        "metrics-unwritable-no-rrd",
        ["run", "--metrics", "/proc/m.json", "--no-rrd", "--duration", "0.2"],
        (),
    ),
    # sweep and figures
    ("sweep-reversed-range", ["sweep", "--cycle", "2:1:0.1"], ()),
    ("sweep-nan-in-list", ["sweep", "--cycle", "1,,nan"], ()),
    ("sweep-two-part-range", ["sweep", "--cycle", "1:2"], ()),
    ("sweep-words", ["sweep", "--cycle", "fast"], ()),
    ("sweep-workers-negative", ["sweep", "--cycle", "1.0", "--workers", "-1"], ()),
    ("sweep-duration-zero", ["sweep", "--cycle", "1.0", "--duration", "0"], ()),
    ("sweep-metrics-folder", ["sweep", "--cycle", "1.0", "--metrics", FIXTURE_DIR], ()),
    ("figures-workers-zero", ["figures", "--workers", "0"], ()),
    # parser level
    ("no-subcommand", [], ()),
    ("unknown-subcommand", ["fly"], ()),
    ("unknown-option", ["run", "--speed", "3"], ()),
    ("missing-option-value", ["run", "--cycle"], ()),
    ("linearize-unknown-option", ["linearize", "--yaml"], ()),
    # found by this file (were strict xfails, now fixed): each reason says what broke
    # was: cli.py _cmd_run: `args.rrd or DEFAULT_RRD` turns --rrd '' into the default path: exit
    # 0 and odyssey-run.rrd written instead of exit 2
    ("rrd-empty-writes-default", ["run", "--rrd", "", "--duration", "0.2"], ()),
    # ---- found by trying the CLI as a new user (each was a bug before) ------------
    # outputs: devices, FIFOs and links to devices are refused, never replaced (were replaced
    # by a regular file when run as root)
    ("metrics-dev-null", ["run", "--metrics", "/dev/null", "--no-rrd"], ()),
    ("rrd-dev-full", ["run", "--rrd", "/dev/full"], ()),
    ("metrics-fifo", ["run", "--metrics", FIXTURE_FIFO, "--no-rrd"], ()),
    ("rrd-link-to-device", ["run", "--rrd", FIXTURE_LINK_TO_NULL], ()),
    ("figures-out-empty", ["figures", "--out", ""], ()),  # wrote into the current folder
    ("no-rrd-and-rrd", ["run", "--no-rrd", "--rrd", "x.rrd"], ()),  # was accepted silently
    # limits, checked before any work (robustness --samples 1e9 grew to 5.8 GB)
    ("samples-huge", ["robustness", "--samples", "1000000000"], ()),
    ("robustness-duration-overflow", ["robustness", "--samples", "1", "--duration", "1e308"], ()),
    ("robustness-study-too-big", ["robustness", "--samples", "10000", "--duration", "20000"], ()),
    ("robustness-controllers-repeat", ["robustness", "--controllers", "split-zoh,split-zoh"], ()),
    ("sweep-too-many-cycles", ["sweep", "--cycle", "0.001:1000:0.000001"], ()),
    ("sweep-cycle-above-limit", ["sweep", "--cycle", "200"], ()),
    ("sweep-cycle-longer-than-run", ["sweep", "--cycle", "20", "--duration", "10"], ()),
    ("sweep-study-too-big", ["sweep", "--cycle", "0.6:1.6:0.001", "--duration", "10000"], ()),
    ("sweep-workers-huge", ["sweep", "--cycle", "1.0", "--workers", "100000"], ()),
    ("duration-1e308", ["run", "--duration", "1e308"], ()),  # was an OverflowError traceback
    ("log-rows-too-many", ["run", "--duration", "10000"], ()),
    ("n-huge", ["run", "--n", "1000000000"], ()),  # designed for ever
    ("seed-huge", ["run", "--seed", "99999999999999999999"], ()),
    ("timestep-huge", ["run", "--timestep", "5"], ()),
    ("cycle-1000-in-30s", ["run", "--cycle", "1000"], ()),  # passed without a word
    ("cycle-longer-than-run", ["run", "--cycle", "50"], ()),
    ("cycle-update-shorter-than-step", ["run", "--cycle", "0.004", "--n", "4"], ()),
    # found by tests/test_cli_properties.py: numpy LinAlgError traceback from the design
    ("a-overflows-design", ["run", "--a", "1e308"], ()),
    # was: cli.py _cmd_run: --metrics and --rrd may name the same file; the recording silently
    # replaces the metrics JSON (exit 0)
    (
        "metrics-same-path-as-rrd",
        ["run", "--metrics", "out", "--rrd", "out", "--duration", "0.2"],
        (),
    ),
    # was: cli.py _cmd_sweep has no --seed check (run has one) and run_closed_loop only
    # validates the seed when the scenario has noise: exit 0
    (
        "sweep-seed-negative",
        ["sweep", "--cycle", "1.0", "--duration", "0.2", "--workers", "1", "--seed", "-1"],
        (),
    ),
    # was: studies.make_figures checks out.parent.exists(), not is_dir(): out.mkdir raises
    # NotADirectoryError (traceback, exit 1)
    ("figures-parent-is-file", ["figures", "--out", f"{FIXTURE_FILE}/figs"], ()),
    # was: studies.make_figures: out.mkdir(exist_ok=True) on a file -> FileExistsError
    ("figures-out-is-file", ["figures", "--out", FIXTURE_FILE], ()),
    # was: a RuntimeWarning (design.py _symmetric overflow) is printed before the error: 3 lines
    # on stderr, not 1
    ("b-overflows-warning", ["run", "--b", "1e308"], ()),
    # was: scipy RuntimeWarning lines precede the DLQR error: stderr is not one line
    ("cycle-tiny-warning", ["run", "--cycle", "1e-300", "--n", "1"], ()),
    # was: runner.run_closed_loop preallocates round(duration/timestep) rows: MemoryError
    # traceback instead of a clear 'too many steps' error
    ("timestep-tiny-memory", ["run", "--timestep", "1e-15", "--duration", "1"], ()),
]

CASE_IDS = [case_id for case_id, _, _ in BAD_INPUT]
assert len(set(CASE_IDS)) == len(CASE_IDS)


def _argv(case_id: str, argv: list[str]) -> list[str]:
    """Keep failed runs cheap: short runs; no recording unless the case is about --rrd."""
    argv = list(argv)
    if argv[:1] == ["run"]:
        if "--duration" not in argv:
            argv += ["--duration", "0.2"]
        if "--rrd" not in argv and "--no-rrd" not in argv and not case_id.startswith("metrics"):
            argv.append("--no-rrd")
    return argv


DIVERGING_RUN = [
    "run",
    "--controller",
    "direct-lqr",
    "--timestep",
    "0.05",
    "--duration",
    "5",
    "--no-rrd",
    "--metrics",
    "m.json",
]


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    cases = {case_id: _argv(case_id, argv) for case_id, argv, _ in BAD_INPUT}
    cases["_diverging"] = DIVERGING_RUN
    return run_cli_batch(cases, tmp_path_factory.mktemp("cli"))


def test_at_least_30_distinct_bad_inputs():
    passing = [c for c, _, marks in BAD_INPUT if not marks]
    assert len(passing) >= 30 and len({tuple(a) for _, a, _ in BAD_INPUT}) == len(BAD_INPUT)


@pytest.mark.parametrize(
    "case_id", [pytest.param(c, marks=marks, id=c) for c, _, marks in BAD_INPUT]
)
def test_cli_bad_input(cli_results, case_id):
    r = cli_results[case_id]
    assert "Traceback" not in r["stderr"], r["stderr"]
    lines = r["stderr"].splitlines()
    assert len(lines) == 1, r["stderr"]
    assert lines[0].startswith("odyssey-sim: error: ") and len(lines[0]) > 25
    assert r["rc"] == 2, r
    assert r["new_files"] == [], r["new_files"]
    assert not (r["cwd"] / "odyssey-run.rrd").exists()
    assert stat.S_ISFIFO(os.lstat(r["cwd"] / FIXTURE_FIFO).st_mode)
    assert os.readlink(r["cwd"] / FIXTURE_LINK_TO_NULL) == "/dev/null"
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode) and stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_cli_divergence_exit_1_strict_json(cli_results):
    r = cli_results["_diverging"]
    assert r["rc"] == 1, r
    assert "Traceback" not in r["stderr"]
    assert "odyssey-sim: the closed loop diverged" in r["stderr"]

    def no_constants(name):
        raise AssertionError(f"non-standard JSON constant {name} in metrics")

    metrics = json.loads((r["cwd"] / "m.json").read_text(), parse_constant=no_constants)
    assert metrics["diverged"] is True
    assert all(v is None for v in metrics["settling_time_s"].values())
    assert "m.json" in r["new_files"]
    assert not [f for f in r["new_files"] if f.endswith((".tmp", ".probe"))], r["new_files"]


def test_cli_divergence_writes_only_the_metrics(cli_results):
    """Was a bug: MuJoCo's default warning handler appended to MUJOCO_LOG.TXT in the working
    folder; sim.py now routes MuJoCo warnings to logging (divergence is still raised)."""
    assert cli_results["_diverging"]["new_files"] == ["m.json"]


@pytest.mark.slow
def test_fork_server_matches_real_cli(cli_results, tmp_path):
    """Real ``python -m odyssey_sim.cli`` processes agree with the fork server."""
    sample = ["cycle-nan", "rrd-is-folder", "seed-fraction", "sweep-reversed-range"]
    argvs = {c: _argv(c, a) for c, a, _ in BAD_INPUT if c in sample}
    dirs = {c: tmp_path / c for c in argvs}
    for d in dirs.values():
        _prepare(d)
    with ThreadPoolExecutor(len(argvs)) as pool:
        futures = {c: pool.submit(real_cli, argvs[c], dirs[c]) for c in argvs}
        real = {c: f.result() for c, f in futures.items()}
    for case_id, proc in real.items():
        forked = cli_results[case_id]
        assert (proc.returncode, proc.stderr) == (forked["rc"], forked["stderr"]), case_id


# ---- API: the same classes of bad input raise InputError / ValueError naming the argument -------
def _split_zoh_args():
    return np.array([[0.0, 1.0], [-1.0, -0.1]]), [np.array([[0.0], [1.0]])], [1.0]


def _api_cases():
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.closed_loop.scenarios import Scenario
    from odyssey_sim.linear.design import dlqr
    from odyssey_sim.linear.discretize import split_zoh
    from odyssey_sim.linear.robustness import stability_radius
    from odyssey_sim.plant.simulator import Simulator
    from odyssey_sim.registry import make_controller
    from odyssey_sim.vehicles.params import VehicleParams

    A, Bs, w = _split_zoh_args()

    def run(**kw):
        return run_closed_loop(make_controller("direct-lqr"), kw.pop("scenario", "default"), **kw)

    return {
        "make_controller-name": (lambda: make_controller("pid"), "pid"),
        "make_controller-cycle-nan": (
            lambda: make_controller("split-zoh", cycle=math.nan),
            "cycle",
        ),
        "make_controller-cycle-neg": (lambda: make_controller("split-zoh", cycle=-1.0), "cycle"),
        "make_controller-n-zero": (lambda: make_controller("split-zoh", n=0), "n"),
        "make_controller-n-fraction": (lambda: make_controller("split-zoh", n=1.5), "n"),
        "make_controller-n-bool": (lambda: make_controller("split-zoh", n=True), "n"),
        "make_controller-a-zero": (lambda: make_controller("split-zoh", a=0.0), "a"),
        "make_controller-b-neg": (lambda: make_controller("split-zoh", b=-1.0), "b"),
        "make_controller-sweep-big": (
            lambda: make_controller("split-zoh", sweep_amplitude=4.0),
            "sweep_amplitude",
        ),
        "make_controller-design": (lambda: make_controller("split-zoh", design="x"), "design"),
        "make_controller-phase": (lambda: make_controller("split-zoh", phase="x"), "phase"),
        "make_controller-Q-indefinite": (lambda: make_controller("split-zoh", Q=-1.0), "Q"),
        "make_controller-R-shape": (lambda: make_controller("direct-lqr", R=[1, 2, 3]), "R"),
        "make_controller-unknown-option": (
            lambda: make_controller("direct-lqr", n=4),
            "n is not an option",
        ),
        "run-duration-neg": (lambda: run(duration=-1.0), "duration"),
        "run-duration-nan": (lambda: run(duration=math.nan), "duration"),
        "run-timestep-zero": (lambda: run(timestep=0.0), "timestep"),
        "run-log-every-zero": (lambda: run(log_every=0), "log_every"),
        "run-log-every-float": (lambda: run(log_every=2.0), "log_every"),
        "run-scenario-name": (lambda: run(scenario="nowhere"), "nowhere"),
        "run-seed-neg-noisy": (lambda: run(scenario="noisy", seed=-1), "seed"),
        "split_zoh-nonsquare": (lambda: split_zoh(np.zeros((2, 3)), Bs, w), "A"),
        "split_zoh-nan-A": (lambda: split_zoh(A * math.nan, Bs, w), "A"),
        "split_zoh-B-rows": (lambda: split_zoh(A, [np.ones((3, 1))], w), "Bs[0]"),
        "split_zoh-no-B": (lambda: split_zoh(A, [], w), "Bs"),
        "split_zoh-width-neg": (lambda: split_zoh(A, Bs, [-1.0]), "widths"),
        "split_zoh-width-count": (lambda: split_zoh(A, Bs, [0.5, 0.5]), "widths"),
        "split_zoh-width-sum": (lambda: split_zoh(A, Bs, w, dt=2.0), "widths"),
        "dlqr-nan": (lambda: dlqr(A * math.nan, Bs[0], np.eye(2), 1.0), "Phi"),
        "dlqr-R-neg": (lambda: dlqr(0.5 * np.eye(2), Bs[0], np.eye(2), -1.0), "R"),
        "dlqr-Q-shape": (lambda: dlqr(0.5 * np.eye(2), Bs[0], np.eye(3), 1.0), "Q"),
        "dlqr-unstabilisable": (lambda: dlqr(2 * np.eye(2), 0 * Bs[0], np.eye(2), 1.0), "DLQR"),
        "stability_radius-nan": (lambda: stability_radius([[math.nan]]), "G"),
        "stability_radius-nonsquare": (lambda: stability_radius(np.zeros((2, 3))), "G"),
        "stability_radius-empty": (lambda: stability_radius(np.zeros((0, 0))), "G"),
        "stability_radius-text": (lambda: stability_radius("abc"), "G"),
        "params-mass-neg": (lambda: VehicleParams(mass=-1.0), "mass"),
        "params-mass-nan": (lambda: VehicleParams(mass=math.nan), "mass"),
        "params-mass-text": (lambda: VehicleParams(mass="heavy"), "mass"),
        "params-damping-sign": (lambda: VehicleParams(x_u=4.3), "x_u"),
        "params-lag-neg": (lambda: VehicleParams(thrust_time_constant=-1.0), "thrust_time"),
        "params-added-mass": (lambda: VehicleParams(x_udot=1e4), "x_udot"),
        "simulator-timestep-neg": (lambda: Simulator(timestep=-1.0), "timestep"),
        "simulator-current-nan": (lambda: Simulator(current=(math.nan, 0.0)), "current"),
        "simulator-current-len": (lambda: Simulator(current=(1, 2, 3, 4)), "current"),
        "simulator-mjcf-missing": (lambda: Simulator(mjcf_path="/no/such.xml"), "MJCF"),
        "scenario-state-len": (lambda: Scenario("s", "", (0.0,) * 5), "initial_state"),
        "scenario-noise-neg": (
            lambda: Scenario("s", "", (0.0,) * 6, noise_std=(-1.0,) + (0.0,) * 5),
            "noise_std",
        ),
    }


API_CASES = list(_api_cases())


@pytest.mark.parametrize("case_id", API_CASES)
def test_api_bad_input(case_id):
    fn, needle = _api_cases()[case_id]
    with pytest.raises(ValueError) as info:
        fn()
    assert needle in str(info.value), str(info.value)
    assert "\n" not in str(info.value).strip()


def _api_bugs():
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.linear.discretize import split_zoh
    from odyssey_sim.plant.simulator import Simulator
    from odyssey_sim.registry import make_controller
    from odyssey_sim.studies.sweep import parse_cycle_range
    from odyssey_sim.vehicles.params import VehicleParams

    A, Bs, w = _split_zoh_args()

    def run(**kw):
        return run_closed_loop(make_controller("direct-lqr"), "default", duration=0.01, **kw)

    return {
        "make_controller-params-text": (
            lambda: make_controller("split-zoh", params="odyssey"),
            "params",
            "controllers take params unchecked: AttributeError "
            "'str' object has no attribute 'max_vectored_thrust'",
        ),
        "run-params-text": (
            lambda: run(params="odyssey"),
            "params",
            "run_closed_loop/Simulator take params unchecked: AttributeError (assembly_mass)",
        ),
        "run-seed-neg": (
            lambda: run(seed=-1),
            "seed",
            "run_closed_loop validates seed only if the scenario has noise (docstring promises "
            "InputError): seed=-1 accepted",
        ),
        "run-seed-fraction": (
            lambda: run(seed=1.5),
            "seed",
            "run_closed_loop accepts seed=1.5 (and stores int(1.5) = 1 in the metadata)",
        ),
        "run-seed-text": (
            lambda: run(seed="a"),
            "seed",
            "run_closed_loop(seed='a') raises int()'s ValueError, which does not name 'seed'",
        ),
        "run-timestep-text": (
            lambda: run(timestep="fast"),
            "timestep",
            "sim.load_model: np.isfinite('fast') raises TypeError, not InputError",
        ),
        "simulator-timestep-none": (
            lambda: Simulator(timestep=None),
            "timestep",
            "sim.load_model: np.isfinite(None) raises TypeError, not InputError",
        ),
        "simulator-current-scalar": (
            lambda: Simulator(current=0.1),
            "current",
            "sim._current3 iterates a scalar current: TypeError",
        ),
        "simulator-current-text": (
            lambda: Simulator(current="ab"),
            "current",
            "sim._current3: float('a') ValueError does not name 'current'",
        ),
        "simulator-step-fraction": (
            lambda: Simulator().step(1.5),
            "nsteps",
            "Simulator.step(1.5): range() TypeError (and step(-1) silently does nothing)",
        ),
        "params-replace-unknown": (
            lambda: VehicleParams().replace(bouyancy=1.0),
            "bouyancy",
            "VehicleParams.replace with an unknown field raises TypeError, not ValueError",
        ),
        "split_zoh-Bs-none": (
            lambda: split_zoh(A, None, w),
            "Bs",
            "discretize.split_zoh(A, None, w): list(None) TypeError",
        ),
        "split_zoh-complex-A": (
            lambda: split_zoh(1j * A, Bs, w),
            "A",
            "discretize._finite_matrix casts complex to float (ComplexWarning), dropping the "
            "imaginary part silently",
        ),
        "split_zoh-overflow": (
            lambda: split_zoh(1e3 * np.eye(2), [np.ones((2, 1))], [1.0]),
            "A",
            "discretize.split_zoh returns inf/NaN Phi and Gamma when e^(A dt) overflows "
            "(contract: finite matrices or InputError)",
        ),
        "parse_cycle_range-none": (
            lambda: parse_cycle_range(None),
            "cycle",
            "studies.parse_cycle_range(None): `':' in None` TypeError",
        ),
        "parse_cycle_range-overflow": (
            lambda: parse_cycle_range("1:1e308:1e-308"),
            "cycle",
            "studies.parse_cycle_range: (stop-start)/step = inf -> math.floor OverflowError "
            "(only ValueError is caught)",
        ),
    }


@pytest.mark.parametrize(
    "case_id",
    [pytest.param(c, id=c) for c in _api_bugs()],
)
def test_api_bad_input_bugs(case_id):
    """Cases that were bugs when this file was written (see each reason), fixed since."""
    fn, needle, _ = _api_bugs()[case_id]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # e.g. a ComplexWarning is not a clear error
        try:
            fn()
        except ValueError as exc:
            assert needle in str(exc), str(exc)
            return
    pytest.fail("bad input accepted (or gave a non-finite result)")


def test_parse_cycle_range_huge_count_is_refused():
    """A range of ~1e9 cycle times must be refused at once. Run in a child process with a
    2 GB address-space limit and a 5 s timeout so the bug cannot hurt the machine."""
    code = (
        "import resource, sys\n"
        "resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))\n"
        "from odyssey_sim.studies.sweep import parse_cycle_range\n"
        "from odyssey_sim.errors import InputError\n"
        "try:\n"
        "    parse_cycle_range('0.001:1000:0.000001')\n"
        "except InputError:\n"
        "    sys.exit(0)\n"
        "sys.exit(4)\n"
    )
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=5, env=env
        )
    except subprocess.TimeoutExpired:
        pytest.fail("parse_cycle_range kept building the list for 5 s")
    assert proc.returncode == 0, proc.stderr[-500:]


# ---- property-based -------------------------------------------------------------------------
_finite = st.floats(-5.0, 5.0, allow_nan=False)
_entry = st.one_of(_finite, _finite, _finite, st.sampled_from([math.nan, math.inf, -math.inf]))


@st.composite
def _split_zoh_inputs(draw):
    p = draw(st.integers(1, 4))
    n = draw(st.integers(0, 3))
    dense = draw(st.booleans())  # mostly finite, sometimes poisoned
    elem = _finite if dense else _entry
    A = np.array(draw(st.lists(st.lists(elem, min_size=p, max_size=p), min_size=p, max_size=p)))
    rows = p if draw(st.integers(0, 5)) else draw(st.integers(1, 5))
    Bs = []
    for _ in range(n):
        m = draw(st.integers(0, 2))
        Bs.append(
            np.array(
                draw(st.lists(st.lists(elem, min_size=m, max_size=m), min_size=rows, max_size=rows))
            ).reshape(rows, m)
        )
    widths = draw(
        st.lists(
            st.one_of(st.floats(1e-3, 2.0), st.floats(-1.0, 0.0), st.sampled_from([math.nan])),
            min_size=max(0, n - 1),
            max_size=n + 1,
        )
    )
    return A, Bs, widths


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_split_zoh_inputs())
def test_split_zoh_finite_or_input_error(args):
    from odyssey_sim.linear.discretize import split_zoh

    A, Bs, widths = args
    try:
        Phi, Gamma = split_zoh(A, Bs, widths)
    except ValueError:
        return
    p = A.shape[0]
    assert Phi.shape == (p, p) and Gamma.shape == (p, sum(B.shape[1] for B in Bs))
    assert np.all(np.isfinite(Phi)) and np.all(np.isfinite(Gamma))
    # the contract's Phi = expm(A Δt)
    from scipy.linalg import expm

    np.testing.assert_allclose(Phi, expm(A * sum(widths)), rtol=1e-8, atol=1e-10)


_option_value = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(0.3, 3.0),
    st.integers(-3, 8),
    st.booleans(),
    st.none(),
    st.text(max_size=6),
    st.sampled_from(["exact", "quarter", "centered", "start", "clip", "tanh", "printed"]),
    st.lists(st.floats(-1.0, 1.0), max_size=7),
)
_OPTIONS = {
    "direct-lqr": ["Q", "R", "force_limit"],
    "nonlinear-thruster": ["cycle", "width", "signum", "Q", "R", "force_limit", "min_force"],
    "split-zoh": ["cycle", "n", "Q", "a", "b", "design", "phase", "penalty_form", "force_limit"],
}


@st.composite
def _controller_request(draw):
    name = draw(st.sampled_from(sorted(_OPTIONS)))
    keys = draw(st.lists(st.sampled_from(_OPTIONS[name]), max_size=3, unique=True))
    return name, {k: draw(_option_value) for k in keys}


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_controller_request())
def test_make_controller_builds_or_input_error(request_):
    from odyssey_sim.interfaces import Controller
    from odyssey_sim.registry import make_controller

    name, options = request_
    try:
        ctrl = make_controller(name, **options)
    except ValueError as exc:
        assert str(exc)
        return
    assert isinstance(ctrl, Controller) and ctrl.name == name
    assert ctrl.update_period is None or ctrl.update_period > 0
    json.dumps(ctrl.describe(), allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(
    st.one_of(
        st.text(alphabet=st.characters(blacklist_characters="eE"), max_size=10),
        st.text(alphabet="0123456789.:,-+ naif", max_size=10),
        st.builds(
            lambda a, b, c: f"{a}:{b}:{c}",
            st.floats(-100, 100) | st.sampled_from([math.nan, math.inf]),
            st.floats(-100, 100) | st.sampled_from([math.nan, -math.inf]),
            st.floats(1e-2, 100) | st.floats(-1, 0) | st.sampled_from([math.nan, math.inf]),
        ),
    )
)
def test_parse_cycle_range_positive_floats_or_input_error(text):
    from odyssey_sim.studies.sweep import parse_cycle_range

    try:
        values = parse_cycle_range(text)
    except InputError as exc:
        assert "\n" not in str(exc)
        return
    assert values and all(isinstance(v, float) and math.isfinite(v) and v > 0 for v in values)
    if text.count(":") == 2:
        assert values == sorted(values)


_vec = st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=7)


@settings(max_examples=50, deadline=None)
@given(
    name=st.one_of(st.text(max_size=5), st.none(), st.integers()),
    state=st.one_of(_vec, st.floats(), st.text(max_size=3)),
    alpha=st.one_of(st.floats(), st.booleans(), st.text(max_size=2)),
    current=_vec,
    noise=st.one_of(_vec, st.lists(st.floats(-1, 1), min_size=6, max_size=6)),
    duration=st.one_of(st.floats(), st.integers(-2, 5)),
)
def test_scenario_valid_or_input_error(name, state, alpha, current, noise, duration):
    from odyssey_sim.closed_loop.scenarios import Scenario

    try:
        sc = Scenario(name, "d", state, alpha, current, noise, duration)
    except InputError as exc:
        assert "scenario field" in str(exc)
        return
    assert len(sc.x0) == 6 and np.all(np.isfinite(sc.x0))
    assert sc.duration_s > 0 and math.isfinite(sc.duration_s)
    assert all(s >= 0 for s in sc.noise_std) and np.all(np.isfinite(sc.current_vector))
    json.dumps(sc.describe(), allow_nan=False)


# ---- divergence: always reported, never a silent NaN --------------------------------------------
def _strict_json(metrics) -> dict:
    return json.loads(json.dumps(metrics, allow_nan=False))


@pytest.mark.parametrize("name", ["direct-lqr", "nonlinear-thruster", "split-zoh"])
def test_huge_timestep_diverges_and_is_reported(name):
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller

    r = run_closed_loop(make_controller(name), "default", timestep=0.05, duration=5.0)
    assert r.diverged and r.metrics["diverged"] is True
    m = _strict_json(r.metrics)
    assert all(v is None for v in m["settling_time_s"].values())
    assert np.all(np.isfinite(r.trajectory.state))  # cut at the last good row
    assert r.trajectory.t[-1] < 5.0


def test_absurd_but_valid_params_diverge_and_are_reported():
    """A valid parameter set (servo gain 1e6 N m s, so its explicit-Euler step is unstable)."""
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.registry import make_controller
    from odyssey_sim.vehicles.params import VehicleParams

    r = run_closed_loop(
        make_controller("split-zoh"), "default", params=VehicleParams(servo_kv=1e6), duration=5.0
    )
    assert r.diverged
    _strict_json(r.metrics)


class _NaNAfter:
    """Controller factory: returns a NaN thrust from call ``k`` on."""

    @staticmethod
    def make(k: int):
        from odyssey_plant import odyssey_command

        from odyssey_sim.interfaces import Controller

        class NaNController(Controller):
            name = "nan-after"

            def __init__(self):
                super().__init__()
                self.update_period = 0.1
                self.calls = 0

            def reset(self, measurement):
                self.calls = 0

            def update(self, measurement):
                self.calls += 1
                thrust = math.nan if self.calls > k else 10.0
                return odyssey_command(vectored_thrust=thrust, assembly_rate=1.0)

        return NaNController()


@pytest.mark.parametrize("k", [0, 3])
def test_nan_command_is_the_controllers_error_not_nan_metrics(k):
    """A non-finite command is the controller's failure (UserCodeError naming the call and
    the time, CLI exit 3), not a plant divergence and never NaN metrics."""
    from odyssey_sim.closed_loop.runner import run_closed_loop
    from odyssey_sim.errors import UserCodeError

    with pytest.raises(UserCodeError, match=r"'nan-after'.*update returned a non-finite") as e:
        run_closed_loop(_NaNAfter.make(k), "default", duration=2.0)
    assert e.value.time == pytest.approx(0.1 * k)


# ---- interrupted runs leave nothing behind ------------------------------------------------------
def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.slow
def test_sigint_leaves_no_partial_output(tmp_path):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "odyssey_sim.cli",
            "run",
            "--duration",
            "600",
            "--rrd",
            "out.rrd",
            "--metrics",
            "m.json",
        ],
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # wait until the imports are done and the loop is running (~2 s of CPU), at most 15 s
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and proc.poll() is None:
        if _cpu_seconds(proc.pid) > 2.5:
            break
        time.sleep(0.1)
    time.sleep(0.5)
    assert proc.poll() is None, "the 600 s run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("the run did not stop on SIGINT")
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.strip().splitlines() == ["odyssey-sim: interrupted"]
    assert list(tmp_path.iterdir()) == []  # no out.rrd, m.json, *.tmp or .probe files
