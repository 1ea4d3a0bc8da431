"""Fig. 3 numbers: the oscillator study at the paper's three cycle times.

Row 2 is printed in both readings: ``held`` (the Δt/2 gain held over the whole Δt, the table of
docs/findings.md §5) and ``first_half`` (gain on during the first half only, the figure's
default, the sub-table below it).
"""

from odyssey_sim.studies import oscillator as osc

for label, Q, row2 in (
    ("fitted Q = diag(3.65193, 0), row 2 held", None, "held"),
    ("fitted Q = diag(3.65193, 0), row 2 first half", None, "first_half"),
    ("Q = I, row 2 held", osc.IDENTITY_Q, "held"),
):
    study = osc.run_fig3_study(Q=Q, row2=row2)
    print(label)
    for r in study.table():
        ts = "never" if r["settling_time_s"] is None else f"{r['settling_time_s']:.1f}"
        print(
            f"  dt {r['dt_s']:.1f}  {r['row']:<17} settling {ts:>6} s  peak u "
            f"{r['peak_control_N']:.2f} N  radius {r['stability_radius']:.4f}  "
            f"rho {r['spectral_radius']:.3f}"
        )
    print(
        "  split radii",
        [round(float(v), 4) for v in osc.split_design_radii(Q if Q is not None else osc.DEFAULT_Q)],
    )
    print("  row-2 instability threshold dt =", osc.half_step_instability_threshold(Q))
    mism = max(
        run.sample_mismatch
        for rows in study.runs.values()
        for run in rows.values()
        if run.stability_radius > 0
    )
    print(f"  MuJoCo vs discrete model at the samples (stable rows): max {mism:.1e}")
fit = osc.infer_weights()
print(
    "fit q",
    fit.q,
    "radii",
    [round(float(v), 4) for v in fit.radii],
    "max residual",
    round(fit.max_abs_residual, 4),
    "position-only",
    fit.position_only[0],
    fit.position_only[2],
    "isotropic",
    fit.isotropic[0],
    round(fit.isotropic[2], 4),
)
