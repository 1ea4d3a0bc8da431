"""Tests for the Monte Carlo study: the sampler (studies.uncertainty), nominal reproduction, the
Martin-Hewer guarantee as implemented and the design-time prediction (studies.margin_prediction),
a tiny end-to-end study (studies.montecarlo), its report (io.tables) and its CLI."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math

import numpy as np
import pytest

from odyssey_sim.closed_loop.metrics import acceptable
from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.errors import InputError
from odyssey_sim.io.tables import format_summary
from odyssey_sim.linear.robustness import stability_radius
from odyssey_sim.registry import make_controller
from odyssey_sim.studies import margin_prediction as mp
from odyssey_sim.studies import montecarlo as mc
from odyssey_sim.studies import uncertainty as un
from odyssey_sim.vehicles.params import DEFAULT_PARAMS

TINY = dict(controllers=["direct-lqr", "split-zoh"], n_samples=3, seed=7, duration=6.0)


# ---- sampler ----------------------------------------------------------------------------------
def test_sampler_reproducible_and_within_ranges():
    unc = un.UncertaintyModel()
    a, b = unc.sample(25, seed=3), unc.sample(25, seed=3)
    assert a == b
    assert a != unc.sample(25, seed=4)
    for s in a:
        assert s.rejected == 0  # default ranges cannot give an invalid combination
        for name, f in s.factors:
            lo, hi = unc.factor_range(name)
            assert lo <= f <= hi
        assert 0.8 <= s.thrust_gain <= 1.2
        assert 0.03 <= s.thrust_time_constant <= 0.15
        p = s.params()
        assert p.z_qdot == DEFAULT_PARAMS.z_qdot * s.factor("added_mass_cross")
        assert p.m_wdot == DEFAULT_PARAMS.m_wdot * s.factor("added_mass_cross")  # symmetric M_A
        assert p.bg == DEFAULT_PARAMS.bg * s.factor("bg")
    assert unc.factor_range("x_udot") == (0.75, 1.25)
    assert unc.factor_range("m_qq") == (0.6, 1.4)
    assert unc.factor_range("bg") == (0.8, 1.2)


@pytest.mark.slow
def test_time_constant_is_log_uniform():
    samples = un.UncertaintyModel().sample(2000, seed=0)
    logs = np.log([s.thrust_time_constant for s in samples])
    # log-uniform: log tau uniform on [ln 0.03, ln 0.15]; median at the geometric mean 0.067 s
    # (a uniform tau would put it at 0.09 s)
    assert np.median(np.exp(logs)) == pytest.approx(math.sqrt(0.03 * 0.15), rel=0.05)
    hist, _ = np.histogram(logs, bins=4, range=(math.log(0.03), math.log(0.15)))
    assert hist.min() > 400  # ~500 per bin


def test_invalid_draws_are_redrawn_and_counted():
    wide = un.UncertaintyModel(damping_rel=1.5)  # damping factors can go negative
    samples = wide.sample(10, seed=1)
    assert sum(s.rejected for s in samples) > 0
    for s in samples:
        s.params()  # valid
        assert all(s.factor(n) > 0 for n in ("x_u", "z_w", "m_q", "x_uu", "z_ww", "m_qq"))
    assert samples == wide.sample(10, seed=1)
    with pytest.raises(InputError, match="too wide"):
        un.UncertaintyModel(damping_rel=50.0, max_attempts=1).sample(5, seed=0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"added_mass_rel": -0.1},
        {"damping_rel": math.nan},
        {"thrust_gain_range": (1.2, 0.8)},
        {"thrust_time_constant_range": (0.0, 0.1)},
        {"max_attempts": 0},
    ],
)
def test_bad_uncertainty_model(kwargs):
    with pytest.raises(InputError):
        un.UncertaintyModel(**kwargs)


def test_bad_sample_arguments():
    with pytest.raises(InputError):
        un.UncertaintyModel().sample(0, seed=0)
    with pytest.raises(InputError):
        un.UncertaintyModel().sample(3, seed=-1)


# ---- nominal reproduction ---------------------------------------------------------------------
def _job(name, sample, duration=6.0):
    return mc.MonteCarloJob(
        name, sample.index, tuple(sample.changes().items()), "default", duration, 0
    )


@pytest.mark.parametrize("name", ["split-zoh", "direct-lqr"])
def test_nominal_sample_reproduces_nominal_run(name):
    nominal = un.nominal_sample()
    assert nominal.params() == DEFAULT_PARAMS
    expected = run_closed_loop(make_controller(name), "default", duration=6.0).metrics
    assert mc.run_job(_job(name, nominal)) == expected


def test_thrust_gain_and_lag_act_on_every_controller():
    """Thrust gain and force lag apply to all actuators, the ideal body-force pair of the
    direct LQR included (mjcf_builder): a sample that changes only those two changes every run."""
    nominal = un.nominal_sample()
    only = un.ParameterSample(0, nominal.factors, 0.8, 0.15)
    for name in ("direct-lqr", "split-zoh"):
        assert mc.run_job(_job(name, only)) != mc.run_job(_job(name, nominal)), name


# ---- the stability-radius guarantee as implemented ------------------------------------------
@functools.lru_cache(maxsize=1)
def _split_zoh_loops():
    ctrl = make_controller("split-zoh")
    G = ctrl.augmented.Phi - ctrl.augmented.Gamma @ ctrl.K
    return G, mp.scaled(G, mp.DEFAULT_SCALE)


def _random_stable(seed, p=5):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(p, p))
    return 0.9 * M / max(abs(np.linalg.eigvals(M)))


def _loop(which: str) -> np.ndarray:
    """The closed loops the radius tests run on: split-ZOH raw / scaled, two random ones."""
    if which in ("raw", "scaled"):
        return _split_zoh_loops()[0 if which == "raw" else 1].copy()
    return _random_stable(int(which[-1]))


@pytest.mark.parametrize("which", ["raw", "scaled", "random0", "random1"])
def test_perturbations_inside_radius_keep_stability(which):
    G = _loop(which)
    r = stability_radius(G)
    assert r > 0
    rng = np.random.default_rng(11)
    p = G.shape[0]
    for k in range(300):
        D = rng.normal(size=(p, p))
        if k % 2:
            D = D + 1j * rng.normal(size=(p, p))
        D *= 0.999 * r / np.linalg.norm(D, 2)
        assert max(abs(np.linalg.eigvals(G + D))) < 1.0
    # the worst perturbation at that size is the constructed rank-one one
    dG, _ = mp.destabilizing_perturbation(G)
    assert max(abs(np.linalg.eigvals(G + 0.999 * dG))) < 1.0


@pytest.mark.parametrize("which", ["raw", "scaled", "random0", "random1"])
def test_constructed_perturbation_of_norm_r_destabilizes(which):
    G = _loop(which)
    r = stability_radius(G)
    dG, theta = mp.destabilizing_perturbation(G)
    assert np.linalg.norm(dG, 2) == pytest.approx(r, rel=1e-6)
    z = np.exp(1j * theta)
    # (zI - G - ΔG) is singular: z on the unit circle is an eigenvalue of G + ΔG
    assert np.linalg.svd(z * np.eye(G.shape[0]) - G - dG, compute_uv=False)[-1] < 1e-10 * max(
        1.0, np.linalg.norm(G, 2)
    )
    eig = np.linalg.eigvals(G + dG)
    i = int(np.argmin(abs(eig - np.exp(1j * theta))))
    assert abs(eig[i] - np.exp(1j * theta)) < 1e-6  # e^{jθ*} is an eigenvalue: on the circle
    assert max(abs(eig)) >= 1.0 - 1e-6


def test_split_zoh_radii_raw_is_tiny_scaled_is_not():
    G, Gs = _split_zoh_loops()
    r, rs = stability_radius(G), stability_radius(Gs)
    assert 1e-4 < r < 1e-3  # mixed units (the N delay state) make the raw radius tiny
    assert 0.05 < rs < 0.3
    assert np.allclose(
        np.sort_complex(np.linalg.eigvals(Gs)), np.sort_complex(np.linalg.eigvals(G))
    )


# ---- design-time prediction -------------------------------------------------------------------
def test_perturbed_loop_code_path():
    ctrl = make_controller("split-zoh")
    G = ctrl.lqr.closed_loop
    assert np.array_equal(mp.perturbed_split_zoh_loop(ctrl, DEFAULT_PARAMS), G)
    # a pure thrust-gain change: ΔG = -(g - 1) [Γ; 0] K
    g = 1.15
    dG = mp.perturbed_split_zoh_loop(ctrl, DEFAULT_PARAMS.replace(thrust_gain=g)) - G
    expected = np.zeros_like(G)
    expected[:-1] = -(g - 1.0) * ctrl.Gamma @ ctrl.K
    assert np.allclose(dG, expected, rtol=1e-12, atol=1e-12)
    # a lag change does not reach the design model
    dG = mp.perturbed_split_zoh_loop(ctrl, DEFAULT_PARAMS.replace(thrust_time_constant=0.15)) - G
    assert not dG.any()


def test_prediction_of_nominal_and_perturbed_samples():
    samples = [un.nominal_sample(index=0), *un.UncertaintyModel().sample(3, seed=2)]
    p = mp.split_zoh_prediction(samples)
    G, Gs = _split_zoh_loops()
    assert p.radius == stability_radius(G) and p.radius_scaled == stability_radius(Gs)
    assert p.dG_norm[0] == 0.0 and p.dG_norm_scaled[0] == 0.0
    assert p.inside_ball[0] and p.inside_ball_scaled[0]
    assert p.spectral_radius[0] == pytest.approx(p.nominal_spectral_radius, abs=1e-15)
    assert np.all(p.dG_norm[1:] > 0)
    # the guarantee is consistent: inside the (raw or scaled) ball implies Schur stable
    assert np.all(p.schur_stable[p.inside_ball | p.inside_ball_scaled])
    d = mp.direct_lqr_prediction(samples)
    assert d.max_real[0] == pytest.approx(d.nominal_max_real, abs=1e-12)
    assert d.nominal_max_real < 0 and d.hurwitz[0]
    assert np.all(np.isfinite(d.margins.phase_margin_deg))


def test_one_at_a_time_sensitivity():
    sens = mp.split_zoh_sensitivity()
    assert set(sens) == set(un.FACTOR_NAMES) | {"thrust_gain"}
    G = _split_zoh_loops()[0]
    ctrl = make_controller("split-zoh")
    # gain alone: ‖S ΔG S⁻¹‖ = |g - 1| ‖S [Γ K; 0] S⁻¹‖
    gk = np.zeros_like(G)
    gk[:-1] = ctrl.Gamma @ ctrl.K
    base = np.linalg.norm(mp.scaled(gk, mp.DEFAULT_SCALE), 2)
    assert sens["thrust_gain"]["high"]["dG_norm_scaled"] == pytest.approx(0.2 * base, rel=1e-9)
    assert sens["thrust_gain"]["low"]["value"] == 0.8
    # the docstring's finding: single real parameter changes leave the scaled ball without
    # any loss of stability (the unstructured bound is conservative for them)
    rs = stability_radius(mp.scaled(G, mp.DEFAULT_SCALE))
    for name in ("bg", "thrust_gain"):
        end = max(sens[name].values(), key=lambda e: e["dG_norm_scaled"])
        assert end["dG_norm_scaled"] > rs and end["spectral_radius"] < 1.0
    assert all(e["dG_norm_scaled"] < rs for e in sens["x_u"].values())


def test_weakest_point_of_split_zoh_loop_is_z_equals_one():
    for M in _split_zoh_loops():
        _, theta = mp.destabilizing_perturbation(M)
        assert min(abs(theta), abs(theta - 2 * math.pi)) < 1e-3


# ---- summary --------------------------------------------------------------------------------
def _metrics(ts, diverged=False, fe=0.001):
    return {
        "settling_time_s": dict(zip(("X", "Z", "theta"), ts, strict=True)),
        "final_error": {"X": fe, "Z": fe, "theta": fe},
        "diverged": diverged,
    }


def test_summarize_statistics_and_worst_case():
    samples = un.UncertaintyModel().sample(4, seed=0)
    runs = [
        _metrics((5.0, 6.0, 7.0)),
        _metrics((None, None, None), diverged=True, fe=None),
        _metrics((5.0, None, 9.0), fe=0.05),
        _metrics((7.0, 8.0, 11.0)),
    ]
    s = mc.summarize("x", runs, samples, duration=30.0)
    assert s.fraction_acceptable == 0.5 and s.fraction_diverged == 0.25
    assert s.settling["X"]["n_settled"] == 3 and s.settling["X"]["median"] == 5.0
    assert s.settling["Z"]["n_settled"] == 2
    assert s.settling["theta"]["p90"] == pytest.approx(np.percentile([7.0, 9.0, 11.0], 90))
    assert s.worst_index == 1  # the diverged one
    runs[1] = _metrics((6.0, 6.0, 6.0))
    assert mc.summarize("x", runs, samples, duration=30.0).worst_index == 2  # one unsettled
    assert set(s.factor_rank_correlation) == set(un.FACTOR_NAMES) | {
        "thrust_gain",
        "thrust_time_constant",
    }


# ---- tiny study end to end --------------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_parallel():
    return mc.run_monte_carlo(**TINY, workers=2, progress=False)


@pytest.mark.slow
def test_tiny_study_end_to_end(tiny_parallel):
    r = tiny_parallel
    assert r.controllers == ("direct-lqr", "split-zoh")
    assert len(r.samples) == 3 and r.samples == tuple(un.UncertaintyModel().sample(3, seed=7))
    for name in r.controllers:
        runs = r.metrics[name]
        assert len(runs) == 3
        s = r.summaries[name]
        assert s.fraction_acceptable == np.mean([acceptable(m) for m in runs])
        assert s.fraction_diverged == np.mean([m["diverged"] for m in runs])
        assert 0 <= s.worst_index < 3
        for st in ("X", "Z", "theta"):
            assert s.settling[st]["n_settled"] == sum(
                m["settling_time_s"][st] is not None for m in runs
            )
    # each run is the run of its sample
    job = dataclasses.replace(_job("split-zoh", r.samples[1], duration=6.0), seed=7)
    assert mc.run_job(job) == r.metrics["split-zoh"][1]
    comp = r.comparison()
    assert comp["split-zoh"]["fraction_Gp_schur_stable"] == np.mean(r.split_zoh.schur_stable)
    assert comp["direct-lqr"]["fraction_hurwitz"] == np.mean(r.direct_lqr.hurwitz)
    text = json.dumps(r.to_json(), allow_nan=False)
    assert json.loads(text)["n_samples"] == 3
    assert "split-zoh design-time prediction" in format_summary(r)


@pytest.mark.slow
def test_parallel_equals_serial(tiny_parallel):
    serial = mc.run_monte_carlo(**TINY, workers=1, progress=False)
    assert serial.metrics == tiny_parallel.metrics
    assert serial.to_json() == tiny_parallel.to_json()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"controllers": ["nope"]},
        {"controllers": []},
        {"controllers": "split-zoh"},
        {"controllers": ["split-zoh", "split-zoh"]},
        {"n_samples": 0},
        {"n_samples": 2.5},
        {"seed": -1},
        {"duration": 0.0},
        {"duration": math.inf},
        {"scenario": "nope"},
        {"workers": 0},
    ],
)
def test_bad_input_before_any_run(kwargs, monkeypatch):
    def boom(*a, **k):
        raise AssertionError("a run started")

    monkeypatch.setattr("odyssey_sim.studies.parallel.parallel_map", boom)
    args = {"controllers": ["split-zoh"], "n_samples": 2, "seed": 0, **kwargs}
    with pytest.raises(InputError):
        mc.run_monte_carlo(**args)


# ---- command line ---------------------------------------------------------------------------
def _parse(argv):
    from odyssey_sim.cli import robustness

    parser = argparse.ArgumentParser()
    robustness.add_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["robustness", *argv])


@pytest.mark.parametrize(
    "argv",
    [
        ["--controllers", "split-zoh,bogus"],
        ["--controllers", ","],
        ["--samples", "0"],
        ["--seed", "-3"],
        ["--duration", "-1"],
        ["--duration", "nan"],
        ["--workers", "0"],
        ["--json", "/nonexistent-dir/out.json"],
        ["--scenario", "nope"],
    ],
)
def test_cli_bad_input(argv, monkeypatch, tmp_path, capsys):
    """Refused (exit 2, one line naming the flag) before any run, at parse time or in the
    handler's preflight."""
    from odyssey_sim.cli import app as cli

    def boom(*a, **k):
        raise AssertionError("a run started")

    monkeypatch.setattr("odyssey_sim.studies.parallel.parallel_map", boom)
    assert cli.main(["robustness", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and argv[0] in err, err


def test_cli_json_is_a_folder(tmp_path):
    args = _parse(["--json", str(tmp_path)])
    with pytest.raises(InputError, match="folder"):
        args.handler(args)


def test_cli_writes_json_atomically(tiny_parallel, monkeypatch, tmp_path, capsys):
    seen = {}

    def fake(names, n, seed, **kw):
        seen.update(names=names, n=n, seed=seed, **kw)
        return tiny_parallel

    monkeypatch.setattr(mc, "run_monte_carlo", fake)
    out = tmp_path / "mc.json"
    args = _parse(
        [
            "--controllers",
            "direct-lqr,split-zoh",
            "--samples",
            "3",
            "--seed",
            "7",
            "--duration",
            "6",
            "--workers",
            "2",
            "--json",
            str(out),
        ]
    )
    assert args.handler(args) == 0
    assert seen["names"] == ["direct-lqr", "split-zoh"] and seen["n"] == 3
    assert seen["duration"] == 6.0 and seen["workers"] == 2
    assert json.loads(out.read_text()) == json.loads(json.dumps(tiny_parallel.to_json()))
    assert [p.name for p in tmp_path.iterdir()] == ["mc.json"]  # no temp file left
    assert "direct-lqr" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv",
    [
        ["robustness", "--samples", "0"],
        ["robustness", "--samples", "abc"],
        ["robustness", "--controllers", "bogus"],
        ["robustness", "--json", "/nonexistent-dir/out.json"],
    ],
)
def test_registered_in_odyssey_sim_cli(argv, monkeypatch, capsys):
    """Through ``odyssey_sim.cli.app.main``: one line on stderr, exit 2, no run."""
    from odyssey_sim.cli import app as cli

    def boom(*a, **k):
        raise AssertionError("a run started")

    monkeypatch.setattr("odyssey_sim.studies.parallel.parallel_map", boom)
    status = cli.main(argv)
    assert status == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


# ---- other vehicles ------------------------------------------------------------------------------
@pytest.mark.slow
def test_monte_carlo_on_the_twin_designs_and_perturbs_the_twin():
    """``vehicle="odyssey4-twin"``: every controller is designed for the twin and every plant is
    the twin rebuilt from the sample; the split-ZOH loop has one delay state per unit, so its
    scaled radius uses 8 magnitudes, and the thrust gain scales only the model rows."""
    res = mc.run_monte_carlo(
        ["split-zoh", "direct-lqr"], 2, 0, duration=3.0, workers=1, progress=False,
        vehicle="odyssey4-twin",
    )  # fmt: skip
    assert res.vehicle == "odyssey4-twin" and res.to_json()["vehicle"] == "odyssey4-twin"
    assert len(res.split_zoh.scale) == 8 and res.split_zoh.scale[6:] == (100.0, 100.0)
    assert "vehicle 'odyssey4-twin'" in format_summary(res)
    # the same sample on the twin is a different plant from the same sample on odyssey4
    single = mc.run_monte_carlo(["split-zoh"], 2, 0, duration=3.0, workers=1, progress=False)
    assert res.metrics["split-zoh"][0] != single.metrics["split-zoh"][0]
    ctrl = make_controller("split-zoh", vehicle="odyssey4-twin")
    g = mp.perturbed_split_zoh_loop(ctrl, DEFAULT_PARAMS.replace(thrust_gain=1.2))
    g1 = mp.perturbed_split_zoh_loop(ctrl, DEFAULT_PARAMS)
    # the delay rows (the commanded levels of both units) do not see the delivered gain
    np.testing.assert_allclose(g[6:], g1[6:], rtol=0, atol=1e-15)
    assert np.abs(g[:6] - g1[:6]).max() > 1e-3


def test_monte_carlo_refuses_a_vehicle_its_uncertainty_model_does_not_describe():
    with pytest.raises(InputError, match="not built from them") as info:
        mc.run_monte_carlo(["direct-lqr"], 2, 0, duration=1.0, workers=1, vehicle="csad")
    assert info.value.parameter == "vehicle"


def test_a_users_controller_class_is_accepted_and_a_bad_name_refused():
    # the command line takes package.module:ClassName everywhere, robustness included
    from odyssey_sim.studies.montecarlo import _validate_controllers

    assert _validate_controllers(["split-zoh", "examples.custom_controller:ProjectedPD"]) == (
        "split-zoh",
        "examples.custom_controller:ProjectedPD",
    )
    with pytest.raises(InputError, match="unknown controller 'nope'"):
        _validate_controllers(["nope"])
    with pytest.raises(InputError, match="cannot import|No module"):
        _validate_controllers(["no_such_module_x:Thing"])
