"""Golden-baseline regression check (``odyssey-sim check``, :mod:`odyssey_sim.studies.regression`).

* The committed ``odyssey_sim/studies/baselines/*.json`` (package data) cover the case
  matrix, their tolerances are exactly ``max(3 x recorded variation, floor)`` (not
  hand-tuned), and recomputing every case today stays within them (the regression test CI
  runs).
* The check can fail: a baseline copy moved beyond a tolerance, or with a flipped status
  (settled -> never settled), exits 1 and names the case and metric; a move inside the
  tolerance still passes.
* Bad input (missing/non-folder/unreadable baseline dir, malformed JSON, missing baseline,
  stray or unknown case, a spec that differs from the matrix, bad tolerances, --workers 0)
  exits 2 with one line on stderr and runs nothing.
* ``--update`` into a fresh folder writes baselines (atomically, no temp files left) that then
  pass.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from odyssey_sim.cli import app as cli
from odyssey_sim.closed_loop.metrics import METRIC_KEYS
from odyssey_sim.studies import regression
from odyssey_sim.studies.regression import (
    CASES,
    DEFAULT_BASELINE_DIR,
    FLOORS,
    TOLERANCE_FACTOR,
    compare,
    flatten_metrics,
    tolerances_from_variation,
)

CASE_NAMES = [c.name for c in CASES]


def run_check(*argv: str) -> tuple[int, str, str]:
    """``odyssey-sim check ARGV`` through the real CLI entry point: (status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(["check", *argv])
    return code, out.getvalue(), err.getvalue()


def _load(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _copy_baselines(tmp_path: Path) -> Path:
    dst = tmp_path / "baselines"
    shutil.copytree(DEFAULT_BASELINE_DIR, dst)
    return dst


def _assert_tolerances_follow_rule(data: dict) -> None:
    prov = data["provenance"]
    assert prov["factor"] == TOLERANCE_FACTOR
    assert set(prov["variants"]) == set(regression.VARIANTS)
    for metric, value in flatten_metrics(data["metrics"]).items():
        tol = data["tolerances"][metric]
        if (
            metric in regression.EXACT_METRICS
            or not isinstance(value, (int, float))
            or (isinstance(value, bool))
        ):
            assert tol == "exact", metric
            continue
        diffs = prov["variation"][metric]
        assert set(diffs) == set(regression.VARIANTS), metric
        measured = max(d for d in diffs.values() if d is not None)
        assert prov["max_variation"][metric] == measured
        assert tol == max(TOLERANCE_FACTOR * measured, prov["floors"][metric]), metric


# ---- the committed baselines -----------------------------------------------------------------
def test_case_matrix_covers_the_issue():
    spec = {(c.controller, dict(c.options).get("cycle"), c.scenario): c for c in CASES}
    assert ("direct-lqr", None, "default") in spec
    for controller in ("nonlinear-thruster", "split-zoh"):
        assert (controller, 1.0, "default") in spec
        assert (controller, 1.1, "default") in spec
    assert any(c.controller == "split-zoh" and dict(c.options).get("b") == 0.0 for c in CASES)
    assert any(c.scenario == "current" for c in CASES)
    noisy = [c for c in CASES if c.scenario == "noisy"]
    assert noisy and all(isinstance(c.seed, int) for c in noisy)
    assert len(set(CASE_NAMES)) == len(CASE_NAMES)


def test_committed_baselines_are_complete_and_follow_the_tolerance_rule():
    files = sorted(p.stem for p in DEFAULT_BASELINE_DIR.glob("*.json"))
    assert files == sorted(CASE_NAMES)
    for case in CASES:
        data = _load(DEFAULT_BASELINE_DIR / f"{case.name}.json")
        assert data["case"] == case.spec()
        assert list(data["metrics"]) == list(METRIC_KEYS)
        assert set(data["tolerances"]) == set(flatten_metrics(data["metrics"]))
        _assert_tolerances_follow_rule(data)
        prov = data["provenance"]
        assert prov["nominal"] == {"timestep_s": 0.002, "log_every": 1, "seed": case.seed}
        assert prov["versions"]["odyssey-sim"] and prov["versions"]["mujoco"]
        assert prov["date"][:2] == "20"
        if case.scenario == "noisy":
            assert prov["seed_spread"]["seed"] == case.seed + 1
            assert prov["seed_spread"]["used_in_tolerance"] is False


@pytest.fixture(scope="module")
def full_check() -> tuple[int, str, str]:
    return run_check("--verbose")


@pytest.mark.slow
def test_committed_baselines_pass(full_check):
    code, out, err = full_check
    assert code == 0, out + err
    assert "REGRESSION" not in out
    n_metrics = sum(
        len(flatten_metrics(_load(DEFAULT_BASELINE_DIR / f"{c.name}.json")["metrics"]))
        for c in CASES
    )
    assert f"all {n_metrics} metrics of {len(CASES)} cases within tolerance" in out


@pytest.mark.slow
def test_drift_table_lists_every_case_and_metric(full_check):
    _, out, _ = full_check
    header = out.splitlines()[0].split()
    assert header == ["case", "metric", "baseline", "now", "|diff|", "tolerance", "status"]
    rows = {tuple(line.split()[:2]) for line in out.splitlines()[2:-1]}
    for case in CASES:
        data = _load(DEFAULT_BASELINE_DIR / f"{case.name}.json")
        for metric in flatten_metrics(data["metrics"]):
            assert (case.name, metric) in rows


# ---- the check can fail -----------------------------------------------------------------------
def _regression_rows(out: str) -> list[tuple[str, str]]:
    return [tuple(line.split()[:2]) for line in out.splitlines()[2:-1] if " REGRESSION" in line]


@pytest.mark.slow
def test_metric_moved_beyond_tolerance_is_a_regression(tmp_path):
    base = _copy_baselines(tmp_path)
    file = base / "split-zoh-dt1.0.json"
    data = _load(file)
    tol_x = data["tolerances"]["settling_time_s.X"]
    tol_e = data["tolerances"]["thrust_effort_Ns"]
    data["metrics"]["settling_time_s"]["X"] += 2.0 * tol_x  # beyond
    data["metrics"]["thrust_effort_Ns"] -= 0.5 * tol_e  # within: must still pass
    file.write_text(json.dumps(data))
    code, out, _ = run_check("--baseline", str(base), "--case", "split-zoh-dt1.0", "--workers", "1")
    assert code == 1, out
    assert _regression_rows(out) == [("split-zoh-dt1.0", "settling_time_s.X")]
    assert "split-zoh-dt1.0:settling_time_s.X" in out.splitlines()[-1]
    # without --verbose only the drifting row is printed: header, rule, the row, the summary
    assert len(out.splitlines()) == 4, out


@pytest.mark.slow
def test_status_flip_is_a_regression_whatever_the_tolerance(tmp_path):
    base = _copy_baselines(tmp_path)
    file = base / "nonlinear-thruster-dt1.1.json"
    data = _load(file)
    assert data["metrics"]["settling_time_s"]["theta"] is None  # pitch never settles at 1.1 s
    data["metrics"]["settling_time_s"]["theta"] = 29.0  # pretend the baseline had settled
    data["tolerances"]["settling_time_s.theta"] = 1000.0  # a huge tolerance must not help
    data["metrics"]["diverged"] = True
    file.write_text(json.dumps(data))
    code, out, _ = run_check(
        "--baseline", str(base), "--case", "nonlinear-thruster-dt1.1", "--workers", "1"
    )
    assert code == 1, out
    assert sorted(_regression_rows(out)) == [
        ("nonlinear-thruster-dt1.1", "diverged"),
        ("nonlinear-thruster-dt1.1", "settling_time_s.theta"),
    ]


def test_compare_rules():
    base = {"a": 1.0, "b": None, "c": False, "d": {"X": 2}, "cycle_s": 1.0}
    tol = {"a": 0.1, "b": "exact", "c": "exact", "d.X": 1.0, "cycle_s": "exact"}
    ok = compare("k", base, tol, {"a": 1.05, "b": None, "c": False, "d": {"X": 3}, "cycle_s": 1.0})
    assert all(r.ok for r in ok)
    bad = compare(
        "k",
        base,
        tol,
        {"a": 1.2, "b": 0.0, "c": 0, "d": {"X": None}, "cycle_s": 1.0 + 1e-12, "e": 1},
    )
    by_metric = {r.metric: r for r in bad}
    assert not any(r.ok for r in bad)
    assert by_metric["e"].note == "not in baseline"
    assert by_metric["d.X"].note == "not a number"
    missing = compare("k", base, tol, {"a": 1.0, "b": None, "c": False, "d": {}, "cycle_s": 1.0})
    assert [(r.metric, r.note) for r in missing if not r.ok] == [("d.X", "missing now")]
    nan = compare("k", {"a": 1.0}, {"a": 0.1}, {"a": math.nan})
    assert not nan[0].ok


def test_tolerances_from_variation_rule():
    nominal = {"peak_thrust_N": 100.0, "settling_time_s": {"X": 5.0, "Z": None}, "diverged": False}
    variants = {
        "v1": {"peak_thrust_N": 101.0, "settling_time_s": {"X": 5.0, "Z": None}, "diverged": False},
        "v2": {"peak_thrust_N": 99.5, "settling_time_s": {"X": None, "Z": 3.0}, "diverged": False},
    }
    tol, ev = tolerances_from_variation(nominal, variants)
    assert tol["peak_thrust_N"] == pytest.approx(3.0)  # 3 x max(1.0, 0.5)
    assert tol["settling_time_s.X"] == FLOORS["settling_time_s"]  # no numeric variation: floor
    assert tol["settling_time_s.Z"] == "exact" and tol["diverged"] == "exact"
    flips = {(f["metric"], f["variant"]) for f in ev["status_flips"]}
    assert flips == {("settling_time_s.X", "v2"), ("settling_time_s.Z", "v2")}


# ---- bad input: exit 2, one line, nothing run ----------------------------------------------
def _edit(base: Path, name: str, fn) -> None:
    file = base / f"{name}.json"
    data = _load(file)
    fn(data)
    file.write_text(json.dumps(data))


BAD_BASELINES = {
    "malformed JSON": lambda b: (b / "direct-lqr.json").write_text('{"case": {'),
    "not an object": lambda b: (b / "direct-lqr.json").write_text("[1, 2]"),
    "missing baseline": lambda b: (b / "direct-lqr.json").unlink(),
    "stray case": lambda b: (b / "no-such-case.json").write_text("{}"),
    "spec differs": lambda b: _edit(b, "direct-lqr", lambda d: d["case"].update(seed=7)),
    "no tolerance": lambda b: _edit(b, "direct-lqr", lambda d: d["tolerances"].pop("overshoot.X")),
    "negative tol": lambda b: _edit(
        b, "direct-lqr", lambda d: d["tolerances"].update({"overshoot.X": -1.0})
    ),
    "numeric tol on a bool": lambda b: _edit(
        b, "direct-lqr", lambda d: d["tolerances"].update({"diverged": 1.0})
    ),
    "no metrics": lambda b: _edit(b, "direct-lqr", lambda d: d.pop("metrics")),
}


@pytest.mark.parametrize("label", list(BAD_BASELINES))
def test_bad_baseline_exits_2_with_one_line(tmp_path, label):
    base = _copy_baselines(tmp_path)
    BAD_BASELINES[label](base)
    code, out, err = run_check("--baseline", str(base))
    assert code == 2, (label, out, err)
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("odyssey-sim: error: "), err


@pytest.mark.parametrize(
    "argv",
    [
        ["--baseline", "/nonexistent/baselines"],
        ["--baseline", __file__],
        ["--case", "no-such-case"],
        ["--workers", "0"],
        ["--workers", "two"],
        ["--update", "--baseline", "/nonexistent/parent/baselines"],
        ["--update", "--baseline", __file__],
    ],
)
def test_bad_arguments_exit_2_with_one_line(argv):
    code, out, err = run_check(*argv)
    assert code == 2, (argv, out, err)
    assert out == ""
    assert len(err.strip().splitlines()) == 1, err


def test_help_and_light_import():
    code, out, _ = run_check("--help")
    assert code == 0 and "--update" in out and "--baseline" in out
    probe = "import sys, odyssey_sim.studies.regression; print('mujoco' in sys.modules)"
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert res.stdout.strip() == "False", res.stderr


# ---- --update ---------------------------------------------------------------------------------
@pytest.mark.slow
def test_update_writes_baselines_that_then_pass(tmp_path):
    target = tmp_path / "fresh"  # does not exist yet: --update creates it
    code, out, err = run_check("--update", "--baseline", str(target), "--case", "split-zoh-dt1.0")
    assert code == 0, out + err
    assert sorted(p.name for p in target.iterdir()) == ["split-zoh-dt1.0.json"]  # no temp files
    data = _load(target / "split-zoh-dt1.0.json")
    _assert_tolerances_follow_rule(data)
    committed = _load(DEFAULT_BASELINE_DIR / "split-zoh-dt1.0.json")
    assert data["case"] == committed["case"]
    assert compare("fresh", committed["metrics"], committed["tolerances"], data["metrics"])
    assert all(
        r.ok
        for r in compare("fresh", committed["metrics"], committed["tolerances"], data["metrics"])
    )
    code, out, err = run_check("--baseline", str(target), "--case", "split-zoh-dt1.0")
    assert code == 0, out + err
    n_metrics = len(flatten_metrics(_load(target / "split-zoh-dt1.0.json")["metrics"]))
    assert out.splitlines() == [f"all {n_metrics} metrics of 1 cases within tolerance ({target})"]
