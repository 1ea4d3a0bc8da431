"""Fig. 2 extras: surge zero crossings and the direct LQR's closed-loop poles."""

import numpy as np

from odyssey_sim.closed_loop.runner import run_closed_loop
from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.registry import make_controller


def zero_crossings(x, deadband=0.003):
    s = np.sign(x[np.abs(x) > deadband])
    return int(np.sum(s[1:] != s[:-1]))


for name, kw in (("direct-lqr", {}), ("nonlinear-thruster", {"cycle": 1.0})):
    r = run_closed_loop(make_controller(name, **kw), "default")
    print(f"{name}: X zero crossings (3 mm deadband) {zero_crossings(r.trajectory.state[:, 0])}")
c = make_controller("direct-lqr")
m = hover_linear_model()
p = np.linalg.eigvals(m.A - m.B @ c.K)
print("direct-lqr closed-loop |poles| (rad/s):", sorted(np.round(np.abs(p), 2)))
