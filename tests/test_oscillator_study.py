"""Tests for the Fig. 3 oscillator study (odyssey_sim.studies.oscillator)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from odyssey_sim.linear import discretize
from odyssey_sim.linear.robustness import stability_radius
from odyssey_sim.studies import oscillator as osc

Q_I = np.eye(2)


@pytest.fixture(scope="module")
def model():
    return osc.load_model()


@pytest.fixture(scope="module")
def study_identity(model):
    return osc.run_fig3_study(Q=Q_I, duration=40.0, model=model, row2="held")


@pytest.fixture(scope="module")
def study_default(model):
    return osc.run_fig3_study(duration=40.0, model=model)


def test_default_row2_reading_is_first_half_on():
    """The figure's default reads row 2 as the Δt/2 gain on in the first half only."""
    assert osc.ROWS == ("full_zoh", "half_step_first_half", "split_half")
    assert osc.rows_for("held")[1] == "half_step_design"
    with pytest.raises(ValueError, match="row2 must be one of"):
        osc.rows_for("whole")


def test_row2_first_half_reading_matches_paper_text():
    """First-half reading: stable at 1.5 and 2.0 s, unstable at 2.5 s (π/Δt = 1.26 ω_n nears
    the mode) — the paper's "acceptable for smaller Δt, degrading"; the held reading is
    unstable at all three. Spectral radii computed two ways: the row design, and by hand
    from the Δt/2 ZOH gain and the first-half hold."""
    A, B = osc.oscillator_matrices()
    expected = {1.5: 0.5769, 2.0: 0.4897, 2.5: 1.0517}
    for dt, rho in expected.items():
        rd = osc.design_row("half_step_first_half", dt)
        Phi_h, Gam_h = discretize.zoh(A, B, dt / 2)
        K = osc.design.dlqr(Phi_h, Gam_h, np.asarray(osc.DEFAULT_Q), np.eye(1)).K
        # first half on: x(Δt) = e^{AΔt/2} (Φ_h x + Γ_h u)
        by_hand = Phi_h @ (Phi_h - Gam_h @ K)
        np.testing.assert_allclose(rd.closed_loop, by_hand, atol=1e-12)
        assert rd.spectral_radius == pytest.approx(rho, abs=1e-4)
        assert osc.design_row("half_step_design", dt).spectral_radius > 1.0


@pytest.mark.slow
def test_default_study_row2_settles_then_fails(study_default):
    runs = study_default.runs
    assert study_default.rows == osc.ROWS
    assert runs[1.5]["half_step_first_half"].settling_time is not None
    assert runs[2.0]["half_step_first_half"].settling_time is not None
    assert runs[2.5]["half_step_first_half"].settling_time is None


def test_mjcf_is_the_unit_oscillator(model):
    assert model.nv == 1 and model.nu == 1
    assert model.jnt_stiffness[0] == 1.0 and model.dof_damping[0] == 0.0
    assert model.body_mass[1] == 1.0 and model.dof_armature[0] == 0.0
    data = mujoco.MjData(model)
    # free response over a quarter period: x = cos t
    data.qpos[0] = 1.0
    n = 1571
    for _ in range(n):
        mujoco.mj_step(model, data)
    assert data.qpos[0] == pytest.approx(math.cos(n * model.opt.timestep), abs=1e-10)


@pytest.mark.parametrize("which", ["study_identity", "study_default"])
@pytest.mark.slow
def test_mujoco_matches_discrete_model_at_samples(which, request):
    study = request.getfixturevalue(which)
    for rows in study.runs.values():
        for run in rows.values():
            assert run.sample_mismatch < 1e-6


def test_euler_would_not_match(model):
    """Justifies RK4: semi-implicit Euler at the same 1 ms step misses the samples by >1e-6."""
    m2 = osc.load_model()
    m2.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    rd = osc.design_row("full_zoh", 2.0, Q_I)
    _, _, _, xs, _ = osc.simulate_mujoco(m2, rd, osc.X0, 5)
    assert np.max(np.abs(xs - osc.simulate_discrete(rd, osc.X0, 5))) > 1e-6


def test_radii_are_of_the_matrix_each_row_runs():
    A, B = osc.oscillator_matrices()
    dt = 2.0
    Phi, Gam = discretize.zoh(A, B, dt)
    rd2 = osc.design_row("half_step_design", dt, Q_I)
    np.testing.assert_allclose(rd2.closed_loop, Phi - Gam @ rd2.K, atol=1e-14)
    rd3 = osc.design_row("split_half", dt, Q_I)
    # the first-half hold: Γ = e^{A dt/2} ∫_0^{dt/2} e^{As} ds B
    Phi_h, Gam_h = discretize.zoh(A, B, dt / 2)
    np.testing.assert_allclose(rd3.Gamma, Phi_h @ Gam_h, atol=1e-14)


@pytest.mark.slow
def test_row2_instability_threshold_identity():
    """Q = I: row 2 (designed at Δt/2, run at Δt) goes unstable at Δt* ≈ 1.84 s, i.e.
    π/Δt* ≈ 1.71 ω_n — between the paper's 1.5 s (stable) and 2.0 s (unstable)."""
    thr = osc.half_step_instability_threshold(Q_I)
    assert thr is not None and 1.5 < thr < 2.0
    assert (
        osc.half_step_spectral_radius(thr - 1e-3, Q_I)
        < 1.0
        < osc.half_step_spectral_radius(thr + 1e-3, Q_I)
    )
    # finely swept: stable below the threshold, unstable above it until π/Δt = ω_n (Δt = π,
    # where ρ returns to exactly 1: Φ(π) = -I)
    grid = np.linspace(0.3, math.pi - 1e-3, 120)
    rho = np.array([osc.half_step_spectral_radius(d, Q_I) for d in grid])
    assert np.all(rho[grid < thr - 1e-6] < 1.0) and np.all(rho[grid > thr + 1e-6] > 1.0)
    # ρ is smallest near Δt = 1.36 s and then grows steadily as π/Δt falls towards ω_n
    assert np.all(np.diff(rho[(grid > 1.5) & (grid < thr)]) > 0)
    # row 1 and row 3 stay stable over the same sweep
    for d in (1.5, 2.0, 2.5, 3.0):
        assert osc.design_row("full_zoh", d, Q_I).spectral_radius < 1.0
        assert osc.design_row("split_half", d, Q_I).spectral_radius < 1.0


def test_row2_threshold_default_weights():
    """Inferred weights: row 2 is already (marginally) unstable at Δt = 1.5 s."""
    thr = osc.half_step_instability_threshold()
    assert thr is not None and 1.45 < thr < 1.5


@pytest.mark.slow
def test_row3_comparable_but_not_equal_to_row1(study_identity):
    for dt, rows in study_identity.runs.items():
        r1, r3 = rows["full_zoh"], rows["split_half"]
        assert r1.settling_time is not None and r3.settling_time is not None
        ratio = r3.settling_time / r1.settling_time
        assert 0.5 <= ratio <= 2.0, (dt, ratio)
        # sampled positions differ by more than 1 % of the initial offset
        assert np.max(np.abs(r3.x_model[:, 0] - r1.x_model[:, 0])) > 0.01
        assert r3.stability_radius > 0 and r1.stability_radius > 0


@pytest.mark.slow
def test_row2_unstable_runs_do_not_settle(study_identity):
    assert study_identity.runs[1.5]["half_step_design"].settling_time is not None
    for dt in (2.0, 2.5):
        run = study_identity.runs[dt]["half_step_design"]
        assert run.settling_time is None and run.stability_radius == 0.0
        assert np.abs(run.x[-1]).max() > 1.0


@pytest.mark.slow
def test_table_numbers_are_consistent(study_identity):
    for row in study_identity.table():
        run = study_identity.runs[row["dt_s"]][row["row"]]
        assert row["stability_radius"] == stability_radius(run.design.closed_loop)
        assert row["peak_control_N"] == pytest.approx(np.max(np.abs(run.u)))
        # the settling time is a time of the MuJoCo log after which ‖x‖ stays in the band
        if row["settling_time_s"] is not None:
            late = run.t >= row["settling_time_s"]
            assert np.all(np.linalg.norm(run.x[late], axis=1) <= osc.SETTLING_BAND)
            k = np.flatnonzero(late)[0] - 1
            assert np.linalg.norm(run.x[k]) > osc.SETTLING_BAND


def test_settling_time_helper():
    t = np.linspace(0, 10, 101)
    x = np.column_stack([np.exp(-t), np.zeros_like(t)])
    ts = osc.settling_time(t, x)
    assert ts == pytest.approx(4.0, abs=0.1)  # e^{-t} = 0.02 at t = 3.91
    assert osc.settling_time(t, np.ones((101, 2))) is None


def test_identity_weight_radii_differ_from_paper():
    r = osc.split_design_radii(Q_I)
    assert np.max(np.abs(r - np.array(osc.PAPER_RADII))) > 0.03


@pytest.mark.slow
def test_infer_weights_reproduces_default():
    fit = osc.infer_weights(n_grid=7)
    assert fit.convincing and fit.max_abs_residual < osc.FIT_CRITERION
    assert fit.q[1] == 0.0
    assert fit.q[0] == pytest.approx(osc.INFERRED_Q_POSITION, rel=1e-4)
    assert fit.isotropic[2] > osc.FIT_CRITERION
    # independently: the default weights give the paper's radii
    r = osc.split_design_radii(np.asarray(osc.DEFAULT_Q))
    np.testing.assert_allclose(r, osc.PAPER_RADII, atol=osc.FIT_CRITERION)


def test_bad_input():
    with pytest.raises(ValueError, match="row must be one of"):
        osc.design_row("nope", 1.0)
    with pytest.raises(ValueError, match="dt must be"):
        osc.design_row("full_zoh", -1.0)
    with pytest.raises(ValueError, match="whole numbers"):
        osc.simulate_mujoco(osc.load_model(), osc.design_row("split_half", 1.0005), osc.X0, 1)
