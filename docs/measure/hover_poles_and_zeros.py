"""Hover linear model: open-loop poles (rad/s, damping ratio) and transmission zeros."""

import numpy as np

from odyssey_sim.linear.model import hover_linear_model, transmission_zeros

model = hover_linear_model()
for pole in sorted(np.linalg.eigvals(model.A), key=lambda z: (abs(z), z.imag)):
    w = abs(pole)
    zeta = -pole.real / w if w > 0 else float("nan")
    print(f"pole {pole:.5f}  |p| {w:.4f} rad/s  zeta {zeta:.4f}")
print("transmission zeros [u_U, u_V] -> [X, Z]:", transmission_zeros(model))
