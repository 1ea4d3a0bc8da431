"""Section 13 numbers: pitch free decay with the plant's damping terms switched.

The plant (no control) is released at theta0; the damping ratio comes from the log decrement
over the first three periods. Compared with the analytic design model's zeta (the drag's
describing function at 5 deg) and the plant's own zeta at rest (skin friction only).
"""

import math

import numpy as np

from odyssey_sim.linear.model import hover_linear_model
from odyssey_sim.plant.simulator import Simulator
from odyssey_sim.vehicles.catalog import get_vehicle, rebuild
from odyssey_sim.vehicles.params import DEFAULT_PARAMS

LINEAR = ("x_u", "y_v", "z_w", "k_p", "m_q", "n_r", "z_q", "m_w")
QUADRATIC = ("x_uu", "y_vv", "z_ww", "k_pp", "m_qq", "n_rr", "fin_drag_coefficient")


def free_decay(params, theta0_deg, duration=60.0):
    sim = Simulator(rebuild(get_vehicle("odyssey4"), params))
    sim.reset(np.array([0.0, 0.0, math.radians(theta0_deg), 0.0, 0.0, 0.0]))
    theta = []
    for _ in range(int(duration / sim.dt)):
        sim.step(1)
        theta.append(sim.paper_state()[2])
    th = np.array(theta)
    peaks = [i for i in range(1, len(th) - 1) if th[i - 1] < th[i] >= th[i + 1] and th[i] > 0]
    a = th[peaks]
    delta = math.log(a[0] / a[3]) / 3
    return delta / math.sqrt(4 * math.pi**2 + delta**2), np.degrees(a[:4])


def model_zeta(params, damping):
    model = hover_linear_model(rebuild(get_vehicle("odyssey4"), params), damping=damping)
    eig = np.linalg.eigvals(model.A)
    p = eig[np.abs(eig.imag) > 0.1][0]
    return -p.real / abs(p)


p = DEFAULT_PARAMS
print(
    f"design model zeta {model_zeta(p, 'design'):.4f}, plant at rest {model_zeta(p, 'plant'):.4f}"
)
for theta0 in (5.0, 1.0, 0.2):
    for label, params in (
        ("skin friction + quadratic (plant)", p),
        ("skin friction only", p.replace(**dict.fromkeys(QUADRATIC, 0.0))),
        ("quadratic only", p.replace(**dict.fromkeys(LINEAR, 0.0))),
    ):
        zeta, peaks = free_decay(params, theta0)
        print(f"{theta0:>4} deg  {label:<34} zeta {zeta:.4f}  peaks (deg) {np.round(peaks, 3)}")
