"""Benchmark: split-ZOH design chain for the vehicle-sized problem, before/after in one run.

6 states (X, Z, theta and rates) + 1 delay state = 7 states, 4 split-ZOH inputs (quarter axes,
eq. 6). The plant is the project's analytic hover model
(:func:`odyssey_sim.linear.model.hover_linear_model`). Timed chain: split_zoh -> thrust-change
augmentation (eq. 8) -> dlqr -> stability radius (target median < 5 ms).

In the same run, interleaved repetition by repetition:

* ``before`` — the chain as it was: ``control.dlqr`` behind our validation, and the previous
  stability radius (SVD grid + ``scipy.optimize.minimize_scalar`` per candidate, kept below
  as :func:`legacy_stability_radius` for this comparison only);
* ``six_unit`` — a lifted design of the size of the multi-azimuth issue: six azimuth units,
  n = 4 sub-intervals each (24 inputs), a random but stable 3-DOF surface-vessel-sized plant
  (6 states) plus one delay state per unit (12 states); per-unit eq. 8 weights.

Small matrices: a multi-threaded BLAS only adds contention on a busy machine (measured here:
median 18.7 ms with OpenBLAS's default threads under load vs 2.5 ms with
``OPENBLAS_NUM_THREADS=1``); the JSON line records the setting. Prints a table and one JSON
line. Run: ``.venv/bin/python benchmarks/bench_design.py [--reps 200]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time

import control
import numpy as np
from scipy.optimize import minimize_scalar

from odyssey_sim.linear import design, discretize
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.linear.robustness import sigma_min_on_circle, stability_radius
from odyssey_sim.registry import make_controller
from odyssey_sim.vehicles.catalog import get_vehicle

A_WEIGHT, B_WEIGHT = 1e-4, 1e-2  # eq. 8 weights a, b (1/N^2)


def vehicle_like_model() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B_c, B_s)`` of the analytic hover model; thrust ``(cos α, sin α)`` at the assembly."""
    model = hover_linear_model(get_vehicle("odyssey4"))
    return model.A, model.B[:, [0]], model.B[:, [1]]


def design_chain(A, bc, bs, Q, dt=1.0, a=A_WEIGHT, b=B_WEIGHT):
    w = discretize.even_widths(dt, 4)
    Phi, Gam = discretize.split_zoh(A, discretize.fixed_direction_inputs(bc, bs, w), w)
    aug = design.thrust_change_penalty(Phi, Gam, Q, a, b)
    res = design.dlqr(aug.Phi, aug.Gamma, aug.Q, aug.R, aug.N)
    return res, stability_radius(res.closed_loop)


# ---- the chain before this change (for the same-run comparison only) -------------------------
def legacy_stability_radius(G: np.ndarray, grid: int = 128, candidates: int = 3) -> float:
    """The previous ``stability_radius``: SVD grid, then a bounded Brent search
    (``xatol = 1e-6``) of ± one grid spacing around each of the 3 best grid minima."""
    G = np.asarray(G, dtype=float)
    eig = np.linalg.eigvals(G)
    if np.max(np.abs(eig)) >= 1.0:
        return 0.0
    base = np.linspace(0.0, math.pi, grid + 1)
    ang = np.mod(np.angle(eig), 2.0 * math.pi)
    ang = np.where(ang > math.pi, 2.0 * math.pi - ang, ang)
    theta = np.unique(np.concatenate((base, ang)))
    f = sigma_min_on_circle(G, theta)
    left = np.concatenate(([np.inf], f[:-1]))
    right = np.concatenate((f[1:], [np.inf]))
    idx = np.flatnonzero((f <= left) & (f <= right))
    idx = idx[np.argsort(f[idx])][:candidates]
    best = float(f.min())
    h = math.pi / grid
    eye = np.eye(G.shape[0])

    def fun(x: float) -> float:
        return float(np.linalg.svd(np.exp(1j * x) * eye - G, compute_uv=False)[-1])

    for i in idx:
        res = minimize_scalar(
            fun, bounds=(theta[i] - h, theta[i] + h), method="bounded", options={"xatol": 1e-6}
        )
        best = min(best, float(res.fun))
    return best


def legacy_chain(A, bc, bs, Q, dt=1.0, a=A_WEIGHT, b=B_WEIGHT):
    w = discretize.even_widths(dt, 4)
    Phi, Gam = discretize.split_zoh(A, discretize.fixed_direction_inputs(bc, bs, w), w)
    aug = design.thrust_change_penalty(Phi, Gam, Q, a, b)
    P, G, Qa, R, N = design._validate(aug.Phi, aug.Gamma, aug.Q, aug.R, aug.N, "Phi")
    K, _S, _E = control.dlqr(P, G, Qa, R, N)
    return legacy_stability_radius(P - G @ K)


# ---- six azimuth units, lifted ------------------------------------------------------------------
def six_unit_problem(seed: int = 0, units: int = 6, n: int = 4):
    """Random stable 3-DOF vessel-sized plant (6 states) with ``units`` azimuth units."""
    rng = np.random.default_rng(seed)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)  # positions integrate velocities
    A[3:, 3:] = -np.diag(rng.uniform(0.05, 0.3, 3)) + 0.05 * rng.normal(size=(3, 3))
    A[3:, :3] = -np.diag(rng.uniform(0.01, 0.05, 3))  # weak restoring (mooring-like)
    A -= (
        (max(np.linalg.eigvals(A).real) + 0.02)
        * np.eye(6)
        * (max(np.linalg.eigvals(A).real) > -0.02)
    )
    bc = np.zeros((6, units))
    bs = np.zeros((6, units))
    for j in range(units):  # unit j at (x_j, y_j): surge, sway and the yaw moment of each
        x, y = rng.uniform(-40, 40), rng.uniform(-8, 8)
        bc[3:, j] = [1e-5, 0.0, -y * 1e-7]
        bs[3:, j] = [0.0, 1e-5, x * 1e-7]
    return A, bc, bs, n


def six_unit_design(A, bc, bs, n, dt=8.0, a=A_WEIGHT, b=B_WEIGHT):
    """split_zoh (n sub-intervals, every unit in each) -> per-unit eq. 8 -> dlqr -> radius.

    Channels ``[sub-interval 1: units 1..U, ..., sub-interval n: units 1..U]``; delay state j
    holds unit j's last-sub-interval thrust. Returns (result, radius, stage times)."""
    t0 = time.perf_counter()
    units = bc.shape[1]
    w = discretize.even_widths(dt, n)
    Phi, Gam = discretize.split_zoh(A, discretize.fixed_direction_inputs(bc, bs, w), w)
    t1 = time.perf_counter()
    p, m = Phi.shape[0], Gam.shape[1]
    R1, q_delay, n_row = design.thrust_change_weights(n, a, b)
    Phi_a = np.zeros((p + units, p + units))
    Phi_a[:p, :p] = Phi
    Gam_a = np.zeros((p + units, m))
    Gam_a[:p] = Gam
    R = np.zeros((m, m))
    N = np.zeros((p + units, m))
    for j in range(units):
        ch = j + units * np.arange(n)  # unit j's channels, sub-interval order
        Gam_a[p + j, ch[-1]] = 1.0
        R[np.ix_(ch, ch)] = R1
        N[p + j, ch] = n_row
    Q_a = np.zeros((p + units, p + units))
    Q_a[:p, :p] = np.diag([1.0, 1.0, 100.0, 10.0, 10.0, 1000.0])
    Q_a[p:, p:] = q_delay * np.eye(units)
    res = design.dlqr(Phi_a, Gam_a, Q_a, R, N)
    t2 = time.perf_counter()
    r = stability_radius(res.closed_loop)
    t3 = time.perf_counter()
    return res, r, (t1 - t0, t2 - t1, t3 - t2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=200)
    args = ap.parse_args()
    A, bc, bs = vehicle_like_model()
    Q = np.diag([1e4, 1e4, 1e5, 1e-4, 1e-4, 1e-4])  # paper §4 weights
    A6, bc6, bs6, n6 = six_unit_problem()
    res, r = design_chain(A, bc, bs, Q)  # warm-up
    r_before = legacy_chain(A, bc, bs, Q)
    res6, r6, _ = six_unit_design(A6, bc6, bs6, n6)
    r6_before = legacy_stability_radius(res6.closed_loop)
    after, before, six, stages = [], [], [], []
    for _ in range(args.reps):  # interleaved: machine drift hits all three alike
        t0 = time.perf_counter()
        res, r = design_chain(A, bc, bs, Q)
        t1 = time.perf_counter()
        legacy_chain(A, bc, bs, Q)
        t2 = time.perf_counter()
        res6, r6, st = six_unit_design(A6, bc6, bs6, n6)
        t3 = time.perf_counter()
        after.append(t1 - t0)
        before.append(t2 - t1)
        six.append(t3 - t2)
        stages.append(st)
    ms = 1e3
    med, med_before, med6 = (statistics.median(x) * ms for x in (after, before, six))
    st6 = np.median(np.array(stages), axis=0) * ms
    print(f"{'design chain':44s} {'median ms':>10s} {'min ms':>8s}")
    print(f"{'7 states, 4 inputs (now)':44s} {med:10.3f} {min(after) * ms:8.3f}")
    print(
        f"{'7 states, 4 inputs (before, same run)':44s} {med_before:10.3f} {min(before) * ms:8.3f}"
    )
    print(f"{'six units x 4 (12 states, 24 inputs)':44s} {med6:10.3f} {min(six) * ms:8.3f}")
    print(
        f"  six-unit stages (median ms): split_zoh {st6[0]:.3f}, eq. 8 + dlqr {st6[1]:.3f}, "
        f"stability radius {st6[2]:.3f}"
    )
    # the real largest lifted system: split-ZOH on csad (six units, n = 4, X, Y, psi held),
    # the whole controller construction (exact rotating discretization, eq. 8, dlqr, the
    # exact-model stability check)
    csad = get_vehicle("csad")
    csad_times = []
    for _ in range(max(3, args.reps // 20)):
        t0 = time.perf_counter()
        ctrl = make_controller("split-zoh", vehicle=csad, n=4)
        csad_times.append(time.perf_counter() - t0)
    med_csad = statistics.median(csad_times) * ms
    shape = ctrl.K.shape
    print(
        f"{f'csad split-ZOH design ({shape[1]} states, {shape[0]} inputs)':44s} "
        f"{med_csad:10.3f} {min(csad_times) * ms:8.3f}"
    )
    print(
        f"speed-up {med_before / med:.2f}x; radius now - before: {r - r_before:.2e} "
        f"(six-unit {r6 - r6_before:.2e}); target < 5 ms over {args.reps} reps"
    )
    print(
        json.dumps(
            {
                "benchmark": "design_chain",
                "states": int(res.K.shape[1]),
                "inputs": int(res.K.shape[0]),
                "reps": args.reps,
                "median_ms": med,
                "min_ms": min(after) * ms,
                "target_ms": 5.0,
                "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                "before_median_ms": med_before,
                "before_min_ms": min(before) * ms,
                "speedup_vs_before": med_before / med,
                "stability_radius": r,
                "stability_radius_before": r_before,
                "spectral_radius": float(np.max(np.abs(res.poles))),
                "csad_split_zoh": {
                    "states": int(shape[1]),
                    "inputs": int(shape[0]),
                    "median_ms": med_csad,
                    "min_ms": min(csad_times) * ms,
                },
                "six_unit": {
                    "units": int(bc6.shape[1]),
                    "subintervals": n6,
                    "states": int(res6.K.shape[1]),
                    "inputs": int(res6.K.shape[0]),
                    "median_ms": med6,
                    "min_ms": min(six) * ms,
                    "split_zoh_ms": float(st6[0]),
                    "dlqr_ms": float(st6[1]),
                    "stability_radius_ms": float(st6[2]),
                    "stability_radius": r6,
                    "stability_radius_before": r6_before,
                    "spectral_radius": float(np.max(np.abs(res6.poles))),
                },
            }
        )
    )


if __name__ == "__main__":
    main()
