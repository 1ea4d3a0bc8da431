"""The paper's findings (Figs. 2 and 4, the cycle-time sweep) reproduced on our MuJoCo plant.

Numbers measured on this plant (default scenario: 0.3 m, 0.3 m, 5 deg; 30 s; 2 ms step; lag on;
the plant's damping counted once, docs/findings.md section 13, where the numbers before that
are kept too):

* Fig. 2, direct LQR vs nonlinear thruster at Δt = 1.0 s: X zero crossings 0 vs 4, effort
  247 vs 935 N s (3.8x), force-direction travel 4.6 vs 154 rad, theta settles at 6.0 vs 29.3 s.
  Peak thrust ratio 1.57 (200 vs 128 N): the paper's "up to four times" does NOT reproduce
  because our 200 N limit caps the nonlinear controller; the effort ratio (3.8x at 1.0 s,
  13x at 1.1 s) carries the claim instead.
* Δt = 1.1 s: theta never settles (unacceptable); Δt = 1.0 s: enters its bands, barely (every
  DOF after 26 s), too late to stay there for the settling dwell (the last 3 s): not
  acceptable either. Initial assembly angle 0 vs pi/2: theta enters its band at 29.3 vs 7.7 s.
* Sweep 0.6-1.6 s: split-ZOH acceptable from 0.8 s on (at 0.6 s theta misses its band within
  the run, at 0.7 s it enters it at 28.5 s, inside the dwell); the nonlinear thruster is
  acceptable at no cycle time, and its effort jumps 3.0x from 1.1 s on.
* Fig. 4: split-ZOH settles (X, Z, theta: 13.5, 10.7, 24.5 s); mean |u_i - u_{i-1}| 16.2 N
  with b = 1e-2. "b = 0 damps better" reproduces with the thrust lag off (X/Z/theta
  6.0/9.0/10.6 s vs 7.6/11.1/14.7 s); with the 68 ms lag on b = 0 settles X and Z earlier
  (9.2/9.4 vs 13.5/10.7 s) and theta later (28.2 vs 24.5 s).
* Discrete model vs MuJoCo at t_k (RMS gap over 20 s, fraction of the initial offset,
  X/Z/theta): phase "start" exact 0.101/0.023/0.089 (lag on), 0.008/0.015/0.049 (lag off);
  quarter-axis 1.82/2.37/0.36 (on), 0.60/0.33/0.20 (off), and the quarter-axis design never
  settles (spectral radius 1.021 on the exact rotating model; it warns). Centred quarters are
  about equal to the exact model (a sinc(pi/4) gain apart). The thrust lag dominates the X gap;
  the theta gap is the plant's amplitude-dependent damping against the design model's 5 deg
  describing function, and the assembly's spin-up reaction torque.
"""

from __future__ import annotations

import numpy as np
import pytest

from odyssey_sim.closed_loop.metrics import acceptable, compute_metrics
from odyssey_sim.closed_loop.runner import run_closed_loop, sweep_cycle_times
from odyssey_sim.registry import make_controller

pytestmark = pytest.mark.slow
CYCLES = [round(0.6 + 0.1 * i, 1) for i in range(11)]


def entered_band_at(run):
    """Settling times without the dwell (the instant of the last entry into each band), to
    compare timings of runs that enter their bands too late to count as settled."""
    traj = run.trajectory
    m = run.metrics
    held = traj.meta["held_dofs"]
    return compute_metrics(
        traj, m["controller"], m["cycle_s"], diverged=run.diverged, held=held, settle_dwell=0.0
    )["settling_time_s"]


def zero_crossings(x, deadband=0.003):
    s = np.sign(x[np.abs(x) > deadband])
    return int(np.sum(s[1:] != s[:-1]))


@pytest.fixture(scope="module")
def fig2():
    runs = {
        "lqr": run_closed_loop(make_controller("direct-lqr"), "default"),
        "nl": run_closed_loop(make_controller("nonlinear-thruster", cycle=1.0), "default"),
        "nl90": run_closed_loop(make_controller("nonlinear-thruster", cycle=1.0), "assembly-90"),
        "nl11": run_closed_loop(make_controller("nonlinear-thruster", cycle=1.1), "default"),
    }
    return runs


def test_fig2_nonlinear_mapping_degrades_surge_and_uses_more_thrust(fig2):
    lqr, nl = fig2["lqr"], fig2["nl"]
    assert (
        zero_crossings(nl.trajectory.state[:, 0]) >= zero_crossings(lqr.trajectory.state[:, 0]) + 2
    )
    assert nl.metrics["overshoot"]["X"] > 2 * lqr.metrics["overshoot"]["X"]
    effort = nl.metrics["thrust_effort_Ns"] / lqr.metrics["thrust_effort_Ns"]
    assert effort > 2.0, effort
    assert nl.metrics["azimuth_travel_rad"] > 10 * lqr.metrics["azimuth_travel_rad"]
    # Peak thrust: the paper saw "up to four times"; measured 199.8 N vs 127.6 N = 1.57x (the
    # nonlinear mapping sits at the 200 N limit; the lagged ideal force of the direct LQR peaks
    # lower). More thrust, but not 4x.
    peak = nl.metrics["peak_thrust_N"] / lqr.metrics["peak_thrust_N"]
    assert 1.3 < peak < 4.0, peak
    assert entered_band_at(nl)["theta"] > 2 * lqr.metrics["settling_time_s"]["theta"]


def test_fig2_cycle_1p1_unacceptable_1p0_settles(fig2):
    # at 1.0 s every DOF enters its band (after 26 s) but theta only 0.7 s before the end,
    # less than the dwell: "settled" in the last samples no longer counts
    assert all(t is not None for t in entered_band_at(fig2["nl"]).values())
    assert not acceptable(fig2["nl"].metrics) and acceptable(fig2["lqr"].metrics)
    assert not acceptable(fig2["nl11"].metrics)
    assert fig2["nl11"].metrics["thrust_effort_Ns"] > 3 * fig2["nl"].metrics["thrust_effort_Ns"]


def test_fig2_depends_on_initial_assembly_angle(fig2):
    a, b = entered_band_at(fig2["nl"]), entered_band_at(fig2["nl90"])
    assert abs(a["theta"] - b["theta"]) > 2.0
    # the direct LQR does not use the assembly (symmetric inertia): the same run up to rounding
    other = run_closed_loop(make_controller("direct-lqr"), "assembly-90").metrics
    for key in ("thrust_effort_Ns", "peak_thrust_N"):
        assert other[key] == pytest.approx(fig2["lqr"].metrics[key], rel=1e-9)
    assert other["settling_time_s"] == fig2["lqr"].metrics["settling_time_s"]


@pytest.fixture(scope="module")
def fig4():
    out = {}
    for lag in (True, False):
        for b in (1e-2, 0.0):
            c = make_controller("split-zoh", b=b)
            out[(lag, b)] = (c, run_closed_loop(c, "default", thrust_lag=lag))
    return out


def test_fig4_split_zoh_stabilises_and_levels_change_slowly(fig4):
    c, r = fig4[(True, 1e-2)]
    assert acceptable(r.metrics) and not r.diverged
    assert np.all(r.trajectory.state[-1, :3] == pytest.approx(0.0, abs=0.01))
    slow = np.mean(np.abs(np.diff(np.concatenate([h[2] for h in c.history]))))
    c0, _ = fig4[(True, 0.0)]
    fast = np.mean(np.abs(np.diff(np.concatenate([h[2] for h in c0.history]))))
    assert slow < 0.5 * fast, (slow, fast)


def test_fig4_b0_damps_better_without_lag_not_in_theta_with_lag(fig4):
    """Paper: "with b = 0 ... the damping performance can be much better". Measured (steady
    spin on the design's phase at t = 0, 30 s; X/Z/theta): without lag b = 0 settles in
    6.0/9.0/10.6 s vs 7.6/11.1/14.7 s for b = 1e-2, better in all three; with the 68 ms lag
    9.2/9.4/28.2 vs 13.5/10.7/24.5 s: b = 0 still settles X and Z earlier but pitch *later*.
    (Before the plant stopped counting its damping twice: without lag Z equal within 5 %, with
    lag theta equal within 5 %.)"""
    ts = {k: entered_band_at(v[1]) for k, v in fig4.items()}
    for s in ("X", "Z", "theta"):
        assert ts[(False, 0.0)][s] < ts[(False, 1e-2)][s], s
    for s in ("X", "Z"):
        assert ts[(True, 0.0)][s] < ts[(True, 1e-2)][s], s
    # with the lag b = 0 no longer damps pitch better
    assert ts[(True, 0.0)]["theta"] > ts[(True, 1e-2)]["theta"]


def model_gap(design, phase, lag):
    c = make_controller("split-zoh", design=design, phase=phase)
    r = run_closed_loop(c, "default", thrust_lag=lag, duration=20.0)
    xs = np.array([h[1] for h in c.history])
    pred = c.predict(xs[0], len(xs) - 1)
    rel = (pred - xs)[:, :3] / np.array([0.3, 0.3, np.radians(5.0)])
    return np.sqrt(np.mean(rel**2, axis=0)), r


@pytest.mark.parametrize("lag", [True, False])
def test_fig4_discrete_model_vs_mujoco(lag):
    exact, r_exact = model_gap("exact", "start", lag)
    quarter, r_quarter = model_gap("quarter", "start", lag)
    # RMS over the samples, fraction of the offset: measured 0.101/0.023/0.089 (lag on),
    # 0.008/0.015/0.049 (off); the lag makes the X gap, the plant's smaller damping at small
    # amplitude (the design model's is the drag's describing function at 5 deg) the theta one
    assert np.all(exact < (0.12 if lag else 0.06)), exact
    assert np.all(quarter > 2 * exact), (exact, quarter)
    # without the lag the exact design settles within the 20 s run (X/Z/theta 7.4/10.9/14.6
    # s); with it pitch needs 24.5 s (the 30 s Fig. 4 run above)
    assert acceptable(r_exact.metrics, max_settling_s=20.0) or lag
    assert not acceptable(r_quarter.metrics)
    centred_exact, _ = model_gap("exact", "centered", lag)
    centred_quarter, _ = model_gap("quarter", "centered", lag)
    assert np.all(centred_quarter < 0.15) and np.all(centred_exact < (0.12 if lag else 0.06))
    if not lag:  # the lag dominates the surge gap
        assert exact[0] < 0.02


def test_cycle_time_sweep():
    nl = sweep_cycle_times("nonlinear-thruster", CYCLES)
    sz = sweep_cycle_times("split-zoh", CYCLES)
    ok_nl = {c: acceptable(m) for c, m in zip(CYCLES, nl, strict=True)}
    ok_sz = {c: acceptable(m) for c, m in zip(CYCLES, sz, strict=True)}
    # split-ZOH settles at every cycle time from 0.8 s; at 0.6 s pitch does not settle into
    # its 0.1 deg band within the 30 s run (X/Z 20.0/17.4 s), at 0.7 s it enters it at 28.5 s,
    # inside the 3 s dwell
    assert all(ok_sz[c] for c in CYCLES if c >= 0.8) and not ok_sz[0.6], ok_sz
    # nonlinear thruster: with the dwell acceptable at no cycle time (where it used to count
    # as acceptable it entered its bands after 27 s), so the paper's "degrades for slower
    # cycles" is carried by the effort, 3.0x from 1.1 s on
    assert not any(ok_nl.values()), ok_nl
    eff = {c: m["thrust_effort_Ns"] for c, m in zip(CYCLES, nl, strict=True)}
    assert 2.5 * max(eff[c] for c in CYCLES if c <= 1.0) < min(eff[c] for c in CYCLES if c >= 1.1)
