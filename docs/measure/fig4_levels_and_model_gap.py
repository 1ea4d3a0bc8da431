"""Fig. 4 extras: thrust-level changes per b, and the discrete model vs MuJoCo at the samples."""

import numpy as np

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.registry import make_controller

for b in (1e-2, 0.0):
    c = make_controller("split-zoh", b=b)
    run_closed_loop(c, "default")
    levels = np.concatenate([h[2] for h in c.history])
    print(f"b = {b:g}: mean |u_i - u_(i-1)| = {np.mean(np.abs(np.diff(levels))):.1f} N")

print("RMS gap model vs MuJoCo at t_k over 20 s, fraction of the offset, X/Z/theta")
for design in ("exact", "quarter"):
    for phase in ("centered", "start"):
        row = []
        for lag in (True, False):
            c = make_controller("split-zoh", design=design, phase=phase)
            r = run_closed_loop(c, "default", thrust_lag=lag, duration=20.0)
            xs = np.array([h[1] for h in c.history])
            pred = c.predict(xs[0], len(xs) - 1)
            rel = (pred - xs)[:, :3] / np.array([0.3, 0.3, np.radians(5.0)])
            g = np.sqrt(np.mean(rel**2, axis=0))
            ts = r.metrics["settling_time_s"]
            row.append("/".join(f"{v:.3f}" for v in g) + f" (Ts_theta {ts['theta']})")
        print(f"  {design:<8} {phase:<9} lag on {row[0]:<32} lag off {row[1]}")
