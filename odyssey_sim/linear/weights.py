"""Default LQR weights of the hover state ``[X, Z, theta, Xdot, Zdot, thetadot]``.

The force LQR of the direct and nonlinear-mapping controllers uses them
(:mod:`odyssey_sim.controllers.direct_lqr` says how they were chosen), and the Gymnasium
reward is the same quadratic cost, so the two agree on what "good" means.
"""

from __future__ import annotations

#: State weight of the force LQR (1/m², 1/rad², s²/m², s²/rad²).
DEFAULT_Q: tuple[float, ...] = (1e2, 10**2.4, 10**3.5, 1e2, 1e2, 1e2)
#: Input weight, ``1 / (200 N)²`` on each of ``u_U``, ``u_V`` (1/N²).
DEFAULT_R: tuple[float, ...] = (2.5e-5, 2.5e-5)
