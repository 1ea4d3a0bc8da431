"""The stable public path of the stability radius (the contract of the project's design notes):
``odyssey_sim.robustness.stability_radius(G) -> float``.

The implementation lives in :mod:`odyssey_sim.linear.robustness`; this module re-exports it so
code written against the contract keeps working.
"""

from odyssey_sim.linear.robustness import *  # noqa: F403
from odyssey_sim.linear.robustness import stability_radius

__all__ = ["stability_radius"]
